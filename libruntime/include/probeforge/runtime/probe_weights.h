// Which probes a world position samples, and with what weights (the talk's "Probe
// Sampling"): find the leaf cell through the chunk's cell LUT, then for each valid corner
// probe, weight = trilinear x PCF visibility x optional direction weight, normalised.
//
//   trilinear  from the position's parametric coordinates in the cell (cell corners, not
//              relocated probe positions, so weights are continuous across cells);
//   PCF        2x2 bilinear taps of the probe's bordered 24 x 24 depth map in the direction
//              from the probe to the biased point: a tap counts when the point is no farther
//              than the stored mean hit distance plus depth_bias (a probe behind a wall sees
//              the wall nearer than the point, and drops out). The point is first moved off
//              its surface by normal_bias along the normal, so a surface point is not
//              occluded by its own surface;
//   direction  1 + dot(to_probe, normal) / 2, only with a normal (made unit for it:
//              direction_weight_scale(), so a longer one cannot push a weight below zero).
//              A probe the normal faces counts three times one straight behind; McGuire et
//              al. 2017's ((dot + 1) / 2)^2 + 0.2 made it six, which at free-space points
//              leaned toward the probes on the normal's side, and where light changes
//              across a cell that is what they see. PCF drops the probes behind walls. The
//              bake bench's p95 at the default quality, McGuire's -> this: aggressor 17.4%
//              -> 13.9%, the example room 12.2 -> 11.3%, the generated indoor room 11.6 ->
//              8.7%, oa_bases3 14.1 -> 13.8% (README, "Accuracy against time").
// Fallbacks: if every weight is zero (a point no probe sees), the weights are trilinear x
// direction (status visibility_fallback); a position in no resident chunk, or in a region
// with no cell, has no taps (status outside). A position exactly on a chunk's lower face
// whose chunk is not resident is taken from the chunk below it, if that one is.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "probeforge/runtime/probe_world.h"

namespace probeforge::runtime {

// Which code the sampler (irradiance_sampler.h) runs. `fastest` is the fastest this
// processor has; a path it lacks gives the next slower one it has (sampler_path_used()).
// The fused paths agree with `portable` to float rounding; each agrees with itself bit for
// bit between single and batch calls.
enum class SamplerPath : std::uint8_t { fastest, portable, avx2, avx512 };

struct ProbeWeightSettings {
  bool pcf = true;
  bool direction_weight = true;
  // With a normal: no weight for a probe behind the plane through the biased point (the
  // surface's other side), for lookups at surfaces (probe_slots.h's bounce lookups). Only
  // probe_weights() reads it; the sampler's fused paths do not.
  bool surface_side_only = false;
  float normal_bias_m = 0.05f;
  float depth_bias_m = 0.02f;
  // For the sampler (irradiance_sampler.h): read each probe's irradiance map
  // (irradiance_map.h) instead of its SH, where the chunk has maps and no relit SH.
  bool irradiance_map = false;
  // For the sampler: add each probe's band 4 (PROBE_SH_BAND4, spherical_harmonics.h) to its
  // SH where the chunk has it (WorldSnapshot::chunk_band4: relit with the relit SH); a bake
  // writes it only when its settings ask (sh_band4), so by default it is read where it is.
  // false: the SH alone.
  bool sh_band4 = true;
  SamplerPath path = SamplerPath::fastest;  // for the sampler; probe_weights() ignores it
};

// What the direction weight scales `normal` by to read it as unit: 1 for a normal already
// unit to float rounding (what callers pass; no square root or division then), 0 for zero,
// else 1 / |normal|.
inline float direction_weight_scale(const std::array<float, 3>& normal) {
  const float len2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
  if (std::fabs(len2 - 1.0f) <= 1e-5f) return 1.0f;
  return len2 > 0 ? 1.0f / std::sqrt(len2) : 0.0f;
}

enum class SampleStatus : std::uint8_t { ok, visibility_fallback, outside };

struct ProbeTap {
  const LoadedChunk* chunk = nullptr;
  std::uint32_t probe = 0;  // index into chunk->view.probes
  float weight = 0;         // normalised: the taps' weights sum to 1
};

struct ProbeWeights {
  std::array<ProbeTap, 8> taps{};
  int count = 0;
  SampleStatus status = SampleStatus::outside;
  const LoadedChunk* chunk = nullptr;  // where the position was found
  std::uint32_t cell = 0;
};

struct CellLocation {
  const LoadedChunk* chunk = nullptr;
  std::uint32_t cell = 0;
  std::array<float, 3> t{};  // parametric coordinates in the cell, [0, 1]
  std::array<double, 3> local{};  // the position in the chunk's frame, metres (0 .. 64)
};

// The resident leaf cell containing `position` (world metres); false when there is none.
bool locate_cell(const WorldSnapshot& world, const std::array<double, 3>& position, CellLocation& out);
// The same, remembering chunks found by key so that a run of positions in a few chunks (a
// batch) skips the chunk lookup. A memo belongs to one snapshot.
struct ChunkMemo {
  struct Entry {
    ChunkKey key{};
    std::int32_t zero = 0;  // so that the key can be read as 16 bytes
    const LoadedChunk* chunk = nullptr;
  };
  std::array<Entry, 8> entries{};
};
bool locate_cell(const WorldSnapshot& world, const std::array<double, 3>& position, CellLocation& out,
                 ChunkMemo& memo);

// 2^e as a double, exactly, for |e| < 1000 (no division, no libm call): cell sizes.
inline double exact_power_of_two(int e) {
  const std::uint64_t bits = std::uint64_t(1023 + e) << 52;
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

// World position of probe `index` of `chunk` (its lattice corner plus its relocation offset).
std::array<double, 3> probe_position(const LoadedChunk& chunk, std::uint32_t index);

// `normal` may be {0, 0, 0}: no normal bias, no direction weight.
ProbeWeights probe_weights(const WorldSnapshot& world, const std::array<double, 3>& position,
                           const std::array<float, 3>& normal, const ProbeWeightSettings& settings);

// The 2 x 2 texels of the bordered 24 x 24 depth map a bilinear read in `direction` takes:
// map texels (i0 + dx, j0 + dy) for dx, dy in {0, 1} (i0, j0 in -1 .. 23, so the border
// holds every one), with weight (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay).
struct DepthFootprint {
  int i0 = 0, j0 = 0;
  float ax = 0, ay = 0;
};
DepthFootprint depth_footprint(const std::array<float, 3>& direction);
// Map texel (i, j), i and j in -1 .. 24, of a bordered depth map, in metres.
float bordered_depth(const formats::ProbeDepth& depth, int i, int j);

// PCF visibility in [0, 1] of a point at `distance_m` along `direction` (unit) from a probe.
float pcf_visibility(const formats::ProbeDepth& depth, const std::array<float, 3>& direction, float distance_m,
                     float depth_bias_m);

}  // namespace probeforge::runtime
