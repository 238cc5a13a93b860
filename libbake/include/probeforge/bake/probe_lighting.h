// Lighting the captured probes at bake time: the light sources of the scene and settings as
// a runtime::LightSet, and the bounce loop.
//
// Bounces (settings `bounces`, N): N counts reflections off surfaces before light reaches a
// probe. Pass 0 is the sky seen directly (no surface is lit). Pass k = 1 .. N lights every
// G-buffer hit with the sun, the local lights and the probes' irradiance after pass k - 1,
// sampled at the hit with the runtime's weights (probe_weights.h) and scaled by albedo and
// (1 - sky visibility). So bounces 1 means the probes see surfaces lit once by the sun, the
// lights and the sky.
//
// Seam-free level transitions: after every pass, a hanging probe (a corner of a fine cell on
// a face or edge of a coarser neighbour, in the same chunk or the next) takes the mean of the
// coarse cell's valid corners on that face or edge, which is what the coarse side
// interpolates there; so irradiance is continuous across every 2:1 transition and chunk
// border.
#pragma once

#include <cstdint>
#include <vector>

#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

// Sky from settings; the sun from settings, else the scene's first directional light; every
// point and spot light. Throws bake::Error for what is not supported yet (EXR skies).
runtime::LightSet collect_lights(const Scene& scene, const BakeSettings& settings);

bool has_any_light(const runtime::LightSet& lights);

struct LightingStats {
  int passes = 0;
  std::uint64_t texels_lit_by_locals = 0;
  std::uint64_t lights_culled = 0;
  std::uint64_t texels_shadowed = 0;  // texel x light pairs the depth test rejected or no factor lit
  std::uint64_t lights_by_factors = 0;  // probe x light pairs lit by the bake's shadow-ray factors
  std::uint64_t gi_samples = 0;
  std::uint64_t gather_rays = 0;  // rays of bounce_gather.h
  std::size_t hanging_probes = 0;  // probes given their coarse neighbour's interpolation
};

// The optional per-probe lighting sections to fill besides PROBE_SH (settings
// "irradiance_map", "dominant_light", "sh_band4").
struct LightingSections {
  bool irradiance_map = false;
  bool dominant_light = false;
  bool sh_band4 = false;
};

// Lights every probe of `chunks` (which must hold gbuffers) and fills each chunk's `sh`.
// Probes shared by several chunks are lit once and stored bit for bit alike.
// With `sections`, also fills those per-probe sections (band 4 from the last pass's texel
// radiances, windowed against the probe's own SH, then averaged into hanging probes as the
// SH is). With a scene
// and gather_rays_per_texel > 0 (a square) and bounces > 0, each texel's bounce factor is
// measured with that many hits (bounce_gather.h), the passes are lit again with the factors
// and each chunk's `bounce_scale` is filled.
struct BounceGather {
  const RayScene* rays = nullptr;
  int rays_per_texel = 0;
};
void light_chunks(std::vector<formats::ChunkData>& chunks, const runtime::LightSet& lights, int bounces,
                  const LightingSections& sections, LightingStats& stats, const BounceGather& gather = {});

}  // namespace probeforge::bake
