// Tessellator pass 2, "Allocate & prep indirect": contiguous ranges in fixed-size global
// vertex and index pools, by prefix sums in base-triangle order (so the output is the same
// on every run, unlike GPU atomics), and the indirect draw arguments. A visible triangle
// whose vertices or indices do not fit in what is left is dropped whole and counted; later,
// smaller triangles may still fit. Nothing is ever placed past a pool's end.
#pragma once

#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellation_lod.h"

namespace probeforge::runtime {

inline constexpr std::uint32_t kNotAllocated = 0xFFFFFFFFu;

struct PoolSizes {
  std::uint32_t vertices = 1u << 20;
  std::uint32_t indices = 3u << 20;
};

// As DrawIndexedIndirect arguments: one draw of every allocated index.
struct IndirectDraw {
  std::uint32_t index_count = 0, instance_count = 1, first_index = 0;
  std::int32_t base_vertex = 0;
  std::uint32_t first_instance = 0;
};

struct PoolAllocation {
  std::vector<std::uint32_t> first_vertex, first_index;  // per base triangle; kNotAllocated if none
  // The morph pass's dispatch (the talk's "prep indirect compute"): the allocated triangles
  // that morph, in order: LOD 1 or more and an edge LOD that is not the triangle's whole
  // LOD. morph() runs these alone, so a frame that morphs little pays little for the rest.
  std::vector<std::uint32_t> morphing;
  std::uint32_t vertices_used = 0, indices_used = 0;
  std::size_t allocated = 0, dropped = 0;                 // visible triangles placed / dropped
  std::uint64_t dropped_vertices = 0, dropped_indices = 0;
  IndirectDraw draw;
};

PoolAllocation allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools);

// The same into `out`, reusing its vectors' memory, as cull_and_tally() reuses its tallies:
// a frame loop keeps one PoolAllocation and allocates nothing per frame. (Measured on the
// bench's 100K-triangle terrain: no faster than the fresh form there, glibc reusing the
// freed blocks; it is for allocators and frame budgets that do not.)
void allocate_pools(const std::vector<TriangleTally>& tallies, const PoolSizes& pools, PoolAllocation& out);

}  // namespace probeforge::runtime
