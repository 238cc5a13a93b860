// The gridded triangle of the CPU reference tessellator (the talk's "Parallelization"
// slides): a base triangle at LOD L is cut into N = 2^L segments per edge, N^2 triangles.
//
// Grid coordinates: vertex (x, y) with y = 0 .. N the row and x = 0 .. N - y along it, at
// barycentric (u, v) = (x / N, y / N) of the base triangle (w = 1 - u - v). Row y holds
// N + 1 - y vertices; triangle row y (between vertex rows y and y + 1) holds 2 (N - y) - 1
// triangles: x_tri = 2k is the "up" triangle (k, y), (k + 1, y), (k, y + 1); x_tri = 2k + 1
// the "down" triangle (k + 1, y), (k + 1, y + 1), (k, y + 1). Both wind like the base
// triangle (u, v, w) = (1, 0, 0) -> (0, 1, 0) ... in (x, y) order, counter-clockwise in the
// (u, v) plane.
//
// Closed forms (the talk's InitTriangleProperties, checked exhaustively for L = 0 .. 7):
//   num_edges = 1 << L, num_edge_verts = num_edges + 1,
//   num_verts = (num_edge_verts^2 + num_edge_verts) >> 1, index_count = 3 << (2 L);
//   vertex_index(x, y) = x + num_edge_verts * y - ((y * y - y) >> 1)
//     (rows before y hold sum of (N + 1 - r) = (N + 1) y - y (y - 1) / 2 vertices: exact);
//   triangle_index(x_tri, y) = x_tri + (2 N - 1) y - (y * y - y)
//     (rows before y hold sum of (2 (N - r) - 1) = (2 N - 1) y - y (y - 1) triangles). The slide
//     prints "- ((y*y - y) >> 1)", half the correction: from LOD 2 on it leaves slots unused
//     and puts the last rows past N^2 - 1, outside the index buffer (test:
//     ThePrintedTriangleIndexLeavesHolesAndRunsPastTheEnd);
//   worker_grid_coord(i) (the talk's GetUV): w = num_edge_verts, y = i / w, x = i - w y;
//     x < w - y ? (x, y) : (w - x - 1, w - y). It folds vertex rows y and N + 1 - y into one
//     row of w workers, so num_verts workers cover every vertex exactly once, in an order
//     of their own: a worker writes its vertex at vertex_index(worker_grid_coord(i)), which
//     in general is not i.
#pragma once

#include <array>
#include <cstdint>

namespace probeforge::runtime {

inline constexpr std::uint32_t kMaxTessellationLod = 7;  // 1 to 16K triangles a base triangle

struct TriangleGrid {
  std::uint32_t lod = 0;
  std::uint32_t num_edges = 1, num_edge_verts = 2, num_verts = 3, index_count = 3;
};

constexpr TriangleGrid make_triangle_grid(std::uint32_t lod) {
  TriangleGrid g;
  g.lod = lod > kMaxTessellationLod ? kMaxTessellationLod : lod;
  g.num_edges = 1u << g.lod;
  g.num_edge_verts = g.num_edges + 1;
  g.num_verts = (g.num_edge_verts * g.num_edge_verts + g.num_edge_verts) >> 1;
  g.index_count = 3u << (g.lod * 2);
  return g;
}

inline std::uint32_t vertex_index(const TriangleGrid& g, std::uint32_t x, std::uint32_t y) {
  return x + g.num_edge_verts * y - ((y * y - y) >> 1);
}

inline std::uint32_t triangle_index(const TriangleGrid& g, std::uint32_t x_tri, std::uint32_t y) {
  return x_tri + (g.num_edges * 2 - 1) * y - (y * y - y);
}

inline std::array<std::uint32_t, 2> worker_grid_coord(const TriangleGrid& g, std::uint32_t index) {
  const std::uint32_t w = g.num_edge_verts;
  const std::uint32_t y = index / w, x = index - w * y;
  if (x < w - y) return {x, y};
  return {w - x - 1, w - y};
}

// The three grid vertices of triangle (x_tri, y), in winding order.
inline std::array<std::array<std::uint32_t, 2>, 3> triangle_vertices(std::uint32_t x_tri, std::uint32_t y) {
  const std::uint32_t k = x_tri >> 1;
  if ((x_tri & 1u) == 0) return {{{k, y}, {k + 1, y}, {k, y + 1}}};
  return {{{k + 1, y}, {k + 1, y + 1}, {k, y + 1}}};
}

inline std::uint32_t triangles_in_row(const TriangleGrid& g, std::uint32_t y) { return 2 * (g.num_edges - y) - 1; }

}  // namespace probeforge::runtime
