#include "probeforge/runtime/probe_weights.h"

#include <cmath>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

bool locate_in_chunk(const LoadedChunk& chunk, const std::array<double, 3>& local_m, CellLocation& out) {
  const fmt::ChunkInfo& info = chunk.view.info;
  const std::int64_t side = std::int64_t(1) << info.cell_lut_depth;
  const double lut_cell_m = 64.0 / double(side);
  std::int64_t idx[3];
  for (int a = 0; a < 3; ++a) {
    idx[a] = std::int64_t(std::floor(local_m[a] / lut_cell_m));
    if (idx[a] == side && local_m[a] <= 64.0) idx[a] = side - 1;  // the upper face belongs to the last cell
    if (idx[a] < 0 || idx[a] >= side) return false;
  }
  const std::uint32_t cell = chunk.view.cell_lut[std::size_t((idx[2] * side + idx[1]) * side + idx[0])];
  if (cell == fmt::kInvalidIndex) return false;
  const fmt::Cell& c = chunk.view.cells[cell];
  const double cell_m = 64.0 / double(std::int64_t(1) << info.lattice_depth);
  const double edge_m = cell_m * double(std::int64_t(1) << (info.lattice_depth - c.level));
  for (int a = 0; a < 3; ++a) {
    const double t = (local_m[a] - cell_m * c.lattice_min[a]) / edge_m;
    out.t[std::size_t(a)] = float(std::fmin(1.0, std::fmax(0.0, t)));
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
  const fmt::OctCoord c = fmt::octahedral_encode(direction);
  const float fx = (c[0] * 0.5f + 0.5f) * float(fmt::kDepthSide) - 0.5f;
  const float fy = (c[1] * 0.5f + 0.5f) * float(fmt::kDepthSide) - 0.5f;
  DepthFootprint f;
  f.i0 = std::min(fmt::kDepthSide - 1, std::max(-1, int(std::floor(fx))));
  f.j0 = std::min(fmt::kDepthSide - 1, std::max(-1, int(std::floor(fy))));
  f.ax = std::fmin(1.0f, std::fmax(0.0f, fx - float(f.i0)));
  f.ay = std::fmin(1.0f, std::fmax(0.0f, fy - float(f.j0)));
  return f;
}

float bordered_depth(const fmt::ProbeDepth& depth, int i, int j) {
  // Map texel (i, j) in -1 .. 24 is stored texel (i + 1, j + 1) of the 26 x 26 map.
  return fmt::half_to_float(depth.depth_half[(j + 1) * fmt::kDepthStoredSide + (i + 1)]);
}

float pcf_visibility(const fmt::ProbeDepth& depth, const std::array<float, 3>& direction, float distance_m,
                     float depth_bias_m) {
  const DepthFootprint f = depth_footprint(direction);
  float vis = 0;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const float w = (dx ? f.ax : 1.0f - f.ax) * (dy ? f.ay : 1.0f - f.ay);
      if (distance_m - depth_bias_m <= bordered_depth(depth, f.i0 + dx, f.j0 + dy)) vis += w;
    }
  return vis;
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
  for (int k = 0; k < 8; ++k) {
    const std::uint32_t p = corners.probe[k];
    if (p == fmt::kInvalidIndex) continue;
    float w = 1;
    for (int a = 0; a < 3; ++a) w *= ((k >> a) & 1) ? loc.t[std::size_t(a)] : 1.0f - loc.t[std::size_t(a)];
    const std::array<double, 3> pp = probe_position(chunk, p);
    std::array<float, 3> to_point{float(biased[0] - pp[0]), float(biased[1] - pp[1]), float(biased[2] - pp[2])};
    const float dist = std::sqrt(to_point[0] * to_point[0] + to_point[1] * to_point[1] + to_point[2] * to_point[2]);
    if (settings.direction_weight && has_normal && dist > 1e-6f) {
      const float c = -(to_point[0] * normal[0] + to_point[1] * normal[1] + to_point[2] * normal[2]) / dist;
      const float h = (c + 1.0f) * 0.5f;
      w *= h * h + 0.2f;
    }
    float vis = 1;
    if (settings.pcf && dist > 1e-6f) {
      for (float& v : to_point) v /= dist;
      vis = pcf_visibility(chunk.view.depths[p], to_point, dist, settings.depth_bias_m);
    }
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
