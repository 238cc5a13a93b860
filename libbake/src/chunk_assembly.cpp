#include "probeforge/bake/chunk_assembly.h"

#include <algorithm>
#include <map>

namespace probeforge::bake {

std::vector<formats::ChunkData> assemble_chunks(const Octree& octree, const ProbeLattice& lattice,
                                                const std::vector<ProbeOutcome>& probes,
                                                const std::vector<ChunkCoord>& chunks, const Vec3d& bounds_min,
                                                const Vec3d& bounds_max, std::uint32_t channel_mask,
                                                AssemblyStats& stats, std::span<const runtime::LocalLight> lights) {
  const std::uint32_t D = octree.depth;
  std::map<ChunkCoord, std::vector<std::size_t>> leaves_of;
  for (std::size_t i = 0; i < octree.leaves.size(); ++i) leaves_of[chunk_of_leaf(octree.leaves[i], D)].push_back(i);

  std::vector<formats::ChunkData> out;
  out.reserve(chunks.size());
  for (const ChunkCoord& coord : chunks) {
    formats::ChunkData chunk = formats::make_empty_chunk(coord.data(), D);
    chunk.channel_mask = channel_mask;
    for (int a = 0; a < 3; ++a) {
      const double origin = double(coord[a]) * 64.0;
      chunk.info.bounds_min_m[a] = float(std::clamp(bounds_min[a] - origin, 0.0, 64.0));
      chunk.info.bounds_max_m[a] = float(std::clamp(bounds_max[a] - origin, 0.0, 64.0));
    }
    const std::vector<std::size_t>& leaves = leaves_of[coord];
    // Kept cells and the global probes they use, in global (sorted) order.
    std::vector<std::size_t> kept;
    std::vector<std::uint32_t> used, pruned;
    for (std::size_t li : leaves) {
      bool any = false;
      for (std::uint32_t p : lattice.leaf_corners[li])
        if (probes[p].kept) {
          any = true;
          used.push_back(p);
        } else {
          pruned.push_back(p);
        }
      if (any) kept.push_back(li);
      else stats.cells_removed += 1;
    }
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    std::sort(pruned.begin(), pruned.end());
    pruned.erase(std::unique(pruned.begin(), pruned.end()), pruned.end());
    for (std::uint32_t g : pruned)
      chunk.pruned.push_back({{std::int32_t(lattice.keys[g][0]), std::int32_t(lattice.keys[g][1]),
                               std::int32_t(lattice.keys[g][2])},
                              probes[g].pruned_reason});
    const auto local_index = [&](std::uint32_t global) {
      return std::uint32_t(std::lower_bound(used.begin(), used.end(), global) - used.begin());
    };
    // Exact sizes: growth by doubling would hold up to twice the G-buffers at the bake's peak.
    chunk.probes.reserve(used.size());
    chunk.gbuffers.reserve(used.size());
    chunk.depths.reserve(used.size());
    const bool sun_light =
        std::any_of(used.begin(), used.end(), [&](std::uint32_t g) { return probes[g].sun_light != nullptr; });
    if (sun_light) chunk.sun_light.reserve(used.size());
    const bool factors = !lights.empty() && std::any_of(used.begin(), used.end(), [&](std::uint32_t g) {
      return probes[g].light_factors != nullptr;
    });
    if (factors) {
      chunk.probe_light_lists.reserve(used.size());
      for (const runtime::LocalLight& l : lights) {
        formats::BakedLocalLight b{};
        for (int a = 0; a < 3; ++a) b.position_m[a] = float(l.position[std::size_t(a)] - double(coord[std::size_t(a)]) * 64.0);
        b.range_m = l.range_m;
        b.spot = l.spot ? 1 : 0;
        b.cos_inner = l.spot ? l.cos_inner : 1.0f;
        b.cos_outer = l.spot ? l.cos_outer : 0.0f;
        for (int a = 0; a < 3; ++a) b.direction[a] = l.spot ? l.direction[std::size_t(a)] : 0.0f;
        chunk.local_lights.push_back(b);
      }
    }
    for (std::uint32_t g : used) {
      const ProbeOutcome& o = probes[g];
      if (factors) {
        const std::uint32_t first = std::uint32_t(chunk.probe_light_factors.size());
        if (o.light_factors)
          chunk.probe_light_factors.insert(chunk.probe_light_factors.end(), o.light_factors->begin(), o.light_factors->end());
        chunk.probe_light_lists.push_back({first, std::uint32_t(chunk.probe_light_factors.size()) - first});
      }
      formats::Probe p{};
      for (int a = 0; a < 3; ++a) {
        p.offset_m[a] = float(o.offset[a]);
        p.lattice[a] = std::int32_t(lattice.keys[g][a]);
      }
      p.flags = o.relocated ? formats::kProbeRelocated : 0;
      chunk.probes.push_back(p);
      chunk.gbuffers.push_back(*o.gbuffer);
      chunk.depths.push_back(*o.depth);
      if (sun_light) chunk.sun_light.push_back(o.sun_light ? *o.sun_light : formats::ProbeSunLight{});
    }
    const std::int64_t chunk_min[3] = {std::int64_t(coord[0]) << D, std::int64_t(coord[1]) << D,
                                       std::int64_t(coord[2]) << D};
    std::uint32_t lut_depth = 0;
    for (std::size_t li : kept) {
      const OctreeLeaf& leaf = octree.leaves[li];
      lut_depth = std::max<std::uint32_t>(lut_depth, leaf.level);
      formats::Cell cell{};
      for (int a = 0; a < 3; ++a) cell.lattice_min[a] = std::uint16_t(leaf.min[a] - chunk_min[a]);
      cell.level = leaf.level;
      formats::CellProbes cp{};
      for (int k = 0; k < 8; ++k) {
        const std::uint32_t g = lattice.leaf_corners[li][std::size_t(k)];
        cp.probe[k] = probes[g].kept ? local_index(g) : formats::kInvalidIndex;
      }
      chunk.cells.push_back(cell);
      chunk.cell_probes.push_back(cp);
    }
    stats.cells_kept += kept.size();
    stats.probe_records += chunk.probes.size();
    // Cell LUT at the finest kept level: each cell covers 2^(k - level) entries per axis.
    chunk.info.cell_lut_depth = lut_depth;
    const std::size_t side = std::size_t(1) << lut_depth;
    chunk.cell_lut.assign(side * side * side, formats::kInvalidIndex);
    for (std::size_t c = 0; c < chunk.cells.size(); ++c) {
      const formats::Cell& cell = chunk.cells[c];
      const std::size_t span = std::size_t(1) << (lut_depth - cell.level);
      const std::size_t lo[3] = {std::size_t(cell.lattice_min[0]) >> (D - lut_depth),
                                 std::size_t(cell.lattice_min[1]) >> (D - lut_depth),
                                 std::size_t(cell.lattice_min[2]) >> (D - lut_depth)};
      for (std::size_t z = lo[2]; z < lo[2] + span; ++z)
        for (std::size_t y = lo[1]; y < lo[1] + span; ++y)
          for (std::size_t x = lo[0]; x < lo[0] + span; ++x) chunk.cell_lut[(z * side + y) * side + x] = std::uint32_t(c);
    }
    out.push_back(std::move(chunk));
  }
  return out;
}

}  // namespace probeforge::bake
