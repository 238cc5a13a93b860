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
  const double per_lut_cell = exact_power_of_two(int(info.cell_lut_depth) - 6);  // LUT cells per metre
  std::int64_t idx[3];
  for (int a = 0; a < 3; ++a) {
    idx[a] = floor_to_int(local_m[a] * per_lut_cell);
    if (idx[a] == side && local_m[a] <= 64.0) idx[a] = side - 1;  // the upper face belongs to the last cell
    if (idx[a] < 0 || idx[a] >= side) return false;
  }
  const std::uint32_t cell = chunk.view.cell_lut[std::size_t((idx[2] * side + idx[1]) * side + idx[0])];
  if (cell == fmt::kInvalidIndex) return false;
  const fmt::Cell& c = chunk.view.cells[cell];
  const double cell_m = exact_power_of_two(6 - int(info.lattice_depth));
  const double per_edge = exact_power_of_two(int(c.level) - 6);  // 1 / the cell's edge: 64 m / 2^level
  for (int a = 0; a < 3; ++a) {
    const double t = (local_m[a] - cell_m * c.lattice_min[a]) * per_edge;
    out.t[std::size_t(a)] = float(t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t));
  }
  out.chunk = &chunk;
  out.cell = cell;
  out.local = local_m;
  return true;
}

}  // namespace

bool locate_cell(const WorldSnapshot& world, const std::array<double, 3>& position, CellLocation& out) {
  ChunkMemo memo;
  return locate_cell(world, position, out, memo);
}

bool locate_cell(const WorldSnapshot& world, const std::array<double, 3>& position, CellLocation& out,
                 ChunkMemo& memo) {
  for (double v : position)
    if (!(std::fabs(v) <= 64.0 * 2147483647.0)) return false;  // NaN fails too
  ChunkKey key;
  std::array<double, 3> local;
  for (int a = 0; a < 3; ++a) {
    key[std::size_t(a)] = std::int32_t(floor_to_int(position[a] * (1.0 / 64.0)));  // exact: a power of two
    local[std::size_t(a)] = position[a] - 64.0 * key[std::size_t(a)];
  }
  // The memo has a slot per parity of the chunk coordinate, so that points around a chunk
  // corner keep all eight of its chunks.
  const int slot = (key[0] & 1) | (key[1] & 1) << 1 | (key[2] & 1) << 2;
  ChunkMemo::Entry& entry = memo.entries[std::size_t(slot)];
  if (entry.chunk && entry.key[0] == key[0] && entry.key[1] == key[1] && entry.key[2] == key[2])
    return locate_in_chunk(*entry.chunk, local, out);
  if (const LoadedChunk* c = world.find(key)) {
    entry = {key, 0, c};
    return locate_in_chunk(*c, local, out);
  }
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
  const fmt::ChunkView& view = chunk.view;
  const fmt::CellProbes& corners = view.cell_probes[loc.cell];
  const fmt::Cell& cell = view.cells[loc.cell];
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;

  // The eight corners in lock step (structure of arrays, fixed trip counts, so the compiler
  // vectorises them). A pruned corner reads a valid corner's probe and gets weight zero.
  std::uint32_t probe[8];
  float valid[8];
  std::uint32_t any_valid = fmt::kInvalidIndex;
  for (int k = 0; k < 8; ++k)
    if (corners.probe[k] != fmt::kInvalidIndex) any_valid = corners.probe[k];
  if (any_valid == fmt::kInvalidIndex) return out;  // unreachable for baked data: cells without probes are pruned
  for (int k = 0; k < 8; ++k) {
    const bool ok = corners.probe[k] != fmt::kInvalidIndex;
    probe[k] = ok ? corners.probe[k] : any_valid;
    valid[k] = ok ? 1.0f : 0.0f;
  }
  // The biased point relative to the cell's min corner, in metres (chunk-local differences
  // in double, then float: the cell is at most 64 m across).
  const double cell_m = exact_power_of_two(6 - int(view.info.lattice_depth));
  const double edge_m = exact_power_of_two(6 - int(cell.level));
  float rel[3];
  for (int a = 0; a < 3; ++a) {
    const double b = has_normal ? normal[std::size_t(a)] * settings.normal_bias_m : 0.0;
    rel[a] = float(loc.local[std::size_t(a)] + b - cell_m * cell.lattice_min[a]);
  }
  float w[8], dx[8], dy[8], dz[8];
  for (int k = 0; k < 8; ++k) {
    const fmt::Probe& p = view.probes[probe[k]];
    const float tx = (k & 1) ? loc.t[0] : 1.0f - loc.t[0];
    const float ty = (k & 2) ? loc.t[1] : 1.0f - loc.t[1];
    const float tz = (k & 4) ? loc.t[2] : 1.0f - loc.t[2];
    w[k] = tx * ty * tz * valid[k];
    dx[k] = rel[0] - (float((k & 1) ? edge_m : 0.0) + p.offset_m[0]);
    dy[k] = rel[1] - (float((k & 2) ? edge_m : 0.0) + p.offset_m[1]);
    dz[k] = rel[2] - (float((k & 4) ? edge_m : 0.0) + p.offset_m[2]);
  }
  float dist[8];
  for (int k = 0; k < 8; ++k) dist[k] = std::sqrt(dx[k] * dx[k] + dy[k] * dy[k] + dz[k] * dz[k]);
  if (settings.direction_weight && has_normal) {
    const float unit = direction_weight_scale(normal);
    for (int k = 0; k < 8; ++k) {
      const float c =
          -(dx[k] * normal[0] + dy[k] * normal[1] + dz[k] * normal[2]) * unit / (dist[k] > 1e-6f ? dist[k] : 1.0f);
      const float h = (c + 1.0f) * 0.5f;
      w[k] *= dist[k] > 1e-6f ? h + 0.5f : 1.0f;
    }
  }
  if (settings.surface_side_only && has_normal)
    for (int k = 0; k < 8; ++k)
      if (dx[k] * normal[0] + dy[k] * normal[1] + dz[k] * normal[2] > 0.0f) w[k] = 0.0f;
  float vis[8];
  if (settings.pcf) {
    for (int k = 0; k < 8; ++k)
      vis[k] = dist[k] > 1e-6f ? pcf_from_footprint(view.depths[probe[k]], depth_footprint({dx[k], dy[k], dz[k]}),
                                                    dist[k] - settings.depth_bias_m)
                               : 1.0f;
  } else {
    for (float& v : vis) v = 1.0f;
  }
  float sum_base = 0, sum_full = 0, full[8];
  for (int k = 0; k < 8; ++k) {
    full[k] = w[k] * vis[k];
    sum_base += w[k];
    sum_full += full[k];
  }
  int n = 0;
  for (int k = 0; k < 8; ++k)
    if (valid[k] != 0.0f) out.taps[std::size_t(n++)] = {&chunk, probe[k], 0.0f};
  out.count = n;
  const bool fallback = !(sum_full > 0);
  const float* weight = fallback ? w : full;
  const float sum = fallback ? sum_base : sum_full;
  n = 0;
  for (int k = 0; k < 8; ++k) {
    if (valid[k] == 0.0f) continue;
    // On a zero-weight corner pattern (the point exactly on such a face): equal weights.
    out.taps[std::size_t(n++)].weight = sum > 0 ? weight[k] / sum : 0.0f;
  }
  if (!(sum > 0))
    for (int i = 0; i < out.count; ++i) out.taps[std::size_t(i)].weight = 1.0f / float(out.count);
  out.status = fallback ? SampleStatus::visibility_fallback : SampleStatus::ok;
  return out;
}

}  // namespace probeforge::runtime
