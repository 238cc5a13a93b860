// Tessellator pass 1, "Cull & tally" (the talk's compute passes): per base triangle, frustum
// and loose back-face culling, a LOD per edge from the closest vertex distance, the
// triangle's LOD, and the vertex and index space it needs.
//
// Edge LOD, for an edge of length l whose nearer end is d from the camera:
//   pixels = l * pixels_per_radian / max(d, 0.01 m)   (the edge's size on screen, roughly)
//   lod    = clamp(log2(pixels / target_edge_pixels), 0, kMaxTessellationLod)
//   beyond ramp_start_m the LOD fades linearly to 0 at ramp_end_m (the talk: "ramped out
//   after 15 meters").
// It depends only on the edge's two end points (min and length are symmetric), never on the
// triangle, so two triangles sharing an edge give it the same LOD bit for bit, in whatever
// order they list its ends, and culling a triangle never changes its neighbours' edges.
// Triangle LOD = min(ceil(max of its three edge LODs), kMaxTessellationLod).
//
// Culling, both conservative by the largest displacement (max_displacement_m): a triangle
// is culled when its box grown by it lies wholly outside one frustum plane, or (loose
// back-face) when the camera is behind the triangle's plane by more than it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellation_grid.h"

namespace probeforge::runtime {

struct TessellationMesh {
  const std::array<float, 3>* positions = nullptr;
  std::size_t vertex_count = 0;
  const std::uint32_t* indices = nullptr;  // three per triangle
  std::size_t triangle_count = 0;
  // Optional, three per triangle: 1 where edge k (corner k to k + 1) belongs to a triangle
  // the bake flagged as a sliver. Such edges are capped at LodSettings::sliver_max_lod, so a
  // flagged triangle (all its edges capped) is too, and its neighbours agree on the shared
  // edge. It must be the same for both triangles of an edge (tessellation_chunks.h keys it
  // by the edge's end positions).
  const std::uint8_t* capped_edges = nullptr;
  // Optional PN-triangle smoothing of the base surface (Vlachos et al. 2001; the talk used it
  // "sometimes"): with per-vertex unit normals, base_position() evaluates the cubic Bezier
  // triangle instead of the flat one (tessellate_triangles.h says how edges stay shared).
  const std::array<float, 3>* normals = nullptr;
  bool pn_triangles = false;
};

struct TessellationCamera {
  std::array<double, 3> position{0, 0, 0};
  // Inside when a x + b y + c z + d >= 0; unused planes all zero.
  std::array<std::array<double, 4>, 6> frustum{};
  double pixels_per_radian = 1000;  // viewport height / vertical field of view
};

struct LodSettings {
  float target_edge_pixels = 8;
  float ramp_start_m = 15, ramp_end_m = 20;
  float max_displacement_m = 1;
  // The talk's LOD follows a triangle's longest edge, so a sliver's short edges are
  // over-tessellated; a flagged sliver's edges stop here (LOD 2: 16 triangles), whatever the
  // camera. A sliver has little area to show detail on.
  std::uint32_t sliver_max_lod = 2;
};

float edge_lod(const std::array<float, 3>& a, const std::array<float, 3>& b, const TessellationCamera& camera,
               const LodSettings& settings);

struct TriangleTally {
  bool visible = false;
  std::array<float, 3> edge_lods{};  // edge k runs from corner k to corner k + 1
  std::uint32_t lod = 0;
  std::uint32_t vertices = 0, indices = 0;  // 0 when culled
};

struct TallyTotals {
  std::size_t visible = 0, culled_frustum = 0, culled_backface = 0, bad_index = 0;
  std::size_t sliver_capped = 0;  // visible triangles whose LOD a sliver cap lowered
  std::uint64_t vertices = 0, indices = 0;
};

// A triangle with an index past vertex_count is culled and counted (never read).
TallyTotals cull_and_tally(const TessellationMesh& mesh, const TessellationCamera& camera, const LodSettings& settings,
                           std::vector<TriangleTally>& out);

// The same for base triangles [first_triangle, end_triangle) alone, into `out`, which must
// already hold mesh.triangle_count tallies (nothing is written past out.size()): what one
// thread runs of the pass. Each tally depends on its own triangle only, so ranges that do
// not overlap may run at once; their totals add up to cull_and_tally()'s.
TallyTotals cull_and_tally_triangles(const TessellationMesh& mesh, const TessellationCamera& camera,
                                     const LodSettings& settings, std::vector<TriangleTally>& out,
                                     std::size_t first_triangle, std::size_t end_triangle);

// Totals of two ranges as one.
inline TallyTotals& operator+=(TallyTotals& a, const TallyTotals& b) {
  a.visible += b.visible;
  a.culled_frustum += b.culled_frustum;
  a.culled_backface += b.culled_backface;
  a.bad_index += b.bad_index;
  a.sliver_capped += b.sliver_capped;
  a.vertices += b.vertices;
  a.indices += b.indices;
  return a;
}

}  // namespace probeforge::runtime
