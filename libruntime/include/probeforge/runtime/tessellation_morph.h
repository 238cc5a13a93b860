// Tessellator pass 5, "Morph" (the talk's "Morphing", "Edge Morphing", "T-Junctions"): a
// triangle tessellated at LOD L = ceil(f) for a fractional LOD f slides its vertices toward
// where LOD L - 1 has them, by m = L - f, so LODs blend instead of popping; vertices on a base
// edge follow that edge's own LOD instead, the same way from both triangles sharing it, so
// there are no cracks and no T-junctions.
//
// Interior vertex (x, y) of the N = 2^L grid, by the parity of its coordinates (an odd one
// lies on an edge of the coarser grid and slides along it):
//   x odd, y even -> (x - m, y);  x even, y odd -> (x, y - m);  both odd -> (x + m, y - m);
//   both even: stays (it exists at L - 1). In integers on the stored weights (1/2048 steps):
//   m is taken once a triangle in 1/65536ths, M = round(65536 m), and each weight moves from
//   its grid value toward its target's by d steps -> sign(d) round(M |d| / 65536), halves
//   away from the grid point (morph_fixed, morph_toward); corner 0 takes the rest. So the
//   vertices that slide a whole grid step all move by the same steps. At m = 1 the fine
//   triangles collapse onto exactly the coarse grid's triangles (test:
//   AtFullMorphTheGridIsTheCoarserGrid); between, none flips. A vertex whose target lies on the triangle's boundary slides toward where the edge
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

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "probeforge/formats/subd_vertex.h"
#include "probeforge/runtime/tessellate_triangles.h"

namespace probeforge::runtime {

// Continuity, the point of morphing: moving the camera by 1 mm, across whole-LOD boundaries
// too, moves the tessellated surface (every output vertex to the surface on the other side
// of the step, both ways) by less than this: one step of the SubD vertex's 1/2048
// barycentric rounding along the base triangle's longest edge, plus 0.1 mm of smooth motion.
// (Measured: 0.19 mm on a patch of 0.5 m triangles, bound 0.45 mm. Test:
// TessellationWatertight.MovingTheCameraOneMillimetreMovesTheSurfaceByLessThanTheBound.)
inline double morph_surface_step_bound_m(double longest_base_edge_m) { return longest_base_edge_m / 2048 + 1e-4; }

// Interior rule above, in grid units, before the slide is rounded to whole steps (exposed
// for tests).
std::array<double, 2> morph_interior(std::uint32_t x, std::uint32_t y, double m);

// The interior rule's integers: M = round(65536 m) for m clamped to [0, 1] (NaN: 0); the
// steps a weight moves for a difference of `delta_steps` to its target; and the slide of a
// vertex whose target is a whole grid step away at LOD `lod` (at m = 1 that grid step).
inline std::uint32_t morph_fixed(double m) {
  const double c = m == m ? std::clamp(m, 0.0, 1.0) : 0.0;
  return std::uint32_t(formats::subd_round(c * 65536.0));
}
inline std::int32_t morph_toward(std::int32_t delta_steps, std::uint32_t fixed_m) {
  // Without branches (the sign of a row's differences alternates): |d|, then the sign back.
  const std::int64_t d = delta_steps, sign = d >> 63;  // 0 or -1
  const std::int64_t moved = std::int64_t((std::uint64_t((d ^ sign) - sign) * fixed_m + 32768u) >> 16);
  return std::int32_t((moved ^ sign) - sign);
}
std::uint32_t morph_interior_steps(std::uint32_t lod, double m);

// Edge rule above: the morphed fraction of the way from the edge's start, given the step j
// from the start at grid LOD L, and the edge's LOD.
double morph_edge(std::uint32_t j, std::uint32_t lod, float edge_lod);

// The same rule with what depends only on the edge worked out once (morph() walks every
// vertex of an edge): edge_morph(lod, e).at(j) is morph_edge(j, lod, e), which calls it.
struct EdgeMorph {
  std::uint32_t shift = 0;          // L - E: grid steps per step of the edge's own resolution
  std::uint32_t grid_steps = 2048;  // 2048 / 2^E
  std::uint32_t slide_steps = 0;    // what an odd k gives up, rounded: ceil(m_e 2048 / 2^E - 1/2)
  // t in whole 1/2048 steps (k - m_e of the 2^E steps for odd k, rounded half up; k for even).
  std::uint32_t steps_at(std::uint32_t j) const {
    const std::uint32_t k = j >> shift;  // snapped toward the edge's start
    return k * grid_steps - ((k & 1u) ? slide_steps : 0u);
  }
  double at(std::uint32_t j) const { return double(steps_at(j)) / formats::kSubdBarycentricScale; }
};

// Inline: morph() takes three a triangle.
inline EdgeMorph edge_morph(std::uint32_t lod, float edge_lod) {
  // Ceilings by truncation (std::ceil is a libm call without SSE4.1, and was a tenth of
  // morph's time): e is in [0, 7], the slide's value below in [-1/2, 2048).
  const float e = std::clamp(std::isfinite(edge_lod) ? edge_lod : 0.0f, 0.0f, float(lod));
  const std::uint32_t whole = std::uint32_t(e);
  const std::uint32_t level = std::min(lod, float(whole) < e ? whole + 1 : whole);
  EdgeMorph out;
  out.shift = lod - level;
  out.grid_steps = formats::kSubdBarycentricScale >> level;
  // t 2048 = (k - m_e) 2048 / 2^E is exact in double (k < 2^8, m_e = E - e the difference of a
  // float from a small integer, the rest powers of two), and its half-up rounding for odd k
  // is k 2048 / 2^E - ceil(m_e 2048 / 2^E - 1/2): one integer an edge (test:
  // EdgeMorphStepsAreTheRoundedRule).
  const double slide = double(level) - double(e);
  const double v = slide * double(out.grid_steps) - 0.5;
  const std::int32_t c = std::int32_t(v);  // toward zero: v < 0 only in (-1/2, 0), whose ceiling is 0
  out.slide_steps = std::uint32_t(double(c) < v ? c + 1 : c);
  return out;
}

// Morphs the triangles allocate_pools() listed (allocation.morphing): the allocation must be
// of these tallies, or of ones that morph no more triangles. Returns the SubD vertices it
// wrote (12 bytes each). Undisplaced, every vertex of every listed triangle is written,
// moved or not, corners too (cheaper than asking, and tessellate may then leave those
// vertices to this pass: MorphingVertices::leave_to_morph); a listed triangle the tallies
// now put at a whole LOD on every edge gets its grid. Displaced, only the vertices that
// move are written, over the grid tessellate() wrote (a triangle now whole is left alone).
// A pool smaller than the allocation's vertices_used gets nothing (0 back); a listed triangle
// whose tally no longer fits where it was placed (its LOD raised since, or a vertex count
// that is not its LOD's) is left alone: nothing is written past the pool.
// `path`: `fastest` morphs undisplaced triangles of LOD 1 to 5 eight at a time in AVX2
// lanes where the processor has AVX2, `portable` one at a time as every build does; the same
// bytes (test: LanesWriteWhatThePortableWalkWrites).
std::uint64_t morph(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                    const PoolAllocation& allocation, const Displacement& displace,
                    std::vector<formats::SubdVertex>& vertex_pool, TessellatePath path = TessellatePath::fastest);

// morph() for base triangles [first_triangle, end_triangle) alone (end clamped to the
// tallies): what one thread runs of the pass. Ranges that do not overlap write disjoint
// vertices, so they may run at once, each after tessellate() has written its triangles'
// items (tessellation_split.h gives both passes' ranges); their counts add up to morph()'s.
std::uint64_t morph_triangles(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                              const PoolAllocation& allocation, const Displacement& displace,
                              std::vector<formats::SubdVertex>& vertex_pool, std::uint32_t first_triangle,
                              std::uint32_t end_triangle, TessellatePath path = TessellatePath::fastest);

}  // namespace probeforge::runtime
