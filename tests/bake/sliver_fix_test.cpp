// The sliver fix-up on generated hard cases: needles collapse, caps flip, and what must not
// move (boundaries, UV seams, material borders (groups), creases, locked vertices) does not; each
// guarantee checked on the output.
#include "probeforge/bake/sliver_fix.h"

#include "probeforge/bake/procedural_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

using namespace probeforge::bake;

namespace {

// An n x n vertex grid on the XZ plane (1 m spacing) at `origin`, normals +Y.
SliverMesh grid(int n, Vec3d origin = {0, 0, 0}) {
  SliverMesh m;
  for (int z = 0; z < n; ++z)
    for (int x = 0; x < n; ++x) m.positions.push_back({origin[0] + x, origin[1], origin[2] + z});
  for (int z = 0; z + 1 < n; ++z)
    for (int x = 0; x + 1 < n; ++x) {
      const std::uint32_t a = std::uint32_t(z * n + x), b = a + 1, c = a + std::uint32_t(n), d = c + 1;
      m.triangles.push_back({a, c, b});  // counter-clockwise seen from +Y
      m.triangles.push_back({b, c, d});
    }
  for (const auto& t : m.triangles) {
    std::array<Vec2f, 3> uv{};
    for (int k = 0; k < 3; ++k)
      uv[std::size_t(k)] = {float(m.positions[t[std::size_t(k)]][0] - origin[0]) / float(n),
                            float(m.positions[t[std::size_t(k)]][2] - origin[2]) / float(n)};
    m.corner_uvs.push_back(uv);
    m.group.push_back(0);
  }
  return m;
}

Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Manifold (every edge in at most two triangles, used once each way) and every triangle
// facing +Y.
void expect_manifold_and_facing_up(const SliverMesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) directed[{t[std::size_t(k)], t[std::size_t((k + 1) % 3)]}] += 1;
    const Vec3d n = cross(sub(m.positions[t[1]], m.positions[t[0]]), sub(m.positions[t[2]], m.positions[t[0]]));
    EXPECT_GT(n[1], 0) << "a triangle turned over";
  }
  for (const auto& [edge, count] : directed) EXPECT_EQ(count, 1) << "edge " << edge.first << "-" << edge.second;
}

SliverFixSettings settings() { return SliverFixSettings{}; }

double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Distance from p to triangle abc, by sampling it densely (an independent check of the
// fix's own closed-form distances).
double distance_to_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  double best = 1e300;
  const int n = 40;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      const double u = double(i) / n, v = double(j) / n, w = 1 - u - v;
      const Vec3d q{w * a[0] + u * b[0] + v * c[0], w * a[1] + u * b[1] + v * c[1], w * a[2] + u * b[2] + v * c[2]};
      const Vec3d d = sub(p, q);
      best = std::min(best, std::sqrt(dot(d, d)));
    }
  return best;
}

// Two-sided distance between the two meshes' vertex sets and surfaces: every vertex of each
// to the other's surface (the fix moves and removes vertices only, so this bounds it).
double surface_distance(const SliverMesh& x, const SliverMesh& y) {
  double worst = 0;
  for (int side = 0; side < 2; ++side) {
    const SliverMesh& from = side ? y : x;
    const SliverMesh& to = side ? x : y;
    for (const Vec3d& p : from.positions) {
      double best = 1e300;
      for (const auto& t : to.triangles)
        best = std::min(best, distance_to_triangle(p, to.positions[t[0]], to.positions[t[1]], to.positions[t[2]]));
      worst = std::max(worst, best);
    }
  }
  return worst;
}

}  // namespace

// Hard case: a fan of needles around a vertex pulled 1 mm from its neighbour. The pulled
// vertex collapses into the neighbour; the plane stays a plane (no surface movement).
TEST(SliverFix, AFanOfNeedlesCollapses) {
  SliverMesh m = grid(8);
  m.positions[3 * 8 + 3] = {3.999, 0, 3.0};  // next to vertex (4, 3)
  const SliverSummary before = summarize_slivers(m, {});
  ASSERT_GT(before.needles + before.caps, 0u);
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_EQ(r.before.needles + r.before.caps, before.needles + before.caps);
  EXPECT_EQ(r.after.needles + r.after.caps + r.after.degenerate, 0u);
  EXPECT_GE(r.collapses, 1u);
  EXPECT_LE(r.max_surface_distance_m, 1e-9);
  for (const Vec3d& p : m.positions) EXPECT_EQ(p[1], 0.0);
  expect_manifold_and_facing_up(m);
}

// Hard case: a cap at 179.9 degrees, its apex next to the middle of the shared edge of two
// triangles. The edge flips (the Delaunay test passes) and no vertex moves.
TEST(SliverFix, ACapFlipsItsLongEdge) {
  SliverMesh m;
  m.positions = {{0, 0, 0}, {2, 0, 0}, {1, 0, 0.0009}, {1, 0, -1}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}};
  m.corner_uvs.assign(2, {});
  m.group = {0, 0};
  const SliverSummary before = summarize_slivers(m, {});
  ASSERT_EQ(before.caps, 1u);
  const std::vector<Vec3d> positions = m.positions;
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_EQ(r.flips, 1u);
  EXPECT_EQ(r.after.caps, 0u);
  EXPECT_EQ(m.positions, positions);  // a flip moves no vertex
  expect_manifold_and_facing_up(m);
}

// A cap whose long edge is on the boundary cannot flip: the edge is split at the apex's foot
// and the apex collapses onto it. The boundary stays where it was (the new vertex is on it).
TEST(SliverFix, ACapOnABoundaryEdgeIsSplitAndCollapsed) {
  SliverMesh m = grid(8);
  m.positions[1 * 8 + 3] = {3.5, 0, 0.0009};  // over the middle of boundary edge (3,0)-(4,0)
  const SliverSummary before = summarize_slivers(m, {});
  ASSERT_GT(before.caps, 0u);
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_GE(r.splits, 1u);
  EXPECT_EQ(r.after.caps, 0u);
  EXPECT_LT(r.after.needles + r.after.caps, before.needles + before.caps);
  EXPECT_LE(r.max_surface_distance_m, 0.001);
  for (const Vec3d& p : m.positions)
    if (p[2] < 0.5) {
      EXPECT_EQ(p[2], 0.0) << "a vertex near the boundary is off it";
    }
  expect_manifold_and_facing_up(m);
}

// Hard case: slivers on the boundary must stay; the boundary does not move.
TEST(SliverFix, SliversOnABoundaryStay) {
  SliverMesh m = grid(6);
  m.positions[2] = {1.001, 0, 0.0};  // a boundary vertex 1 mm from the next one: needles
  const std::vector<Vec3d> positions = m.positions;
  ASSERT_GT(summarize_slivers(m, {}).needles, 0u);
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_EQ(r.after.needles, r.before.needles);
  std::set<Vec3d> after(m.positions.begin(), m.positions.end());
  for (int x = 0; x < 6; ++x) EXPECT_TRUE(after.count(positions[std::size_t(x)])) << "boundary vertex " << x << " moved";
  expect_manifold_and_facing_up(m);
  EXPECT_GE(r.locked_vertices, 20u);  // the 20 boundary vertices of a 6 x 6 grid
}

// Hard case: a needle on a UV seam stays, with its UVs. The seam is the column x = 3: the
// triangles right of it take UVs shifted by 0.5, so the same positions carry two UVs.
TEST(SliverFix, ASliverOnAUvSeamStaysWithItsUvs) {
  SliverMesh m = grid(8);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    double cx = 0;
    for (std::uint32_t v : m.triangles[t]) cx += m.positions[v][0] / 3;
    if (cx > 3)
      for (Vec2f& uv : m.corner_uvs[t]) uv[0] += 0.5f;
  }
  m.positions[3 * 8 + 3] = {3.0, 0, 3.999};  // on the seam, 1 mm from (3, 4)
  const SliverSummary before = summarize_slivers(m, {});
  ASSERT_GT(before.needles, 0u);
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_EQ(r.after.needles, before.needles);  // locked: nothing to do
  std::set<Vec3d> after(m.positions.begin(), m.positions.end());
  EXPECT_TRUE(after.count(Vec3d{3.0, 0, 3.999}));
  // Every corner on the seam still carries one of its two UVs.
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const Vec3d& p = m.positions[m.triangles[t][std::size_t(k)]];
      if (p[0] != 3.0) continue;
      const float u = m.corner_uvs[t][std::size_t(k)][0];
      EXPECT_TRUE(std::fabs(u - 3.0f / 8) < 1e-6f || std::fabs(u - (3.0f / 8 + 0.5f)) < 1e-6f) << u;
    }
  expect_manifold_and_facing_up(m);
}

// A vertex the caller locks (the talk's vertex-colour displacement lock) never moves, and a
// material border (two groups) and a sharp crease lock theirs.
TEST(SliverFix, LockedVerticesMaterialBordersAndCreasesStay) {
  SliverMesh locked = grid(8);
  locked.positions[3 * 8 + 3] = {3.999, 0, 3.0};
  locked.locked.assign(locked.positions.size(), 0);
  locked.locked[3 * 8 + 3] = 1;
  locked.locked[3 * 8 + 4] = 1;
  fix_slivers(locked, settings());
  std::set<Vec3d> after(locked.positions.begin(), locked.positions.end());
  EXPECT_TRUE(after.count(Vec3d{3.999, 0, 3.0}));

  SliverMesh border = grid(8);
  border.positions[3 * 8 + 3] = {3.999, 0, 3.0};
  for (std::size_t t = 0; t < border.triangles.size(); ++t) {
    double cz = 0;
    for (std::uint32_t v : border.triangles[t]) cz += border.positions[v][2] / 3;
    border.group[t] = cz > 3 ? 1 : 0;  // the row z = 3 is where two materials meet
  }
  fix_slivers(border, settings());
  after = std::set<Vec3d>(border.positions.begin(), border.positions.end());
  EXPECT_TRUE(after.count(Vec3d{3.999, 0, 3.0}));

  SliverMesh crease = grid(8);
  for (Vec3d& p : crease.positions)
    if (p[2] > 3) p[1] = (p[2] - 3) * 2;  // the floor folds up 63 degrees at z = 3
  crease.positions[3 * 8 + 3] = {3.999, 0, 3.0};
  const SliverFixReport r = fix_slivers(crease, settings());
  after = std::set<Vec3d>(crease.positions.begin(), crease.positions.end());
  EXPECT_TRUE(after.count(Vec3d{3.999, 0, 3.0}));
  EXPECT_GT(r.after.needles, 0u);
}

// The talk's vertex-colour displacement lock: in a scene, a vertex painted below 1 (COLOR_0
// red) stays where it is, and every vertex keeps its colour through the rebuild.
TEST(SliverFix, AVertexPaintedBelowOneIsLockedAndColoursSurvive) {
  for (const float paint : {1.0f, 0.5f}) {
    const SliverMesh g = grid(8);
    Scene s;
    s.source = "test";
    s.materials.push_back(Material{});
    Primitive p;
    p.vertex_count = std::uint32_t(g.positions.size());
    p.triangle_count = std::uint32_t(g.triangles.size());
    s.primitives.push_back(p);
    s.positions = g.positions;
    s.positions[3 * 8 + 3] = {3.999, 0, 3.0};  // a fan of needles around it
    s.triangles = g.triangles;
    s.triangle_primitive.assign(g.triangles.size(), 0);
    s.normals.assign(s.positions.size(), Vec3f{0, 1, 0});
    for (const Vec3d& q : g.positions) s.uvs.push_back({float(q[0]) / 8, float(q[2]) / 8});
    s.color_red.assign(s.positions.size(), 1.0f);
    s.color_red[3 * 8 + 3] = paint;
    fix_scene_slivers(s, settings());
    ASSERT_EQ(s.color_red.size(), s.positions.size());
    bool kept = false;
    for (std::size_t v = 0; v < s.positions.size(); ++v) {
      const bool pulled = s.positions[v] == Vec3d{3.999, 0, 3.0};
      kept |= pulled;
      EXPECT_EQ(s.color_red[v], pulled ? paint : 1.0f);
    }
    EXPECT_EQ(kept, paint < 1.0f) << "paint " << paint;  // unpainted, the needles collapse it
  }
}

// Hard case: 10 km from the origin the same mesh fixes the same way.
TEST(SliverFix, TenKilometresOutFixesLikeAtTheOrigin) {
  SliverMesh near = grid(8), far = grid(8, {1e4, 0, -1e4});
  near.positions[3 * 8 + 3] = {3.999, 0, 3.0};
  far.positions[3 * 8 + 3] = {1e4 + 3.999, 0, -1e4 + 3.0};
  const SliverFixReport a = fix_slivers(near, settings()), b = fix_slivers(far, settings());
  EXPECT_EQ(a.collapses, b.collapses);
  EXPECT_EQ(a.after.needles, b.after.needles);
  EXPECT_EQ(near.triangles, far.triangles);
}

// Hard cases: coincident vertices (distinct indices, one position) and a strip of 10^6:1
// slivers along a boundary, and a third triangle on an edge: no crash, no NaN, what can be
// fixed is, the rest is left as it was.
TEST(SliverFix, CoincidentVerticesStripsAndNonManifoldInput) {
  SliverMesh m = grid(6);
  m.positions.push_back(m.positions[2 * 6 + 2]);  // a copy of an interior vertex
  const std::uint32_t copy = std::uint32_t(m.positions.size() - 1);
  for (auto& t : m.triangles)
    for (std::uint32_t& v : t)
      if (v == 2 * 6 + 2 && &t == &m.triangles[20]) v = copy;
  SliverFixReport r = fix_slivers(m, settings());
  for (const Vec3d& p : m.positions)
    for (double c : p) EXPECT_TRUE(std::isfinite(c));

  SliverMesh strip;
  for (int i = 0; i <= 10; ++i) {
    strip.positions.push_back({double(i), 0, 0});
    strip.positions.push_back({double(i), 0, 1e-6});
  }
  for (std::uint32_t i = 0; i < 10; ++i) {
    strip.triangles.push_back({2 * i, 2 * i + 1, 2 * i + 2});
    strip.triangles.push_back({2 * i + 2, 2 * i + 1, 2 * i + 3});
  }
  strip.corner_uvs.assign(strip.triangles.size(), {});
  strip.group.assign(strip.triangles.size(), 0);
  r = fix_slivers(strip, settings());
  EXPECT_EQ(r.after.triangles, 20u);  // all on the boundary: nothing may go
  EXPECT_EQ(strip.positions.size(), 22u);

  SliverMesh fin = grid(4);
  fin.positions.push_back({1, 1, 1});
  fin.triangles.push_back({5, 6, std::uint32_t(fin.positions.size() - 1)});  // a third face on edge 5-6
  fin.corner_uvs.push_back({});
  fin.group.push_back(0);
  r = fix_slivers(fin, settings());
  EXPECT_EQ(r.unfixable_triangles, 1u);
  EXPECT_EQ(fin.triangles.size(), 19u);
}

// On a curved surface the fix moves the surface by at most its tolerance (1 cm here), as an
// independent sampled two-sided distance shows, and says how far it did move.
TEST(SliverFix, TheSurfaceMovesByAtMostTheTolerance) {
  SliverMesh m = grid(10);
  for (Vec3d& p : m.positions) p[1] = 0.3 * std::sin(p[0] * 0.7) * std::cos(p[2] * 0.5);
  for (int v : {2 * 10 + 2, 5 * 10 + 6, 7 * 10 + 3}) {
    Vec3d& p = m.positions[std::size_t(v)];
    const Vec3d& q = m.positions[std::size_t(v + 1)];
    p = {q[0] - 0.002, q[1] + 0.0005, q[2]};  // 2 mm from its neighbour
  }
  const SliverMesh input = m;
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_LT(r.after.needles + r.after.caps, r.before.needles + r.before.caps);
  const double measured = surface_distance(input, m);
  EXPECT_LE(measured, settings().tolerance_max_m + 1e-3);  // the sampling's own resolution
  EXPECT_LE(r.max_surface_distance_m, settings().tolerance_max_m);
  EXPECT_GT(r.max_surface_distance_m, 0.0);
}

// The benchmark's generated mesh has about the sliver share it asks for, and the fix takes
// out nearly all of them (the benchmark itself, 1M triangles, is `bench --suite slivers`).
TEST(SliverFix, TheBenchmarkMeshHasItsSliversAndLosesThem) {
  SliverMesh m = make_sliver_benchmark_mesh(20000, 0.10);
  const SliverSummary before = summarize_slivers(m, {});
  const double share = double(before.needles + before.caps + before.degenerate) / double(before.triangles);
  EXPECT_GT(share, 0.08);
  EXPECT_LT(share, 0.12);
  const SliverFixReport r = fix_slivers(m, settings());
  EXPECT_LT(r.after.needles + r.after.caps + r.after.degenerate, (before.needles + before.caps + before.degenerate) / 20);
}
