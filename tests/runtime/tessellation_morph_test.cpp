// Pass 5, morphing: at full morph the fine grid collapses onto exactly the coarse grid, no
// triangle flips on the way, and two triangles at different LODs sharing an edge put their
// edge vertices at the same bits (no cracks, no T-junctions), displaced alike.
#include "probeforge/runtime/tessellation_morph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <set>

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

double area2(const std::array<double, 2>& a, const std::array<double, 2>& b, const std::array<double, 2>& c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

}  // namespace

TEST(TessellationMorph, AtFullMorphTheGridIsTheCoarserGrid) {
  // In grid units, m = 1: the non-degenerate fine triangles are exactly the coarse grid's
  // triangles, each once, so LOD L fully morphed is LOD L - 1.
  for (std::uint32_t lod = 1; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    std::multiset<std::array<std::int64_t, 6>> got, expect;
    for (std::uint32_t y = 0; y < g.num_edges; ++y)
      for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) {
        const auto v = triangle_vertices(t, y);
        std::array<std::array<double, 2>, 3> p;
        for (int k = 0; k < 3; ++k) p[std::size_t(k)] = morph_interior(v[std::size_t(k)][0], v[std::size_t(k)][1], 1.0);
        const double a = area2(p[0], p[1], p[2]);
        ASSERT_GE(a, 0.0) << "lod " << lod << " flipped";
        if (a == 0) continue;
        EXPECT_EQ(a, 4.0) << "lod " << lod;  // a coarse triangle: twice the grid step
        std::array<std::int64_t, 6> key;
        // Rotate to start at the smallest vertex so the same triangle compares equal.
        int first = 0;
        for (int k = 1; k < 3; ++k)
          if (p[std::size_t(k)] < p[std::size_t(first)]) first = k;
        for (int k = 0; k < 3; ++k) {
          key[std::size_t(2 * k)] = std::llround(p[std::size_t((first + k) % 3)][0]);
          key[std::size_t(2 * k + 1)] = std::llround(p[std::size_t((first + k) % 3)][1]);
        }
        got.insert(key);
      }
    const TriangleGrid c = make_triangle_grid(lod - 1);
    for (std::uint32_t y = 0; y < c.num_edges; ++y)
      for (std::uint32_t t = 0; t < triangles_in_row(c, y); ++t) {
        const auto v = triangle_vertices(t, y);
        std::array<std::array<double, 2>, 3> p;
        for (int k = 0; k < 3; ++k) p[std::size_t(k)] = {2.0 * v[std::size_t(k)][0], 2.0 * v[std::size_t(k)][1]};
        int first = 0;
        for (int k = 1; k < 3; ++k)
          if (p[std::size_t(k)] < p[std::size_t(first)]) first = k;
        std::array<std::int64_t, 6> key;
        for (int k = 0; k < 3; ++k) {
          key[std::size_t(2 * k)] = std::llround(p[std::size_t((first + k) % 3)][0]);
          key[std::size_t(2 * k + 1)] = std::llround(p[std::size_t((first + k) % 3)][1]);
        }
        expect.insert(key);
      }
    EXPECT_EQ(got, expect) << "lod " << lod;
  }
}

TEST(TessellationMorph, NoTriangleFlipsAtAnyMorph) {
  for (std::uint32_t lod = 1; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    for (double m : {0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.999}) {
      double total = 0;
      for (std::uint32_t y = 0; y < g.num_edges; ++y)
        for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) {
          const auto v = triangle_vertices(t, y);
          const double a = area2(morph_interior(v[0][0], v[0][1], m), morph_interior(v[1][0], v[1][1], m),
                                 morph_interior(v[2][0], v[2][1], m));
          ASSERT_GE(a, -1e-12) << "lod " << lod << " m " << m;
          total += a;
        }
      EXPECT_NEAR(total, double(g.num_edges) * g.num_edges, 1e-6) << "lod " << lod << " m " << m;  // still tiles
    }
  }
}

TEST(TessellationMorph, EdgeRuleSnapsAndSlidesTowardTheEdgesStart) {
  // LOD 3 grid (8 steps), edge LOD 1.25: E = 2 (4 segments), m = 0.75.
  EXPECT_EQ(morph_edge(0, 3, 1.25f), 0.0);
  EXPECT_EQ(morph_edge(8, 3, 1.25f), 1.0);
  EXPECT_EQ(morph_edge(4, 3, 1.25f), 0.5);                       // k = 2, even: stays
  EXPECT_NEAR(morph_edge(2, 3, 1.25f), (1 - 0.75) / 4, 1.0 / 4096);  // k = 1, odd: slides
  EXPECT_EQ(morph_edge(3, 3, 1.25f), morph_edge(2, 3, 1.25f));   // snapped onto step 2
  // An edge at exactly its grid's LOD does not move.
  for (std::uint32_t j = 0; j <= 8; ++j) EXPECT_EQ(morph_edge(j, 3, 3.0f), j / 8.0);
}

TEST(TessellationMorph, NeighboursAtDifferentLodsShareEveryEdgePointBitForBit) {
  // Two triangles sharing the edge b-c, listed in opposite orders, forced to LOD 4 and LOD 1;
  // the shared edge has LOD 0.6. After tessellating and morphing, the distinct points either
  // side puts on the shared edge are the same bits, and displaced alike.
  const std::vector<std::array<float, 3>> positions{{0, 0, 0}, {1.3f, 0, 0.1f}, {0.2f, 0, 1.7f}, {1.9f, 0, 1.4f}};
  const std::vector<std::uint32_t> indices{0, 1, 2, 2, 1, 3};  // (a, b, c) and (c, b, d)
  const TessellationMesh mesh{positions.data(), positions.size(), indices.data(), 2};
  std::vector<TriangleTally> t(2);
  t[0].visible = t[1].visible = true;
  t[0].edge_lods = {3.6f, 0.6f, 3.2f};  // edge 1 is b -> c
  t[1].edge_lods = {0.6f, 0.8f, 0.9f};  // edge 0 is c -> b
  t[0].lod = 4;
  t[1].lod = 1;
  for (auto& x : t) {
    x.vertices = make_triangle_grid(x.lod).num_verts;
    x.indices = make_triangle_grid(x.lod).index_count;
  }
  const PoolAllocation a = allocate_pools(t, {1u << 16, 3u << 16});
  std::vector<formats::SubdVertex> vertices(a.vertices_used);
  std::vector<std::uint32_t> idx(a.indices_used);
  const Displacement wave = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
    return std::array<float, 3>{0, 0.05f * std::sin(3.0f * p[0]) * std::cos(2.0f * p[2]), 0};
  };
  tessellate(mesh, t, a, setup_work(t, a), wave, vertices, idx);
  morph(mesh, t, a, wave, vertices);
  // Points of each triangle on the shared edge (weight of the third corner zero).
  std::set<std::array<std::uint32_t, 3>> edge_points[2];
  for (std::uint32_t tri = 0; tri < 2; ++tri)
    for (std::uint32_t i = 0; i < t[tri].vertices; ++i) {
      const formats::SubdVertex& s = vertices[a.first_vertex[tri] + i];
      const formats::SubdVertexValue v = formats::decode_subd_vertex(s);
      const float w_other = tri == 0 ? v.u : 1.0f - v.u - v.v;  // corner a of tri 0, corner d of tri 1
      if (w_other != 0.0f) continue;
      const std::array<float, 3> p = subd_position(mesh, s);
      std::array<std::uint32_t, 3> bits;
      std::memcpy(bits.data(), p.data(), sizeof(bits));
      edge_points[tri].insert(bits);
    }
  EXPECT_EQ(edge_points[0], edge_points[1]);
  EXPECT_EQ(edge_points[0].size(), 3u);  // edge LOD 0.6: E = 1, two segments: ends and a slid midpoint
  // Unmorphed (all edges at the triangle's own LOD) nothing moves: morph is the identity.
  std::vector<TriangleTally> flat = t;
  flat[0].edge_lods = {4, 4, 4};
  flat[1].edge_lods = {1, 1, 1};
  std::vector<formats::SubdVertex> before(a.vertices_used), after;
  tessellate(mesh, flat, a, setup_work(flat, a), wave, before, idx);
  after = before;
  morph(mesh, flat, a, wave, after);
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size() * sizeof(formats::SubdVertex)), 0);
}

// The premise of morph's shortcut (a triangle whose edges all sit at its whole LOD is left
// as tessellated): at m = 0 and e = L the rules give back the grid exactly, for every LOD
// and every step, so the shortcut changes no bit.
TEST(TessellationMorph, MorphAtAWholeLodLeavesTheGridAsTessellated) {
  for (std::uint32_t lod = 1; lod <= kMaxTessellationLod; ++lod) {
    const std::uint32_t n = 1u << lod;
    for (std::uint32_t j = 0; j <= n; ++j) EXPECT_EQ(morph_edge(j, lod, float(lod)), double(j) / n) << lod << " " << j;
    for (std::uint32_t y = 0; y <= n; ++y)
      for (std::uint32_t x = 0; x + y <= n; ++x) {
        const std::array<double, 2> c = morph_interior(x, y, 0.0);
        EXPECT_EQ(c[0], double(x));
        EXPECT_EQ(c[1], double(y));
      }
  }
}
