// The brute-force reference: irradiance at a point by Monte Carlo path tracing with Embree,
// no G-buffer and no probes, the same lights and the same bounce count. Slow, and exact in
// the limit; the accuracy figures of the bake are measured against it.
//
// E(x, n) = pi * mean over cosine-distributed directions w of L_in(x, w, N), where a path
// may reflect off at most N surfaces (bounces N): a miss sees the sky; a hit y with r
// reflections left returns albedo / pi * E_direct(y) + albedo * L_in(y, w', r - 1) (one
// cosine-sampled continuation), and 0 when r = 0. E_direct is the sun and the local lights,
// each with a shadow ray (the probes' model leaves local lights unshadowed, so the
// difference shows up as error, as it should). Water is not an occluder (the opaque BVH).
#pragma once

#include <cstdint>

#include "probeforge/bake/probe_capture.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

struct ReferenceOptions {
  int paths = 1024;
  int bounces = 2;
  std::uint64_t seed = 1;
};

runtime::Rgb reference_irradiance(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x,
                                  const Vec3f& normal, const ReferenceOptions& options);

}  // namespace probeforge::bake
