// The brute-force reference: irradiance at a point by Monte Carlo path tracing with Embree,
// no G-buffer and no probes, the same lights and the same bounce count. Slow, and exact in
// the limit; the accuracy figures of the bake are measured against it.
//
// E(x, n) = pi * mean over cosine-distributed directions w of L_in(x, w, N), where a path
// may reflect off at most N surfaces (bounces N): a miss sees the sky; a hit y with r
// reflections left returns albedo / pi * E_direct(y) + albedo * L_in(y, w', r - 1) (one
// cosine-sampled continuation), and 0 when r = 0. E_direct is the sun, the box lights and
// the point and spot lights, each with a shadow ray (the probes' model approximates local
// light shadows, so the difference shows up as error, as it should). Water is not an
// occluder (the opaque BVH).
//
// Point and spot lights are also reached the other way: light paths leave each lamp in
// uniformly random directions, reflect off up to N surfaces and connect every vertex to x
// with a shadow ray. Both estimates of a lamp's light are combined by the balance heuristic
// (Veach 1997), so that the light of a lamp close to a wall, a hot spot that eye paths alone
// find rarely and then count thousands of times over, comes from the light paths, which
// sample it in proportion to its brightness; and the light of surfaces close to x from the
// eye paths. Every path's two weights sum to one, so the estimate stays unbiased; only its
// variance changes (test ReferenceIrradiance.LightPathsAgreeWithEyePathsAndCutTheirNoise).
#pragma once

#include <cstdint>

#include "probeforge/bake/probe_capture.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

struct ReferenceOptions {
  int paths = 1024;
  int bounces = 2;
  std::uint64_t seed = 1;
  // Light paths per eye path, shared among the point and spot lights in proportion to a
  // pilot estimate of each one's light at x; 0: eye paths only (next-event estimation).
  double light_paths_per_path = 1.0;
};

runtime::Rgb reference_irradiance(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x,
                                  const Vec3f& normal, const ReferenceOptions& options);

}  // namespace probeforge::bake
