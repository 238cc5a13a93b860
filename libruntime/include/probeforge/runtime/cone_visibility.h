// Cone visibility (the talk's screen-space shadowing slides): a visibility cone, the
// unoccluded directions above a surface point (a bent normal and the cosine of its half
// angle, e.g. from GTAO or a probe), tested against directions and lobes.
//
// - cone_visibility: the talk's ConeVisibility(coneDir, coneCosAngle, testDir, falloffRange)
//     occlusion = (coneCosAngle - dot(coneDir, testDir)) / falloffRange
//     visibility = 1 - clamp(occlusion, 0, 1)
//   1 inside the cone, falling linearly in cosine to 0 at falloffRange outside it. (The
//   extracted slide reads "coneAngle - relativeCosAngle": the angle must be the cosine for
//   the units to agree; falloffRange <= 0 is taken as a hard edge.) Uses named by the talk:
//   contact shadows (cone vs each light's direction), ambient shadows (cone vs a probe's
//   dominant light direction), specular occlusion (cone vs the reflection direction).
// - sh_irradiance_in_cone: irradiance from SH radiance through the cone only, for a surface
//   whose normal is the cone axis (the bent-normal model): the integral of
//   L(w) max(0, d . w) over w . d >= c, which is exactly the zonal harmonics
//     A_0 = pi (1 - c^2),  A_1 = 2 pi (1 - c^3) / 3,  A_2 = pi (1 + 2 c^2 - 3 c^4) / 4
//   (c = max(cos, 0): the cosine is clamped at the horizon) applied to L's bands in
//   direction d. c = 0 gives the unoccluded irradiance; A_0(c) / pi = 1 - c^2 is the cone's
//   cosine-weighted visible fraction (ambient occlusion).
// - cone_overlap_solid_angle / specular_occlusion: the exact solid angle shared by two cones
//   (intersecting spherical caps), and the fraction of a specular cone (around the reflection
//   direction, half angle from roughness) that the visibility cone leaves open.
// All inputs unit vectors; results finite for every input (parallel, opposite, degenerate).
#pragma once

#include <array>

#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

float cone_visibility(const std::array<float, 3>& cone_dir, float cone_cos, const std::array<float, 3>& test_dir,
                      float falloff_range = 0.5f);

std::array<float, 3> sh_irradiance_in_cone(const Sh9Rgb& sh, const std::array<float, 3>& cone_dir, float cone_cos);

double cone_overlap_solid_angle(const std::array<float, 3>& dir_a, float cos_a, const std::array<float, 3>& dir_b,
                                float cos_b);

float specular_occlusion(const std::array<float, 3>& cone_dir, float cone_cos, const std::array<float, 3>& reflect_dir,
                         float specular_cos);

}  // namespace probeforge::runtime
