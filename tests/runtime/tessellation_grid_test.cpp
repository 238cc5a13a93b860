// The gridded triangle's closed forms, checked exhaustively for every LOD 0 .. 7 against
// counting, and the printed slide formulas checked for what they really do.
#include "probeforge/runtime/tessellation_grid.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <vector>

using namespace probeforge::runtime;

namespace {

// The slide's GetTriangleIndex as printed.
std::uint32_t printed_triangle_index(const TriangleGrid& g, std::uint32_t x_tri, std::uint32_t y) {
  return x_tri + (g.num_edges * 2 - 1) * y - ((y * y - y) >> 1);
}

}  // namespace

TEST(TessellationGrid, ClosedFormsMatchCounting) {
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::uint32_t verts = 0, tris = 0;
    for (std::uint32_t y = 0; y <= g.num_edges; ++y) verts += g.num_edges + 1 - y;
    for (std::uint32_t y = 0; y < g.num_edges; ++y) tris += triangles_in_row(g, y);
    EXPECT_EQ(g.num_verts, verts) << lod;
    EXPECT_EQ(g.index_count, 3 * tris) << lod;
    EXPECT_EQ(tris, g.num_edges * g.num_edges) << lod;
  }
  EXPECT_EQ(make_triangle_grid(7).index_count / 3, 16384u);  // the talk's "1 tri -> 16K tris"
  EXPECT_EQ(make_triangle_grid(3).num_verts, 45u);            // "LOD3: 45 verts, 192 indices"
  EXPECT_EQ(make_triangle_grid(3).index_count, 192u);
  EXPECT_EQ(make_triangle_grid(99).lod, kMaxTessellationLod);
}

TEST(TessellationGrid, VertexIndexIsRowMajorAndABijection) {
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::uint32_t expect = 0;
    for (std::uint32_t y = 0; y <= g.num_edges; ++y)
      for (std::uint32_t x = 0; x + y <= g.num_edges; ++x) ASSERT_EQ(vertex_index(g, x, y), expect++) << lod;
    EXPECT_EQ(expect, g.num_verts);
  }
}

TEST(TessellationGrid, TriangleIndexGivesEveryTriangleItsOwnSlot) {
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::uint32_t expect = 0;
    for (std::uint32_t y = 0; y < g.num_edges; ++y)
      for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) ASSERT_EQ(triangle_index(g, t, y), expect++) << lod;
    EXPECT_EQ(expect * 3, g.index_count);
  }
}

TEST(TessellationGrid, ThePrintedTriangleIndexLeavesHolesAndRunsPastTheEnd) {
  // From LOD 2 on, the slide's "- ((y*y - y) >> 1)" subtracts half of what the rows before
  // y are short of: slots go unused and the last rows land past N^2 - 1, outside the index
  // buffer. LOD 0 and 1 are too small to show it.
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::set<std::uint32_t> slots;
    std::uint32_t largest = 0;
    for (std::uint32_t y = 0; y < g.num_edges; ++y)
      for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) {
        slots.insert(printed_triangle_index(g, t, y));
        largest = std::max(largest, printed_triangle_index(g, t, y));
      }
    const std::uint32_t n2 = g.num_edges * g.num_edges;
    if (lod < 2) {
      EXPECT_EQ(largest, n2 - 1) << lod;
    } else {
      EXPECT_GE(largest, n2) << lod;      // past the end
      EXPECT_EQ(slots.size(), n2) << lod;  // distinct, but not 0 .. N^2 - 1
    }
  }
}

TEST(TessellationGrid, WorkerCoordinatesCoverEveryVertexOnceInTheirOwnOrder) {
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::vector<int> seen(g.num_verts, 0);
    bool identity = true;
    for (std::uint32_t i = 0; i < g.num_verts; ++i) {
      const auto c = worker_grid_coord(g, i);
      ASSERT_LE(c[0] + c[1], g.num_edges) << lod << " worker " << i;
      const std::uint32_t v = vertex_index(g, c[0], c[1]);
      ASSERT_LT(v, g.num_verts);
      seen[v] += 1;
      identity = identity && v == i;
    }
    for (std::uint32_t v = 0; v < g.num_verts; ++v) ASSERT_EQ(seen[v], 1) << lod << " vertex " << v;
    EXPECT_EQ(identity, lod <= 1) << lod;  // beyond LOD 1, GetUV does not invert GetVertexIndex
  }
}

TEST(TessellationGrid, TrianglesTileTheBaseTriangleWithoutGapsOrOverlaps) {
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;  // undirected edge -> uses
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    for (std::uint32_t y = 0; y < g.num_edges; ++y)
      for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) {
        const auto v = triangle_vertices(t, y);
        // Twice the signed area in grid units: +1 for every triangle (same winding, same size).
        const long long ax = v[1][0] - (long long)v[0][0], ay = v[1][1] - (long long)v[0][1];
        const long long bx = v[2][0] - (long long)v[0][0], by = v[2][1] - (long long)v[0][1];
        ASSERT_EQ(ax * by - ay * bx, 1) << lod;
        std::uint32_t id[3];
        for (int k = 0; k < 3; ++k) {
          ASSERT_LE(v[std::size_t(k)][0] + v[std::size_t(k)][1], g.num_edges);
          id[k] = vertex_index(g, v[std::size_t(k)][0], v[std::size_t(k)][1]);
        }
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t a = id[k], b = id[(k + 1) % 3];
          edges[{std::min(a, b), std::max(a, b)}] += 1;
          directed[{a, b}] += 1;
        }
      }
    int boundary = 0;
    for (const auto& [e, uses] : edges) {
      ASSERT_LE(uses, 2) << lod;
      boundary += uses == 1;
    }
    for (const auto& [e, uses] : directed) ASSERT_EQ(uses, 1) << lod;  // consistently oriented
    EXPECT_EQ(boundary, int(3 * g.num_edges)) << lod;
  }
}
