// Pass 5, morphing: at full morph the fine grid collapses onto exactly the coarse grid, no
// triangle flips on the way, and two triangles at different LODs sharing an edge put their
// edge vertices at the same bits (no cracks, no T-junctions), displaced alike.
#include "probeforge/runtime/tessellation_morph.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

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

// The edge rule's steps are worked out in integers (edge_morph): they must be the rule as
// stated, t = (k - m_e) / 2^E for odd k, k / 2^E for even, in double, rounded half up to
// 1/2048: for every LOD and step, over a dense sweep of edge LODs, the float neighbours of
// every exact tie, and random ones.
TEST(TessellationMorph, EdgeMorphStepsAreTheRoundedRule) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> any(0.0f, 7.0f);
  std::vector<float> edge_lods;
  for (int i = 0; i <= 7 * 4096; ++i) edge_lods.push_back(float(i) / 4096.0f);
  for (std::uint32_t level = 1; level <= kMaxTessellationLod; ++level)
    for (std::uint32_t h = 0; h < (formats::kSubdBarycentricScale >> level); ++h) {
      // m_e 2048 / 2^E = h + 1/2: t lands on a half step.
      const float tie = float(double(level) - (double(h) + 0.5) / double(formats::kSubdBarycentricScale >> level));
      edge_lods.insert(edge_lods.end(), {tie, std::nextafter(tie, 0.0f), std::nextafter(tie, 8.0f)});
    }
  for (int i = 0; i < 20000; ++i) edge_lods.push_back(any(rng));
  std::size_t odd_checked = 0;
  for (std::uint32_t lod = 1; lod <= kMaxTessellationLod; ++lod)
    for (const float edge_lod : edge_lods) {
      if (edge_lod > float(lod)) continue;
      const std::uint32_t level = std::min(lod, std::uint32_t(std::ceil(edge_lod)));
      const double slide = double(level) - double(edge_lod), step = 1.0 / double(1u << level);
      const EdgeMorph rule = edge_morph(lod, edge_lod);
      for (std::uint32_t j = 0; j <= (1u << lod); ++j) {
        const std::uint32_t k = j >> (lod - level);
        const double t = (k & 1u) ? (double(k) - slide) * step : double(k) * step;
        const std::uint32_t want = std::uint32_t(formats::subd_round(t * formats::kSubdBarycentricScale));
        ASSERT_EQ(rule.steps_at(j), want) << "lod " << lod << " edge lod " << edge_lod << " step " << j;
        odd_checked += k & 1u;
      }
    }
  EXPECT_GT(odd_checked, 1000000u);
}

// The interior rule's integers: m in 1/65536ths, rounded half up; a move of M / 65536 of a
// difference in whole steps, halves away from the grid point, symmetric in its sign; a whole
// grid step at m = 1, none at m = 0.
TEST(TessellationMorph, InteriorMorphRoundsInWholeSteps) {
  EXPECT_EQ(morph_fixed(0.0), 0u);
  EXPECT_EQ(morph_fixed(1.0), 65536u);
  EXPECT_EQ(morph_fixed(3.0), 65536u);
  EXPECT_EQ(morph_fixed(-1.0), 0u);
  EXPECT_EQ(morph_fixed(std::nan("")), 0u);
  EXPECT_EQ(morph_fixed(0.5 / 65536.0), 1u);
  EXPECT_EQ(morph_fixed(std::nextafter(0.5 / 65536.0, 0.0)), 0u);
  for (std::int32_t d = -2048; d <= 2048; ++d)
    for (std::uint32_t fixed : {0u, 1u, 2u, 255u, 32768u, 40000u, 65535u, 65536u}) {
      const double want = std::floor(double(fixed) * std::fabs(double(d)) / 65536.0 + 0.5);
      ASSERT_EQ(morph_toward(d, fixed), std::int32_t(d < 0 ? -want : want)) << d << " " << fixed;
    }
  for (std::uint32_t lod = 1; lod <= kMaxTessellationLod; ++lod) {
    const std::uint32_t grid = formats::kSubdBarycentricScale >> lod;
    EXPECT_EQ(morph_interior_steps(lod, 0.0), 0u);
    EXPECT_EQ(morph_interior_steps(lod, 1.0), grid);
    for (std::uint32_t h = 0; h < grid; ++h) {
      // M grid / 65536 = h + 1/2 exactly: a tie, rounded up; one M below it rounds down.
      const std::uint32_t tie = (2 * h + 1) * (32768u / grid);
      EXPECT_EQ(morph_interior_steps(lod, tie / 65536.0), h + 1) << lod << " " << h;
      EXPECT_EQ(morph_interior_steps(lod, (tie - 1) / 65536.0), h) << lod << " " << h;
    }
  }
  EXPECT_EQ(morph_interior_steps(0, 0.7), 0u);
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

namespace {

// The morph rules of tessellation_morph.h applied one vertex at a time, each vertex asking
// which part of the triangle it is in: the plain statement of the rules that morph() walks
// edge by edge and by parity.
void morph_vertex_at_a_time(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                            const PoolAllocation& allocation, const Displacement& displace,
                            std::vector<formats::SubdVertex>& pool) {
  for (std::uint32_t t = 0; t < tallies.size(); ++t) {
    if (allocation.first_vertex[t] == kNotAllocated) continue;
    const TriangleTally& tally = tallies[t];
    const TriangleGrid g = make_triangle_grid(tally.lod);
    const std::uint32_t n = g.num_edges;
    if (n < 2) continue;
    std::uint32_t id[3];
    for (int k = 0; k < 3; ++k) id[k] = mesh.indices[3 * std::size_t(t) + std::size_t(k)];
    float f = 0;  // the largest edge LOD, a non-finite one counting as 0
    for (const float e : tally.edge_lods) f = std::max(f, std::isfinite(e) ? e : 0.0f);
    const double m = std::clamp(double(tally.lod) - double(f), 0.0, 1.0);
    auto boundary_weights = [&](std::uint32_t x, std::uint32_t y, float w[3]) {
      int edge = -1;
      std::uint32_t step = 0;
      if (y == 0) edge = 0, step = x;
      else if (x + y == n) edge = 1, step = y;
      else if (x == 0) edge = 2, step = n - y;
      if (edge < 0) return false;
      const int ca = edge, cb = (edge + 1) % 3;
      const bool forward = edge_starts_at(mesh, id[ca], id[cb]);
      const double s = morph_edge(forward ? step : n - step, tally.lod, tally.edge_lods[std::size_t(edge)]);
      w[forward ? ca : cb] = float(1.0 - s);
      w[forward ? cb : ca] = float(s);
      w[3 - ca - cb] = 0.0f;
      return true;
    };
    for (std::uint32_t y = 0; y <= n; ++y)
      for (std::uint32_t x = 0; x + y <= n; ++x) {
        if ((x == 0 && y == 0) || (x == n && y == 0) || (x == 0 && y == n)) continue;
        float w[3];
        if (!boundary_weights(x, y, w)) {
          const std::array<double, 2> full = morph_interior(x, y, 1.0);
          const std::uint32_t tx = std::uint32_t(full[0]), ty = std::uint32_t(full[1]);
          const double scale = formats::kSubdBarycentricScale, step = scale / n;
          double target[3] = {0, double(tx) * step, double(ty) * step};  // in 1/2048 steps
          float tw[3];
          if (boundary_weights(tx, ty, tw))
            for (int c = 1; c < 3; ++c) target[c] = double(tw[c]) * scale;  // exact: the edge rule's steps
          // The rule in doubles: each weight from its grid value toward the target's by M / 65536
          // of the difference, rounded to whole steps, halves away from the grid point.
          const double fixed = std::floor(m * 65536.0 + 0.5);
          double q[3];
          const double grid[3] = {0, double(x) * step, double(y) * step};
          for (int c = 1; c < 3; ++c) {
            const double d = target[c] - grid[c];
            const double moved = std::floor(fixed * std::fabs(d) / 65536.0 + 0.5);
            q[c] = grid[c] + (d < 0 ? -moved : moved);
          }
          q[0] = std::max(0.0, scale - q[1] - q[2]);
          for (int c = 0; c < 3; ++c) w[c] = float(q[c] / scale);
        }
        pool[allocation.first_vertex[t] + vertex_index(g, x, y)] = make_subd_vertex(mesh, t, w[0], w[1], displace);
      }
  }
}

}  // namespace

// morph() skips vertices the rules leave on their grid point and takes each edge's
// fractions once per triangle; what it writes must still be, bit for bit, what the rules
// give each vertex: at every LOD, for edge LODs whole and fractional, above the triangle's
// LOD, negative and NaN, both directions of every edge, displaced or not.
TEST(TessellationMorph, MorphWritesWhatTheRuleGivesForEveryVertex) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> coord(-2, 2);
  std::vector<std::array<float, 3>> positions;
  for (int i = 0; i < 40; ++i) positions.push_back({coord(rng), coord(rng), coord(rng)});
  positions[7] = positions[3];  // a tie: the edge's direction falls to the index order
  std::vector<std::uint32_t> indices;
  const std::uint32_t triangles = 600;
  for (std::uint32_t t = 0; t < triangles; ++t) {
    std::uint32_t a = rng() % 40, b = rng() % 40, c = rng() % 40;
    if (t % 50 == 0) a = 3, b = 7;
    indices.insert(indices.end(), {a, b, c});
  }
  const TessellationMesh mesh{positions.data(), positions.size(), indices.data(), triangles};
  std::vector<TriangleTally> tallies(triangles);
  std::uniform_real_distribution<float> frac(0, 1);
  for (std::uint32_t t = 0; t < triangles; ++t) {
    TriangleTally& x = tallies[t];
    x.visible = true;
    x.lod = t % (kMaxTessellationLod + 1);
    for (float& e : x.edge_lods) {
      const std::uint32_t kind = rng() % 8;
      e = kind == 0   ? float(x.lod)
          : kind == 1 ? float(rng() % (x.lod + 1))
          : kind == 2 ? float(x.lod) + 0.5f
          : kind == 3 ? -0.25f
          : kind == 4 && t % 7 == 0 ? std::nanf("")
                      : float(x.lod) - frac(rng) * float(std::min(x.lod, 2u));
    }
    if (t % 50 == 25) {
      // m = 1/32 at LOD 7: odd interior vertices land on 16 x +/- 1/2 of the 1/2048 steps,
      // exact ties for the rounding of the stored weight.
      x.lod = 7;
      x.edge_lods = {6.96875f, 6.96875f, 6.96875f};
    }
    x.vertices = make_triangle_grid(x.lod).num_verts;
    x.indices = make_triangle_grid(x.lod).index_count;
  }
  const PoolAllocation a = allocate_pools(tallies, {1u << 24, 1u << 26});
  const Displacement wave = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
    return std::array<float, 3>{0.03f * std::sin(5.0f * p[0]), 0.05f * std::cos(3.0f * p[2]), 0};
  };
  std::size_t moved = 0;
  for (const Displacement& d : {Displacement{}, wave}) {
    std::vector<formats::SubdVertex> tessellated(a.vertices_used);
    std::vector<std::uint32_t> idx(a.indices_used);
    tessellate(mesh, tallies, a, setup_work(tallies, a), d, tessellated, idx);
    std::vector<formats::SubdVertex> expect = tessellated;
    morph_vertex_at_a_time(mesh, tallies, a, d, expect);
    std::vector<formats::SubdVertex> got = tessellated;
    const std::uint64_t written = morph(mesh, tallies, a, d, got);
    // What it says it wrote: displaced, exactly the vertices that changed; undisplaced (it
    // writes every vertex it visits), the slots a pool of 0xFF bytes no longer holds there.
    std::uint64_t changed = 0;
    if (d) {
      for (std::size_t k = 0; k < got.size(); ++k)
        changed += std::memcmp(got[k].bytes, tessellated[k].bytes, sizeof(formats::SubdVertex)) != 0;
    } else {
      formats::SubdVertex filler;
      std::memset(filler.bytes, 0xFF, sizeof filler.bytes);
      std::vector<formats::SubdVertex> scratch(a.vertices_used, filler);
      EXPECT_EQ(morph(mesh, tallies, a, d, scratch), written);
      for (const formats::SubdVertex& v : scratch)
        changed += std::memcmp(v.bytes, filler.bytes, sizeof filler.bytes) != 0;
    }
    EXPECT_EQ(written, changed) << (d ? "displaced" : "undisplaced");
    EXPECT_GT(written, 10000u);
    for (std::uint32_t t = 0; t < triangles; ++t)
      for (std::uint32_t i = 0; i < tallies[t].vertices; ++i) {
        const std::size_t k = a.first_vertex[t] + i;
        ASSERT_EQ(std::memcmp(got[k].bytes, expect[k].bytes, sizeof(formats::SubdVertex)), 0)
            << "triangle " << t << " lod " << tallies[t].lod << " slot " << i << " edge lods "
            << tallies[t].edge_lods[0] << " " << tallies[t].edge_lods[1] << " " << tallies[t].edge_lods[2]
            << (d ? " displaced" : "");
        moved += std::memcmp(got[k].bytes, tessellated[k].bytes, sizeof(formats::SubdVertex)) != 0;
      }
  }
  EXPECT_GT(moved, 10000u);  // the comparison covers vertices that move, not only the grid
  // A non-finite edge LOD counts as 0 (it used to make m NaN, and every vertex the interior
  // rule moved collapsed onto corner 2): the same output as the tallies with 0 there.
  std::vector<TriangleTally> zeroed = tallies;
  std::size_t non_finite = 0;
  for (TriangleTally& x : zeroed)
    for (float& e : x.edge_lods)
      if (!std::isfinite(e)) e = 0, ++non_finite;
  ASSERT_GT(non_finite, 5u);
  std::vector<formats::SubdVertex> with_nan(a.vertices_used), with_zero(a.vertices_used);
  std::vector<std::uint32_t> idx(a.indices_used);
  tessellate(mesh, tallies, a, setup_work(tallies, a), {}, with_nan, idx);
  with_zero = with_nan;
  morph(mesh, tallies, a, {}, with_nan);
  morph(mesh, zeroed, a, {}, with_zero);
  EXPECT_EQ(std::memcmp(with_nan.data(), with_zero.data(), with_nan.size() * sizeof(formats::SubdVertex)), 0);

}

// Tessellate may leave the vertices of the triangles on the morph list to morph
// (MorphingVertices::leave_to_morph), which undisplaced writes every vertex of every listed
// triangle, corners included: the pools after both passes are the same bytes as when
// tessellate writes the whole grid first, at every LOD, with items split small and in
// reverse order (the list's cursor searching back), on both copy paths, displaced or not,
// and for listed triangles whose tallies have since come to a whole LOD on every edge (morph
// writes their grid). Between the passes, undisplaced, exactly the listed triangles' slots
// are left as the pool held them.
TEST(TessellationMorph, LeavingTheMorphingVerticesToMorphGivesTheSamePools) {
  std::mt19937 rng(29);
  std::uniform_real_distribution<float> coord(-2, 2), frac(0, 1);
  std::vector<std::array<float, 3>> positions;
  for (int i = 0; i < 30; ++i) positions.push_back({coord(rng), coord(rng), coord(rng)});
  std::vector<std::uint32_t> indices;
  const std::uint32_t triangles = 240;
  for (std::uint32_t t = 0; t < triangles * 3; ++t) indices.push_back(std::uint32_t(rng() % 30));
  const TessellationMesh mesh{positions.data(), positions.size(), indices.data(), triangles};
  std::vector<TriangleTally> tallies(triangles);
  for (std::uint32_t t = 0; t < triangles; ++t) {
    TriangleTally& x = tallies[t];
    x.visible = t % 11 != 5;
    x.lod = (t / 3) % (kMaxTessellationLod + 1);
    for (float& e : x.edge_lods) e = t % 4 == 0 ? float(x.lod) : float(x.lod) - frac(rng) * float(std::min(x.lod, 1u));
    x.vertices = make_triangle_grid(x.lod).num_verts;
    x.indices = make_triangle_grid(x.lod).index_count;
  }
  const PoolAllocation a = allocate_pools(tallies, {1u << 22, 1u << 24});
  ASSERT_GT(a.morphing.size(), 100u);
  // A ninth of the listed triangles now at their whole LOD.
  for (std::size_t k = 0; k < a.morphing.size(); k += 9) {
    TriangleTally& x = tallies[a.morphing[k]];
    x.edge_lods = {float(x.lod), float(x.lod), float(x.lod)};
  }
  std::vector<bool> listed(triangles, false);
  for (const std::uint32_t t : a.morphing) listed[t] = true;
  const Displacement wave = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
    return std::array<float, 3>{0.02f * std::sin(4.0f * p[0]), 0.03f * std::cos(2.0f * p[2]), 0};
  };
  formats::SubdVertex filler;
  std::memset(filler.bytes, 0xFF, sizeof filler.bytes);
  const auto is_filler = [&](const formats::SubdVertex& v) {
    return std::memcmp(v.bytes, filler.bytes, sizeof filler.bytes) == 0;
  };
  int compared = 0;
  for (const bool displaced : {false, true})
    for (const TessellatePath path : {TessellatePath::fastest, TessellatePath::portable})
      for (const std::uint32_t per_item : {kDefaultWorkersPerItem, 7u}) {
        const Displacement d = displaced ? wave : Displacement{};
        const std::vector<TessellationWork> work = setup_work(tallies, a, per_item);
        const std::vector<TessellationWork> reversed(work.rbegin(), work.rend());
        std::vector<formats::SubdVertex> grid(a.vertices_used, filler);
        std::vector<std::uint32_t> grid_indices(a.indices_used, 0xFFFFFFFFu);
        tessellate(mesh, tallies, a, work, d, grid, grid_indices, path, MorphingVertices::write);
        const std::vector<formats::SubdVertex> tessellated = grid;
        morph(mesh, tallies, a, d, grid);
        for (const std::vector<TessellationWork>* items : {&work, &reversed}) {
          const std::string where = std::string(displaced ? "displaced" : "undisplaced") +
                                    (path == TessellatePath::portable ? " portable" : " fastest") + " per item " +
                                    std::to_string(per_item) + (items == &reversed ? " reversed" : "");
          std::vector<formats::SubdVertex> left(a.vertices_used, filler);
          std::vector<std::uint32_t> left_indices(a.indices_used, 0xFFFFFFFFu);
          tessellate(mesh, tallies, a, *items, d, left, left_indices, path, MorphingVertices::leave_to_morph);
          for (std::uint32_t t = 0; t < triangles; ++t) {
            if (a.first_vertex[t] == kNotAllocated) continue;
            for (std::uint32_t i = 0; i < tallies[t].vertices; ++i) {
              const std::size_t k = a.first_vertex[t] + i;
              if (!displaced && listed[t])
                ASSERT_TRUE(is_filler(left[k])) << where << " triangle " << t << " slot " << i;
              else
                ASSERT_EQ(std::memcmp(left[k].bytes, tessellated[k].bytes, 12), 0)
                    << where << " triangle " << t << " slot " << i;
            }
          }
          morph(mesh, tallies, a, d, left);
          ASSERT_EQ(left_indices, grid_indices) << where;
          for (std::size_t k = 0; k < grid.size(); ++k)
            ASSERT_EQ(std::memcmp(left[k].bytes, grid[k].bytes, 12), 0) << where << " slot " << k;
          ++compared;
        }
      }
  EXPECT_EQ(compared, 16);
}

// The fastest path morphs undisplaced triangles of LOD 1 to 5 eight at a time in AVX2 lanes
// (where the processor has AVX2); it must write the portable walk's bytes and count, for
// inputs that take every branch of the setup: edge LODs NaN, infinite, negative, -0, tiny and
// denormal, past the triangle's LOD, and one float either side of the values whose slide is
// an exact half step (the ceiling's ties), m's rounding ties; corners with equal positions
// (the index decides), -0 against 0, NaN coordinates; runs of one LOD of every length (full
// and partial batches), and the morph cut into ranges (each flushes its own batches).
TEST(TessellationMorph, LanesWriteWhatThePortableWalkWrites) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<float> coord(-2, 2), frac(0, 1);
  std::vector<std::array<float, 3>> positions;
  for (int i = 0; i < 48; ++i) positions.push_back({coord(rng), coord(rng), coord(rng)});
  positions[1] = positions[0];                            // a tie
  positions[3] = {positions[2][0], 5, 1};                 // x ties, y decides
  positions[4] = {positions[2][0], positions[2][1], -1};  // x and y tie, z decides
  positions[5] = {0.0f, 1, 1};
  positions[6] = {-0.0f, 1, 1};  // equal to 5: the index decides
  positions[7] = {std::nanf(""), 0, 0};
  positions[8] = {1, std::nanf(""), 0};
  std::vector<std::uint32_t> indices;
  std::vector<TriangleTally> tallies;
  const auto nasty_edge = [&](std::uint32_t lod) {
    const std::uint32_t kind = rng() % 14;
    // The slide's tie for level E: (E - e) 2048 / 2^E - 1/2 whole, e = E - (k + 1/2) 2^E / 2048.
    const std::uint32_t level = 1 + rng() % std::max(lod, 1u);
    const float tie = float(level) - float(2 * (rng() % 64) + 1) * float(1u << level) / 4096.0f;
    switch (kind) {
      case 0:
        return std::nanf("");
      case 1:
        return std::numeric_limits<float>::infinity();
      case 2:
        return -std::numeric_limits<float>::infinity();
      case 3:
        return -0.0f;
      case 4:
        return 1e-40f;  // denormal
      case 5:
        return 1e-30f;
      case 6:
        return float(lod) + 0.75f;
      case 7:
        return std::nextafter(float(lod), 0.0f);
      case 8:
        return tie;
      case 9:
        return std::nextafter(tie, 0.0f);
      case 10:
        return std::nextafter(tie, 8.0f);
      case 11:
        return -3.0f;
      case 12:
        return float(rng() % (lod + 1));
      default:
        return float(lod) - frac(rng) * float(std::min(lod, 2u));
    }
  };
  // Runs of one LOD, 1 to 19 triangles long, every LOD 0 .. 7.
  std::uint32_t t = 0;
  for (int run = 0; run < 90; ++run) {
    const std::uint32_t lod = rng() % (kMaxTessellationLod + 1), length = 1 + rng() % 19;
    for (std::uint32_t k = 0; k < length; ++k, ++t) {
      std::uint32_t a = rng() % 48, b = rng() % 48, c = rng() % 48;
      if (t % 9 == 0) a = 0, b = 1;
      if (t % 9 == 3) a = 5, b = 6, c = 2;
      if (t % 9 == 6) a = 2, b = 3 + rng() % 2;
      if (t % 13 == 0) c = 7 + rng() % 2;
      indices.insert(indices.end(), {a, b, c});
      TriangleTally x;
      x.visible = true;
      x.lod = lod;
      for (float& e : x.edge_lods) e = nasty_edge(lod);
      if (t % 11 == 0 && lod > 0) {
        // 65536 m an exact half, m's rounding tie: the largest edge LOD lod - (2k + 1) / 2^17,
        // k + 1 = 2^(4 + lod) (2n - 1), where rounding M up rather than down moves the
        // interior slide, (grid step M + 32768) >> 16, by one step.
        const std::uint32_t n = 1 + std::uint32_t(rng() % (1u << (11 - lod)));
        const std::uint32_t twice_k_plus_1 = (1u << (5 + lod)) * (2 * n - 1) - 1;
        const float largest = float(lod) - float(twice_k_plus_1) / 131072.0f;
        x.edge_lods = {largest, largest - 0.25f, std::max(0.0f, largest - 0.5f)};
      }
      x.vertices = make_triangle_grid(lod).num_verts;
      x.indices = make_triangle_grid(lod).index_count;
      tallies.push_back(x);
    }
  }
  const std::uint32_t triangles = t;
  const TessellationMesh mesh{positions.data(), positions.size(), indices.data(), triangles};
  const PoolAllocation a = allocate_pools(tallies, {1u << 24, 1u << 26});
  ASSERT_GT(a.morphing.size(), 400u);
  std::size_t in_lanes = 0;
  for (const std::uint32_t m : a.morphing) in_lanes += tallies[m].lod >= 1 && tallies[m].lod <= 5;
  ASSERT_GT(in_lanes, 300u);
  formats::SubdVertex filler;
  std::memset(filler.bytes, 0xA5, sizeof filler.bytes);
  std::vector<formats::SubdVertex> portable(a.vertices_used, filler), fastest(a.vertices_used, filler);
  const std::uint64_t written_portable = morph(mesh, tallies, a, {}, portable, TessellatePath::portable);
  const std::uint64_t written_fastest = morph(mesh, tallies, a, {}, fastest, TessellatePath::fastest);
  EXPECT_EQ(written_fastest, written_portable);
  EXPECT_GT(written_portable, 100000u);
  for (std::uint32_t k = 0; k < triangles; ++k)
    for (std::uint32_t i = 0; i < tallies[k].vertices; ++i) {
      const std::size_t slot = a.first_vertex[k] + i;
      ASSERT_EQ(std::memcmp(fastest[slot].bytes, portable[slot].bytes, sizeof filler.bytes), 0)
          << "triangle " << k << " lod " << tallies[k].lod << " slot " << i << " edge lods " << tallies[k].edge_lods[0]
          << " " << tallies[k].edge_lods[1] << " " << tallies[k].edge_lods[2];
    }
  // In ranges cut anywhere, each range's batches flushed at its end: the same bytes again.
  std::vector<formats::SubdVertex> ranged(a.vertices_used, filler);
  std::uint64_t written_ranged = 0;
  for (std::uint32_t first = 0; first < triangles;) {
    const std::uint32_t end = std::min(triangles, first + 1 + std::uint32_t(rng() % 60));
    written_ranged += morph_triangles(mesh, tallies, a, {}, ranged, first, end, TessellatePath::fastest);
    first = end;
  }
  EXPECT_EQ(written_ranged, written_portable);
  EXPECT_EQ(std::memcmp(ranged.data(), portable.data(), portable.size() * sizeof(formats::SubdVertex)), 0);
}
