// Tessellator pass 5, "Morph" (the talk's "Morphing", "Edge Morphing", "T-Junctions"): a
// triangle tessellated at LOD L = ceil(f) for a fractional LOD f slides its vertices toward
// where LOD L - 1 has them, by m = L - f, so LODs blend instead of popping; vertices on a base
// edge follow that edge's own LOD instead, the same way from both triangles sharing it, so
// there are no cracks and no T-junctions.
//
// Interior vertex (x, y) of the N = 2^L grid, by the parity of its coordinates (an odd one
// lies on an edge of the coarser grid and slides along it):
//   x odd, y even -> (x - m, y);  x even, y odd -> (x, y - m);  both odd -> (x + m, y - m);
//   both even: stays (it exists at L - 1). At m = 1 the fine triangles collapse onto exactly
//   the coarse grid's triangles (test: AtFullMorphTheGridIsTheCoarserGrid); between, none
//   flips. A vertex whose target lies on the triangle's boundary slides toward where the edge
//   rule below puts that point, not its grid position: an edge's own LOD can be lower than
//   the triangle's, and at full morph the grid must be the coarser triangle as it is drawn,
//   or the surface jumps when the LOD drops (by 7 mm on the continuity test's patch).
// Edge vertex at step j of the edge's N steps, counted from the edge's start (the talk:
// "choose morph direction using index order"; here the order is edge_starts_at's, by
// position and then index, so copies of an edge's vertices at a UV seam or a chunk border
// agree too), for an edge LOD e, E = ceil(e), m_e = E - e: first snapped to the edge's own
// resolution, k = floor(j / 2^(L - E)) (toward the start), then if k is odd slid toward it
// by m_e: t = (k - m_e) / 2^E of the way from the start. The same (ends, e) give the same t
// on both sides, and t
// is rounded to the SubD vertex's 1/2048 before it is split into weights, so both sides store
// the same weights and decode the same bits (tessellate_triangles.h, subd_position).
// Corners never move. Displacement is sampled again at the morphed point.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellate_triangles.h"

namespace probeforge::runtime {

// Continuity, the point of morphing: moving the camera by 1 mm, across whole-LOD boundaries
// too, moves the tessellated surface (every output vertex to the surface on the other side
// of the step, both ways) by less than this: one step of the SubD vertex's 1/2048
// barycentric rounding along the base triangle's longest edge, plus 0.1 mm of smooth motion.
// (Measured: 0.19 mm on a patch of 0.5 m triangles, bound 0.45 mm. Test:
// TessellationWatertight.MovingTheCameraOneMillimetreMovesTheSurfaceByLessThanTheBound.)
inline double morph_surface_step_bound_m(double longest_base_edge_m) { return longest_base_edge_m / 2048 + 1e-4; }

// Interior rule above, in grid units (exposed for tests).
std::array<double, 2> morph_interior(std::uint32_t x, std::uint32_t y, double m);

// Edge rule above: the morphed fraction of the way from the edge's start, given the step j
// from the start at grid LOD L, and the edge's LOD.
double morph_edge(std::uint32_t j, std::uint32_t lod, float edge_lod);

// The same rule with what depends only on the edge worked out once (morph() walks every
// vertex of an edge): edge_morph(lod, e).at(j) is morph_edge(j, lod, e), which calls it.
struct EdgeMorph {
  std::uint32_t shift = 0;  // L - E: grid steps per step of the edge's own resolution
  double slide = 0;         // m_e
  double step = 1;          // 1 / 2^E, exact
  double at(std::uint32_t j) const;
};
EdgeMorph edge_morph(std::uint32_t lod, float edge_lod);

void morph(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
           const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool);

// morph() without its vector path (what processors without AVX2 run): the same pools bit for
// bit, for tests and for measuring what the vector path buys.
void morph_portable(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                    const PoolAllocation& allocation, const Displacement& displace,
                    std::vector<formats::SubdVertex>& vertex_pool);

}  // namespace probeforge::runtime
