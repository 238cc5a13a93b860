// Probe G-buffer capture with Embree ray casts (the talk's "Gbuffer Capture", done by
// supersampling each octahedral texel with stratified rays instead of rendering cube maps).
//
// Per probe:
//   16 x 16 G-buffer texels (formats::ProbeGBuffer): mean albedo, mean normal, sky visibility
//     (fraction of the texel's rays that escape), sun visibility (fraction of its front-face
//     hits whose shadow ray toward the sun is unoccluded; only traced when there is a sun),
//     mean radial depth of hits, water included;
//   24 x 24 radial depth excluding water, with its wrapped one-texel border (26 x 26).
// A probe whose G-buffer rays hit back faces above the threshold is inside geometry: the
// capture tries to push it toward free space by at most 0.45 of its smallest adjacent cell
// edge (a few candidate positions, each re-tested with a smaller ray set) and re-captures
// it there; if no candidate passes it is marked inside (pruned by the bake).
//
// Rays are cast in packets of 16 (rtcIntersect16 / rtcOccluded16) over all cores. Each
// probe's rays are seeded from a hash of its lattice key, so its data does not depend on
// the thread count, nor on which chunk or job captures it.
#pragma once

#include <atomic>
#include <functional>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "probeforge/bake/octree.h"
#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

struct LampPhotons;  // lamp_photons.h

struct CaptureQuality {
  int gbuffer_rays_per_texel = 16;  // a square number: stratified sqrt x sqrt per texel
  int depth_rays_per_texel = 4;     // a square number
  int relocation_test_rays = 256;   // rays per candidate position when relocating
  int light_shadow_rays_per_texel = 4;  // front-face hits per texel that cast a ray to each local light
  int lamp_photons = 256;               // photons per point or spot light (lamp_photons.h); 0: none
  int bounce_gather_rays_per_texel = 4;  // rays per texel measuring its bounce factor (bounce_gather.h); 0: none
};

// draft 4/1, default 16/4, high 64/16, reference 256/64 (G-buffer/depth rays per texel);
// local light shadow rays per texel 1, 4, 16, 64; lamp photons 64, 256, 1024, 4096; bounce
// gather rays per texel 0, 4, 9, 16.
CaptureQuality capture_quality(Quality q);

// The preset of settings.quality with settings.capture's explicit counts applied.
CaptureQuality capture_quality(const BakeSettings& settings);

// The static scene as Embree sees it: one BVH over everything and, when the scene has
// water, a second one without the water surfaces (for the depth that passes through water).
class RayScene {
 public:
  explicit RayScene(const Scene& scene);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  bool has_water() const;

  // Single rays, for the reference path tracer (slow and simple on purpose).
  struct Hit {
    bool hit = false;
    float t = 0;
    std::uint32_t triangle = 0;
    float u = 0, v = 0;
  };
  Hit intersect(const Vec3d& origin, const Vec3f& direction) const;  // world-space origin
  bool occluded(const Vec3d& origin, const Vec3f& direction, float max_distance) const;
  Vec3f normal(std::uint32_t triangle) const;  // unit, counter-clockwise front
  Vec3f albedo(std::uint32_t triangle, float u, float v) const;
  bool double_sided(std::uint32_t triangle) const;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

struct CaptureOptions {
  CaptureQuality quality;
  std::optional<Vec3d> sun_direction;  // toward the sun; none: no sun rays at all
  // Point and spot lights whose per-texel factors are traced (light_factors); empty: none.
  std::vector<runtime::LocalLight> local_lights;
  // Their photons (lamp_photons.h), which every probe connects to; null: G-buffer rays only.
  const LampPhotons* lamp_photons = nullptr;
  double backface_threshold = 0.25;
  bool record_reach = false;  // fill CapturedProbe::reach_min/max (chunk jobs need it; a bake does not)
};

struct ProbeToCapture {
  Vec3d position{0, 0, 0};  // world, at its lattice corner
  LatticeCoord key{0, 0, 0};
  double max_relocation_m = 0;  // 0.45 x its smallest adjacent cell edge
};

struct CapturedProbe {
  formats::ProbeGBuffer gbuffer{};
  formats::ProbeDepth depth{};
  // With a sun (CaptureOptions::sun_direction): each texel's sun light, the mean over its
  // hits of visible x max(0, n . to_sun) (formats' PROBE_SUN_LIGHT); zeros without.
  formats::ProbeSunLight sun_light{};
  // Per light of CaptureOptions::local_lights that reaches some texel (ascending), each
  // texel's factor (formats' "Local light factors"): the mean over its front-face hits of
  // runtime::local_light_factor() at the hit times visibility, estimated from
  // light_shadow_rays_per_texel shadow rays from hits picked in proportion to the factor,
  // and from the lamp photons the probe sees, the two weighted by the balance heuristic.
  std::vector<formats::ProbeLightFactors> light_factors;
  Vec3d offset{0, 0, 0};  // relocation from the lattice corner
  bool relocated = false;
  bool inside = false;    // still inside geometry: prune it
  float backface_fraction = 0;
  // World box around every ray segment the capture cast for this probe (origin to hit, or
  // to where a miss leaves the scene's bounds): geometry outside it cannot have changed any
  // of the probe's bytes. A farm's incremental rebake keys on it (chunk_jobs.h). Only with
  // CaptureOptions::record_reach.
  Vec3d reach_min{0, 0, 0}, reach_max{0, 0, 0};
};

struct CaptureStats {
  std::atomic<std::uint64_t> gbuffer_rays{0}, depth_rays{0}, sun_rays{0}, relocation_rays{0}, light_shadow_rays{0};
  std::uint64_t total() const { return gbuffer_rays + depth_rays + sun_rays + relocation_rays + light_shadow_rays; }
};

// Captures every probe; `out` must have one element per probe. `progress` (may be empty) is
// called from worker threads with the number of probes finished so far.
void capture_probes(const RayScene& rays, const Scene& scene, std::span<const ProbeToCapture> probes,
                    const CaptureOptions& options, std::span<CapturedProbe> out, CaptureStats& stats,
                    const std::function<void(std::size_t)>& progress = {});

// The seed of a probe's ray streams: a hash of its lattice key only.
std::uint64_t probe_seed(const LatticeCoord& key);

// For benchmarks: casts exactly the G-buffer and depth rays capture_probes() casts for these
// probes (same directions, same API, packets of 16, same parallel loop) and does nothing
// with the hits. Returns the number of rays cast.
std::uint64_t cast_capture_rays_bare(const RayScene& rays, std::span<const ProbeToCapture> probes,
                                     const CaptureQuality& quality);

}  // namespace probeforge::bake
