#include "probeforge/runtime/tessellation_allocate.h"

namespace probeforge::runtime {

PoolAllocation allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools) {
  PoolAllocation out;
  allocate_pools(tallies, pools, out);
  return out;
}

void allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools, PoolAllocation& out) {
  std::vector<std::uint32_t> first_vertex = std::move(out.first_vertex), first_index = std::move(out.first_index);
  out = PoolAllocation{};
  out.first_vertex = std::move(first_vertex);
  out.first_index = std::move(first_index);
  out.first_vertex.assign(tallies.size(), kNotAllocated);
  out.first_index.assign(tallies.size(), kNotAllocated);
  std::uint64_t v = 0, i = 0;  // 64-bit: the sums cannot wrap before the check
  for (std::size_t t = 0; t < tallies.size(); ++t) {
    const TriangleTally& tally = tallies[t];
    if (!tally.visible) continue;
    if (v + tally.vertices > pools.vertices || i + tally.indices > pools.indices) {
      ++out.dropped;
      out.dropped_vertices += tally.vertices;
      out.dropped_indices += tally.indices;
      continue;
    }
    out.first_vertex[t] = std::uint32_t(v);
    out.first_index[t] = std::uint32_t(i);
    v += tally.vertices;
    i += tally.indices;
    ++out.allocated;
  }
  out.vertices_used = std::uint32_t(v);
  out.indices_used = std::uint32_t(i);
  out.draw.index_count = out.indices_used;
}

}  // namespace probeforge::runtime
