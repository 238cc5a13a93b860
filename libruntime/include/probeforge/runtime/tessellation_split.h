// Running tessellate and morph on several threads (the talk's "Parallelization": its GPU runs
// every work item at once; a CPU runs ranges of them, one a thread). split_tessellation()
// cuts setup_work's list into `parts` ranges of about equal pool bytes, each ending at a
// whole base triangle, so that part k's thread runs tessellate_items() on its items and then
// morph_triangles() on its triangles, without waiting for any other part: no two parts
// write the same vertex or index, and a triangle's morph reads only what its own part's
// tessellate wrote. The pools are then the same bytes for any number of parts and any order
// of running them (test: TessellationSplit.*), which is what the talk's prefix sums are for.
//
// An engine runs the parts on its own job system; libruntime starts no threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_allocate.h"

namespace probeforge::runtime {

struct TessellationPart {
  std::size_t first_item = 0, end_item = 0;            // work items [first_item, end_item)
  std::uint32_t first_triangle = 0, end_triangle = 0;  // base triangles [first, end), for morph
};

// Exactly max(parts, 1) parts, in order: their items cover the list and their triangles
// [0, triangle_count) once each; a part may be empty (fewer triangles than parts, or one
// triangle's items outweighing the rest). `work` must be setup_work's list for `allocation`
// (items in base-triangle order, as allocate_pools places them).
std::vector<TessellationPart> split_tessellation(const std::vector<TessellationWork>& work,
                                                 const PoolAllocation& allocation, std::uint32_t triangle_count,
                                                 std::uint32_t parts);

}  // namespace probeforge::runtime
