// GI-only area lights added to a probe's radiance SH (the talk's "Add in GI-only area
// lights"): never in a G-buffer texel, so surfaces are not lit by them directly, but their
// light reaches the probes, and through the probes' irradiance the next bounce.
//
// The rectangle is cut into S x S equal patches; patch k, at c_k with area dA, adds
//   radiance * Y_lm(w_k) * dA * max(0, emit . -w_k) / r_k^2      (w_k = (c_k - probe) / r_k)
// to coefficient lm: the patch's solid angle seen from the probe, so the sum converges to
// the exact integral of radiance * Y_lm over the rectangle's solid angle as S grows. S is
// chosen so each patch is at most 1/8 of the rectangle's distance from the probe across
// (S in 8 .. 64); tests compare with a dense quadrature and with the exact irradiance of a
// polygon (Lambert's formula). With a depth field, patches the probe cannot see (behind a
// surface: depth_map_shadow.h) add nothing.
#pragma once

#include "probeforge/runtime/depth_map_shadow.h"
#include "probeforge/runtime/probe_relight.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

// Returns the number of patches used.
int add_area_light(Sh9Rgb& sh, const AreaLight& light, const Vec3& probe, const ProbeDepthField* visibility);

}  // namespace probeforge::runtime
