// Tessellator passes 3 and 4, "Setup work" and "Tessellate": split each allocated triangle
// into work items (runs of at most `workers_per_item` vertex slots, and runs of triangle
// rows, so a large triangle spreads over many workers; a triangle with no more vertices and
// triangles than that is one item), then run them: a vertex item writes the SubD vertices of
// its run of slots, slot s (from first_vertex) holding the grid vertex that vertex_index()
// puts there; a row item writes the three indices of each triangle of its rows at
// first_index + 3 * triangle_index(...) (tessellation_grid.h). Indices are absolute into the
// vertex pool; vertices are reused within the triangle. (The talk's GPU worker i computes its
// vertex at worker_grid_coord(i), GetUV, and writes it at vertex_index() of that: the same
// pools, in another order; the CPU walks slots in order, so a run is one contiguous copy.)
//
// Grid vertex (x, y) of base triangle (p0, p1, p2) is p0 + (x / N)(p1 - p0) + (y / N)(p2 - p0):
// its SubD barycentrics are u = (N - x - y) / N (weight of p0) and v = x / N (weight of p1),
// exact (subd_vertex.h). Its displacement comes from the material as a function of the
// undisplaced point (`displace`, may be empty: none), so triangles sharing a point displace
// it alike. Morphing is pass 5 (tessellation_morph.h).
//
// subd_position() is what a vertex shader does with a SubD vertex. A corner (a weight of 1)
// is the base vertex itself; on an edge of the base triangle (one weight zero) it
// interpolates from the end with the smaller position (x, then y, then z; ties by index)
// toward the other. So triangles sharing an edge or a corner, which list them in different
// orders or hold copies of its vertices, decode the same grid points to the same bits (no
// cracks from rounding).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "probeforge/formats/subd_vertex.h"
#include "probeforge/runtime/tessellation_allocate.h"

namespace probeforge::runtime {

// What a work item covers of its triangle.
enum class WorkPart : std::uint8_t {
  vertices,  // vertex slots [first, first + count)
  rows,      // triangle rows [first, first + count)
  whole,     // every vertex and every row: a triangle small enough for one item; first 0,
             // count its vertex count (tessellate() takes the LOD from it, not the tallies)
};

struct TessellationWork {
  std::uint32_t triangle = 0;
  WorkPart part = WorkPart::vertices;
  std::uint32_t first = 0, count = 0;
};

inline constexpr std::uint32_t kDefaultWorkersPerItem = 256;

std::vector<TessellationWork> setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                         std::uint32_t workers_per_item = kDefaultWorkersPerItem);

// The same into `work`, reusing its memory (as allocate_pools' second form does).
void setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                std::uint32_t workers_per_item, std::vector<TessellationWork>& work);

// The displacement of the point at weights (u, v, 1 - u - v) of base triangle `triangle`,
// whose undisplaced point is `base_point`. Whatever it reads per vertex it should blend with
// corner_blend(), the rule base_position() uses, so a point on an edge two triangles share
// gets the same displacement from both.
using Displacement = std::function<std::array<float, 3>(std::uint32_t triangle, float u, float v,
                                                        const std::array<float, 3>& base_point)>;

// How a point of a base triangle blends its corners' per-vertex values: a corner (a weight
// of 1) is that vertex's value exactly (count 1); on an edge (one weight zero) it runs from
// the end with the smaller position, vertex[0], toward vertex[1] by weight[1] (count 2);
// inside, weight[k] of vertex[k] (count 3). count 0 for a bad triangle.
struct CornerBlend {
  std::uint32_t vertex[3] = {0, 0, 0};
  float weight[3] = {0, 0, 0};
  int count = 0;
};
CornerBlend corner_blend(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v);

// True when base vertex a is the end an edge runs from (the smaller position, x then y then
// z, ties by the smaller index): the one direction base_position and morph use for an edge.
inline bool edge_starts_at(const TessellationMesh& mesh, std::uint32_t a, std::uint32_t b) {
  const auto& pa = mesh.positions[a];
  const auto& pb = mesh.positions[b];
  // std::array's < and == spelled out (the same order: the first coordinate that differs
  // decides, a NaN one says no), without the library's three-way compare, which morph()
  // paid three times a triangle.
  if (pa[0] != pb[0]) return pa[0] < pb[0];
  if (pa[1] != pb[1]) return pa[1] < pb[1];
  if (pa[2] != pb[2]) return pa[2] < pb[2];
  return a < b;
}

// Blends per-vertex values (values[vertex]) by `blend`, the same arithmetic as base_position.
template <std::size_t N>
std::array<float, N> blend_values(const CornerBlend& blend, const std::array<float, N>* values) {
  std::array<float, N> out{};
  if (blend.count == 1) return values[blend.vertex[0]];
  if (blend.count == 2) {
    const auto& a = values[blend.vertex[0]];
    const auto& b = values[blend.vertex[1]];
    for (std::size_t c = 0; c < N; ++c) out[c] = a[c] + blend.weight[1] * (b[c] - a[c]);
    return out;
  }
  if (blend.count == 3)
    for (std::size_t c = 0; c < N; ++c)
      out[c] = blend.weight[0] * values[blend.vertex[0]][c] + blend.weight[1] * values[blend.vertex[1]][c] +
               blend.weight[2] * values[blend.vertex[2]][c];
  return out;
}

// Which code writes the undisplaced pools, in tessellate and in morph (tessellation_morph.h):
// `fastest`, the AVX2 code where the processor has it (else portable); `portable`, the code
// every build has (SSE2 vectors on x86-64 in tessellate, a triangle at a time in morph). Both
// write the same bytes (tested); the choice is there to test and measure them.
enum class TessellatePath : std::uint8_t { fastest, portable };

// Undisplaced, whether tessellate writes the grid vertices of the triangles allocate_pools()
// listed as morphing (allocation.morphing). `write`: the pools hold every triangle's grid
// (for a caller that draws without morphing, or morphs its own way). `leave_to_morph`: it
// writes only their indices, since undisplaced morph() writes every vertex of every listed
// triangle itself, corners and all, and the grid written here would be written over before
// anything reads it: each byte is then written once (what a frame does: `probeforge
// tessellate`, the bench). The pools after morph are the same bytes either way (test:
// TessellationMorph.LeavingTheMorphingVerticesToMorphGivesTheSamePools); between the passes a
// listed triangle's vertices are whatever the pool held. The allocation must be of these
// tallies. Displaced, every vertex is written (morph writes only those that move).
enum class MorphingVertices : std::uint8_t { write, leave_to_morph };

// Runs every work item (any order gives the same pools). The pools must hold the
// allocation's vertices_used and indices_used entries (allocate_pools never places anything
// past them); smaller pools get nothing written and false back. An item that does not fit its
// triangle's LOD or the allocation (a work list from another allocation, or tallies changed
// since setup_work) is skipped, never read or written past an end (test:
// Tessellator.PassesGivenInputsThatDisagreeWriteNothingPastThePools).
bool tessellate(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                const PoolAllocation& allocation, const std::vector<TessellationWork>& work,
                const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool,
                std::vector<std::uint32_t>& index_pool, TessellatePath path = TessellatePath::fastest,
                MorphingVertices morphing = MorphingVertices::write);

// Some of the work items alone (a subrange of setup_work's list): what one thread runs of
// the pass. Items write disjoint parts of the pools, so calls for ranges that do not overlap
// may run at once on one pair of pools; the pools' bytes are the same however the list is
// split (tessellation_split.h splits it by pool bytes, whole triangles to a range).
bool tessellate_items(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                      const PoolAllocation& allocation, std::span<const TessellationWork> work,
                      const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool,
                      std::vector<std::uint32_t>& index_pool, TessellatePath path = TessellatePath::fastest,
                      MorphingVertices morphing = MorphingVertices::write);

std::array<float, 3> subd_position(const TessellationMesh& mesh, const formats::SubdVertex& vertex);

// The undisplaced point of base triangle `triangle` at weights (u, v, 1 - u - v), by the same
// corner / edge / interior rules as subd_position; {0, 0, 0} for a bad triangle. With
// mesh.pn_triangles (and normals), the PN triangle's point: on an edge, the edge's cubic,
// which depends only on its two ends and their normals, evaluated from the edge's start, so
// both triangles of an edge give the same bits; inside, the full cubic patch.
std::array<float, 3> base_position(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v);

// Encodes a SubD vertex at (u, v) of `triangle`, displaced by `displace` at its undisplaced
// point (as decoded, so every writer of that point sees the same one).
formats::SubdVertex make_subd_vertex(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v,
                                     const Displacement& displace);

}  // namespace probeforge::runtime
