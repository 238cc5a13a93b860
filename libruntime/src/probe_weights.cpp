#include "probeforge/runtime/probe_weights.h"

#include <cmath>
#include <cstring>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

// The sampler's inner loop avoids libm calls: std::floor, fmin and fmax are function calls
// without -ffast-math, and these inputs are finite (positions are checked in locate_cell).
inline std::int64_t floor_to_int(double v) {
  const std::int64_t i = std::int64_t(v);
  return double(i) > v ? i - 1 : i;
}
inline int floor_to_int(float v) {
  const int i = int(v);
  return float(i) > v ? i - 1 : i;
}
inline float clamp01(float v) { return v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v); }

bool locate_in_chunk(const LoadedChunk& chunk, const std::array<double, 3>& local_m, CellLocation& out) {
  const fmt::ChunkInfo& info = chunk.view.info;
  const std::int64_t side = std::int64_t(1) << info.cell_lut_depth;
  const double per_lut_cell = double(side) / 64.0;  // a power of two: multiplying is exact
  std::int64_t idx[3];
  for (int a = 0; a < 3; ++a) {
    idx[a] = floor_to_int(local_m[a] * per_lut_cell);
    if (idx[a] == side && local_m[a] <= 64.0) idx[a] = side - 1;  // the upper face belongs to the last cell
    if (idx[a] < 0 || idx[a] >= side) return false;
  }
  const std::uint32_t cell = chunk.view.cell_lut[std::size_t((idx[2] * side + idx[1]) * side + idx[0])];
  if (cell == fmt::kInvalidIndex) return false;
  const fmt::Cell& c = chunk.view.cells[cell];
  const double cell_m = 64.0 / double(std::int64_t(1) << info.lattice_depth);
  const double per_edge = 1.0 / (cell_m * double(std::int64_t(1) << (info.lattice_depth - c.level)));  // exact
  for (int a = 0; a < 3; ++a) {
    const double t = (local_m[a] - cell_m * c.lattice_min[a]) * per_edge;
    out.t[std::size_t(a)] = float(t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t));
  }
  out.chunk = &chunk;
  out.cell = cell;
  return true;
}

}  // namespace

bool locate_cell(const WorldSnapshot& world, const std::array<double, 3>& position, CellLocation& out) {
  for (double v : position)
    if (!std::isfinite(v) || std::fabs(v) > 64.0 * 2147483647.0) return false;
  ChunkKey key;
  std::array<double, 3> local;
  for (int a = 0; a < 3; ++a) {
    key[std::size_t(a)] = std::int32_t(std::floor(position[a] / 64.0));
    local[std::size_t(a)] = position[a] - 64.0 * key[std::size_t(a)];
  }
  if (const LoadedChunk* c = world.find(key)) return locate_in_chunk(*c, local, out);
  // On lower faces (edges, corners) of a chunk that is not resident: a chunk below shares
  // them. Every combination of such axes, in a fixed order.
  for (int mask = 1; mask < 8; ++mask) {
    ChunkKey below = key;
    std::array<double, 3> l2 = local;
    bool on_faces = true;
    for (int a = 0; a < 3; ++a) {
      if (!((mask >> a) & 1)) continue;
      on_faces = on_faces && local[std::size_t(a)] == 0.0;
      below[std::size_t(a)] -= 1;
      l2[std::size_t(a)] = 64.0;
    }
    if (!on_faces) continue;
    if (const LoadedChunk* c = world.find(below)) return locate_in_chunk(*c, l2, out);
  }
  return false;
}

std::array<double, 3> probe_position(const LoadedChunk& chunk, std::uint32_t index) {
  const fmt::Probe& p = chunk.view.probes[index];
  const double cell_m = 64.0 / double(std::int64_t(1) << chunk.view.info.lattice_depth);
  return {cell_m * p.lattice[0] + p.offset_m[0], cell_m * p.lattice[1] + p.offset_m[1],
          cell_m * p.lattice[2] + p.offset_m[2]};
}

DepthFootprint depth_footprint(const std::array<float, 3>& direction) {
  // The octahedral map of a direction depends on it only through d / (|x| + |y| + |z|), so
  // any positive multiple of it (the unnormalised probe-to-point vector) gives the same
  // footprint, up to rounding: one reciprocal instead of a normalisation and two divisions.
  const float l1 = std::fabs(direction[0]) + std::fabs(direction[1]) + std::fabs(direction[2]);
  float u = 0, v = 0;  // the zero vector maps to +Y, as octahedral_encode has it
  if (l1 > 0.0f) {
    const float r = 1.0f / l1;
    u = direction[0] * r;
    v = direction[2] * r;
    if (direction[1] < 0.0f) {
      const float fu = (1.0f - std::fabs(v)) * (u >= 0.0f ? 1.0f : -1.0f);
      const float fv = (1.0f - std::fabs(u)) * (v >= 0.0f ? 1.0f : -1.0f);
      u = fu;
      v = fv;
    }
  }
  const float fx = (u * 0.5f + 0.5f) * float(fmt::kDepthSide) - 0.5f;
  const float fy = (v * 0.5f + 0.5f) * float(fmt::kDepthSide) - 0.5f;
  DepthFootprint f;
  f.i0 = std::min(fmt::kDepthSide - 1, std::max(-1, floor_to_int(fx)));
  f.j0 = std::min(fmt::kDepthSide - 1, std::max(-1, floor_to_int(fy)));
  f.ax = clamp01(fx - float(f.i0));
  f.ay = clamp01(fy - float(f.j0));
  return f;
}

float bordered_depth(const fmt::ProbeDepth& depth, int i, int j) {
  // Map texel (i, j) in -1 .. 24 is stored texel (i + 1, j + 1) of the 26 x 26 map.
  return fmt::half_to_float(depth.depth_half[(j + 1) * fmt::kDepthStoredSide + (i + 1)]);
}

namespace {

// The bits of the smallest binary16 value >= d, for d > 0: depths are non-negative halves,
// whose bit patterns order as their values, so "d <= depth" is "depth bits >= this", and a
// PCF read converts once instead of four times. In the normal half range a float rounds up
// to a half by adding 2^13 - 1 to its bits before dropping 13 of them (the carry moves into
// the exponent exactly); outside it, the general conversion.
std::uint16_t half_bits_at_least(float d) {
  std::uint32_t x;
  std::memcpy(&x, &d, 4);
  if (x >= 0x38800000u && x <= 0x477FE000u)  // 2^-14 .. 65504
    return std::uint16_t((x - 0x38000000u + 0x1FFFu) >> 13);
  if (x > 0x477FE000u) return 0x7C00u;  // past the largest half: infinity, above every depth
  std::uint16_t h = fmt::float_to_half(d);
  if (fmt::half_to_float(h) < d) h = std::uint16_t(h + 1);
  return h;
}

float pcf_from_footprint(const fmt::ProbeDepth& depth, const DepthFootprint& f, float d) {
  if (!(d > 0)) return 1.0f;  // in front of every depth
  const std::uint16_t at_least = half_bits_at_least(d);
  const std::uint16_t* row0 = depth.depth_half + (f.j0 + 1) * fmt::kDepthStoredSide + (f.i0 + 1);
  const std::uint16_t* row1 = row0 + fmt::kDepthStoredSide;
  float vis = 0;  // (branch-free selects measured no faster here)
  if (row0[0] >= at_least) vis += (1.0f - f.ax) * (1.0f - f.ay);
  if (row0[1] >= at_least) vis += f.ax * (1.0f - f.ay);
  if (row1[0] >= at_least) vis += (1.0f - f.ax) * f.ay;
  if (row1[1] >= at_least) vis += f.ax * f.ay;
  return vis;
}

}  // namespace

float pcf_visibility(const fmt::ProbeDepth& depth, const std::array<float, 3>& direction, float distance_m,
                     float depth_bias_m) {
  return pcf_from_footprint(depth, depth_footprint(direction), distance_m - depth_bias_m);
}

ProbeWeights probe_weights(const WorldSnapshot& world, const std::array<double, 3>& position,
                           const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  ProbeWeights out;
  CellLocation loc;
  if (!locate_cell(world, position, loc)) return out;
  out.chunk = loc.chunk;
  out.cell = loc.cell;
  const LoadedChunk& chunk = *loc.chunk;
  const fmt::CellProbes& corners = chunk.view.cell_probes[loc.cell];
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;
  const std::array<double, 3> biased{position[0] + (has_normal ? normal[0] * settings.normal_bias_m : 0.0),
                                     position[1] + (has_normal ? normal[1] * settings.normal_bias_m : 0.0),
                                     position[2] + (has_normal ? normal[2] * settings.normal_bias_m : 0.0)};
  float full[8], base[8];
  float sum_full = 0, sum_base = 0;
  int n = 0;
  const double cell_m = 64.0 / double(std::int64_t(1) << chunk.view.info.lattice_depth);
  for (int k = 0; k < 8; ++k) {
    const std::uint32_t p = corners.probe[k];
    if (p == fmt::kInvalidIndex) continue;
    float w = 1;
    for (int a = 0; a < 3; ++a) w *= ((k >> a) & 1) ? loc.t[std::size_t(a)] : 1.0f - loc.t[std::size_t(a)];
    const fmt::Probe& probe = chunk.view.probes[p];
    const std::array<double, 3> pp{cell_m * probe.lattice[0] + probe.offset_m[0], cell_m * probe.lattice[1] + probe.offset_m[1],
                                   cell_m * probe.lattice[2] + probe.offset_m[2]};
    const std::array<float, 3> to_point{float(biased[0] - pp[0]), float(biased[1] - pp[1]), float(biased[2] - pp[2])};
    const float dist = std::sqrt(to_point[0] * to_point[0] + to_point[1] * to_point[1] + to_point[2] * to_point[2]);
    if (settings.direction_weight && has_normal && dist > 1e-6f) {
      const float c = -(to_point[0] * normal[0] + to_point[1] * normal[1] + to_point[2] * normal[2]) * (1.0f / dist);
      const float h = (c + 1.0f) * 0.5f;
      w *= h * h + 0.2f;
    }
    float vis = 1;
    if (settings.pcf && dist > 1e-6f)  // the footprint needs only the direction's octant ratios
      vis = pcf_from_footprint(chunk.view.depths[p], depth_footprint(to_point), dist - settings.depth_bias_m);
    out.taps[std::size_t(n)] = {&chunk, p, 0.0f};
    base[n] = w;
    full[n] = w * vis;
    sum_base += base[n];
    sum_full += full[n];
    ++n;
  }
  out.count = n;
  if (n == 0) return out;  // unreachable for baked data: cells without probes are pruned
  const bool fallback = !(sum_full > 0);
  const float* w = fallback ? base : full;
  float sum = fallback ? sum_base : sum_full;
  if (!(sum > 0)) {  // the point sits exactly on a zero-weight corner pattern: equal weights
    for (int i = 0; i < n; ++i) out.taps[std::size_t(i)].weight = 1.0f / float(n);
  } else {
    for (int i = 0; i < n; ++i) out.taps[std::size_t(i)].weight = w[i] / sum;
  }
  out.status = fallback ? SampleStatus::visibility_fallback : SampleStatus::ok;
  return out;
}

}  // namespace probeforge::runtime
