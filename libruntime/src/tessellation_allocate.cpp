#include "probeforge/runtime/tessellation_allocate.h"

namespace probeforge::runtime {

PoolAllocation allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools) {
  PoolAllocation out;
  allocate_pools(tallies, pools, out);
  return out;
}

void allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools, PoolAllocation& out) {
  std::vector<std::uint32_t> first_vertex = std::move(out.first_vertex), first_index = std::move(out.first_index);
  std::vector<std::uint32_t> morphing = std::move(out.morphing);
  out = PoolAllocation{};
  out.first_vertex = std::move(first_vertex);
  out.first_index = std::move(first_index);
  out.morphing = std::move(morphing);
  out.morphing.clear();
  // Every entry is written below: no fill first (the two arrays are 8 bytes a base triangle).
  out.first_vertex.resize(tallies.size());
  out.first_index.resize(tallies.size());
  std::uint32_t* const first_vertex_out = out.first_vertex.data();
  std::uint32_t* const first_index_out = out.first_index.data();
  const TriangleTally* const all = tallies.data();
  const std::size_t count = tallies.size();
  std::uint64_t v = 0, i = 0;  // 64-bit: the sums cannot wrap before the check
  for (std::size_t t = 0; t < count; ++t) {
    const TriangleTally& tally = all[t];
    std::uint32_t fv = kNotAllocated, fi = kNotAllocated;
    if (tally.visible) {
      if (v + tally.vertices > pools.vertices || i + tally.indices > pools.indices) {
        ++out.dropped;
        out.dropped_vertices += tally.vertices;
        out.dropped_indices += tally.indices;
      } else {
        fv = std::uint32_t(v);
        fi = std::uint32_t(i);
        v += tally.vertices;
        i += tally.indices;
        ++out.allocated;
        // What morph() would otherwise ask of every triangle (a NaN edge LOD is not whole).
        const float whole = float(tally.lod);
        if (tally.lod != 0 &&
            !(tally.edge_lods[0] == whole && tally.edge_lods[1] == whole && tally.edge_lods[2] == whole))
          out.morphing.push_back(std::uint32_t(t));
      }
    }
    first_vertex_out[t] = fv;
    first_index_out[t] = fi;
  }
  out.vertices_used = std::uint32_t(v);
  out.indices_used = std::uint32_t(i);
  out.draw.index_count = out.indices_used;
}

}  // namespace probeforge::runtime
