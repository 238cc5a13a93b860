#include "probeforge/runtime/tessellation_split.h"

#include <algorithm>

namespace probeforge::runtime {

std::vector<TessellationPart> split_tessellation(const std::vector<TessellationWork>& work,
                                                 const PoolAllocation& allocation, std::uint32_t triangle_count,
                                                 std::uint32_t parts) {
  const std::uint32_t count = std::max(parts, 1u);
  // An item's place in the pools' bytes: where its triangle starts, 12 bytes a vertex and 4
  // an index before it. Every item of a triangle has the same place, so the first item at or
  // past a cut is the first of its triangle, and triangles never straddle two parts.
  const auto bytes_before = [&](const TessellationWork& w) {
    // setup_work never lists a triangle the allocation does not place; a list that does sorts
    // last, never read past the allocation.
    if (w.triangle >= allocation.first_vertex.size() || w.triangle >= allocation.first_index.size())
      return ~std::uint64_t(0);
    const std::uint32_t v = allocation.first_vertex[w.triangle], i = allocation.first_index[w.triangle];
    if (v == kNotAllocated || i == kNotAllocated) return ~std::uint64_t(0);
    return 12 * std::uint64_t(v) + 4 * std::uint64_t(i);
  };
  const std::uint64_t total = 12 * std::uint64_t(allocation.vertices_used) + 4 * std::uint64_t(allocation.indices_used);
  std::vector<TessellationPart> out(count);
  std::size_t item = 0;
  std::uint32_t triangle = 0;
  for (std::uint32_t k = 0; k < count; ++k) {
    TessellationPart& p = out[k];
    p.first_item = item;
    p.first_triangle = triangle;
    if (k + 1 == count) {
      item = work.size();
      triangle = std::max(triangle, triangle_count);
    } else {
      const std::uint64_t cut = total / count * (k + 1) + total % count * (k + 1) / count;
      const auto it = std::partition_point(work.begin() + std::ptrdiff_t(item), work.end(),
                                           [&](const TessellationWork& w) { return bytes_before(w) < cut; });
      item = std::size_t(it - work.begin());
      // The next part starts at the cut's triangle; morph ranges must also cover the
      // unallocated triangles between, which any part may take (morph skips them).
      if (item < work.size()) triangle = std::max(triangle, std::min(work[item].triangle, triangle_count));
    }
    p.end_item = item;
    p.end_triangle = triangle;
  }
  return out;
}

}  // namespace probeforge::runtime
