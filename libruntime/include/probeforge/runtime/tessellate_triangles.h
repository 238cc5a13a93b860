// Tessellator passes 3 and 4, "Setup work" and "Tessellate": split each allocated triangle
// into work items (runs of at most `workers_per_item` vertex workers, and runs of triangle
// rows, so a large triangle spreads over many workers), then run them: vertex worker i of a
// triangle at LOD L writes the SubD vertex of grid vertex worker_grid_coord(i) at
// first_vertex + vertex_index(...); a row item writes the three indices of each triangle of
// its rows at first_index + 3 * triangle_index(...) (tessellation_grid.h). Indices are
// absolute into the vertex pool; vertices are reused within the triangle.
//
// Grid vertex (x, y) of base triangle (p0, p1, p2) is p0 + (x / N)(p1 - p0) + (y / N)(p2 - p0):
// its SubD barycentrics are u = (N - x - y) / N (weight of p0) and v = x / N (weight of p1),
// exact (subd_vertex.h). Its displacement comes from the material as a function of the
// undisplaced point (`displace`, may be empty: none), so triangles sharing a point displace
// it alike. Morphing is pass 5 (tessellation_morph.h).
//
// subd_position() is what a vertex shader does with a SubD vertex. A corner (a weight of 1)
// is the base vertex itself; on an edge of the base triangle (one weight zero) it
// interpolates from the end with the lower mesh index toward the other. So triangles
// sharing an edge or a corner, which list them in different orders, decode the same grid
// points to the same bits (no cracks from rounding).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "probeforge/formats/subd_vertex.h"
#include "probeforge/runtime/tessellation_allocate.h"

namespace probeforge::runtime {

struct TessellationWork {
  std::uint32_t triangle = 0;
  bool rows = false;                // false: vertex workers [first, first + count); true: triangle rows
  std::uint32_t first = 0, count = 0;
};

std::vector<TessellationWork> setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                         std::uint32_t workers_per_item = 256);

using Displacement = std::function<std::array<float, 3>(const std::array<float, 3>& position)>;

// Runs every work item (any order gives the same pools). The pools must hold pools.vertices
// and pools.indices entries (allocate_pools never places anything past them).
void tessellate(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                const std::vector<TessellationWork>& work, const Displacement& displace,
                std::vector<formats::SubdVertex>& vertex_pool, std::vector<std::uint32_t>& index_pool);

std::array<float, 3> subd_position(const TessellationMesh& mesh, const formats::SubdVertex& vertex);

// The undisplaced point of base triangle `triangle` at weights (u, v, 1 - u - v), by the same
// corner / edge / interior rules as subd_position; {0, 0, 0} for a bad triangle.
std::array<float, 3> base_position(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v);

// Encodes a SubD vertex at (u, v) of `triangle`, displaced by `displace` at its undisplaced
// point (as decoded, so every writer of that point sees the same one).
formats::SubdVertex make_subd_vertex(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v,
                                     const Displacement& displace);

}  // namespace probeforge::runtime
