// The tessellator's output is watertight and continuous, the proofs:
//  - closed meshes (a subdivided icosahedron, a torus) and a terrain, seen from many cameras
//    (near, far, inside the torus' hole, in the plane of a triangle), tessellated, displaced
//    and morphed: no output edge is open except on the border of what was culled or the
//    terrain's own border, compared by exact vertex positions;
//  - moving the camera by 1 mm across every integer LOD boundary moves the displaced surface
//    by less than the bound tessellation_morph.h documents;
//  - degenerate base triangles and pools of size zero and one triangle are safe.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "../support/tessellation_camera.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_allocate.h"
#include "probeforge/runtime/tessellation_lod.h"
#include "probeforge/runtime/tessellation_morph.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::camera_at;

namespace {

using P = std::array<float, 3>;

struct Mesh {
  std::vector<P> positions;
  std::vector<std::uint32_t> indices;
  TessellationMesh view() const { return {positions.data(), positions.size(), indices.data(), indices.size() / 3}; }
};

Mesh icosphere() {
  const float t = (1.0f + std::sqrt(5.0f)) / 2;
  Mesh m;
  m.positions = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::uint32_t> f = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
                                  3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
  // One 1-to-4 split, midpoints pushed onto the unit sphere.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = mid.try_emplace({key.first, key.second}, std::uint32_t(m.positions.size()));
    if (inserted) {
      const P& pa = m.positions[a];
      const P& pb = m.positions[b];
      m.positions.push_back({(pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2});
    }
    return it->second;
  };
  for (std::size_t i = 0; i < f.size(); i += 3) {
    const std::uint32_t a = f[i], b = f[i + 1], c = f[i + 2];
    const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    m.indices.insert(m.indices.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
  }
  for (P& p : m.positions) {
    const float l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (float& x : p) x /= l;
  }
  return m;
}

Mesh torus(int major = 24, int minor = 12, float r_major = 1.0f, float r_minor = 0.35f) {
  Mesh m;
  for (int i = 0; i < major; ++i)
    for (int j = 0; j < minor; ++j) {
      const double a = 6.283185307179586 * i / major, b = 6.283185307179586 * j / minor;
      m.positions.push_back({float((r_major + r_minor * std::cos(b)) * std::cos(a)), float(r_minor * std::sin(b)),
                             float((r_major + r_minor * std::cos(b)) * std::sin(a))});
    }
  auto at = [&](int i, int j) { return std::uint32_t(((i + major) % major) * minor + (j + minor) % minor); };
  for (int i = 0; i < major; ++i)
    for (int j = 0; j < minor; ++j) {
      const std::uint32_t a = at(i, j), b = at(i + 1, j), c = at(i, j + 1), d = at(i + 1, j + 1);
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  return m;
}

Mesh terrain(int n = 10) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = 0.4f * float(i), z = 0.4f * float(j);
      const float y = j < 3 ? 0.0f : 0.3f * std::sin(x) * std::cos(z);  // flat strip along z < 1
      m.positions.push_back({x, y, z});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  return m;
}

// A displacement of the point alone, so every triangle through a point moves it alike.
const Displacement kBumps = [](std::uint32_t, float, float, const P& p) {
  return P{0.01f * std::sin(7 * p[1]), 0.02f * std::sin(5 * p[0]) * std::cos(4 * p[2]), 0.01f * std::cos(6 * p[0])};
};

struct Output {
  std::vector<TriangleTally> tallies;
  PoolAllocation allocation;
  std::vector<formats::SubdVertex> vertices;
  std::vector<std::uint32_t> indices;
};

Output run(const TessellationMesh& mesh, const TessellationCamera& camera, const LodSettings& lod) {
  Output o;
  (void)cull_and_tally(mesh, camera, lod, o.tallies);
  o.allocation = allocate_pools(o.tallies, {1u << 22, 3u << 22});
  o.vertices.resize(o.allocation.vertices_used);
  o.indices.resize(o.allocation.indices_used);
  tessellate(mesh, o.tallies, o.allocation, setup_work(o.tallies, o.allocation), kBumps, o.vertices, o.indices);
  morph(mesh, o.tallies, o.allocation, kBumps, o.vertices);
  return o;
}

// Exact distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection 5.1.5).
double point_triangle_distance(const P& pf, const std::array<P, 3>& t) {
  using D = std::array<double, 3>;
  auto d = [](const P& x) { return D{x[0], x[1], x[2]}; };
  auto sub = [](const D& x, const D& y) { return D{x[0] - y[0], x[1] - y[1], x[2] - y[2]}; };
  auto dot = [](const D& x, const D& y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  auto at = [](const D& o, const D& e1, double s, const D& e2, double r) {
    return D{o[0] + s * e1[0] + r * e2[0], o[1] + s * e1[1] + r * e2[1], o[2] + s * e1[2] + r * e2[2]};
  };
  const D p = d(pf), a = d(t[0]), b = d(t[1]), c = d(t[2]);
  const D ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  D q;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  const D bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  const D cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  if (d1 <= 0 && d2 <= 0) q = a;
  else if (d3 >= 0 && d4 <= d3) q = b;
  else if (vc <= 0 && d1 >= 0 && d3 <= 0) q = at(a, ab, d1 / (d1 - d3), ac, 0);
  else if (d6 >= 0 && d5 <= d6) q = c;
  else if (vb <= 0 && d2 >= 0 && d6 <= 0) q = at(a, ab, 0, ac, d2 / (d2 - d6));
  else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    q = D{b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2])};
  } else {
    const double denom = va + vb + vc;
    if (!(std::fabs(denom) > 0)) {  // degenerate (collapsed by a full morph): nearest corner
      return std::sqrt(std::min({dot(ap, ap), dot(bp, bp), dot(cp, cp)}));
    }
    q = at(a, ab, vb / denom, ac, vc / denom);
  }
  const D e = sub(p, q);
  return std::sqrt(dot(e, e));
}


// Output edges used an odd number of times (degenerate, collapsed triangles left out) must
// lie on base edges where the visible surface ends: the mesh's own border or next to a
// culled triangle. Returns how many such open edges there were.
std::size_t expect_no_cracks(const Mesh& m, const Output& o, const char* what) {
  const TessellationMesh mesh = m.view();
  std::vector<P> out(o.vertices.size());
  for (std::size_t i = 0; i < o.vertices.size(); ++i) {
    out[i] = subd_position(mesh, o.vertices[i]);
    for (float x : out[i]) EXPECT_TRUE(std::isfinite(x)) << what;
  }
  // Base edges and the visible triangles on them.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> visible_on;
  for (std::size_t t = 0; t < o.tallies.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      auto e = std::minmax(m.indices[3 * t + std::size_t(k)], m.indices[3 * t + std::size_t((k + 1) % 3)]);
      visible_on[{e.first, e.second}] += o.allocation.first_vertex[t] != kNotAllocated ? 1 : 0;
    }
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> triangles_on;
  for (std::size_t t = 0; t < o.tallies.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      auto e = std::minmax(m.indices[3 * t + std::size_t(k)], m.indices[3 * t + std::size_t((k + 1) % 3)]);
      triangles_on[{e.first, e.second}] += 1;
    }
  // Points allowed on an open edge: those on a base edge with fewer visible triangles than
  // triangles (the border of what is drawn).
  std::set<P> rim;
  for (const formats::SubdVertex& sv : o.vertices) {
    const formats::SubdVertexValue v = formats::decode_subd_vertex(sv);
    const float w[3] = {v.u, v.v, 1.0f - v.u - v.v};
    for (int k = 0; k < 3; ++k) {
      if (w[(k + 2) % 3] != 0.0f) continue;
      auto e = std::minmax(m.indices[3 * v.base_triangle + std::uint32_t(k)],
                           m.indices[3 * v.base_triangle + std::uint32_t((k + 1) % 3)]);
      const std::pair<std::uint32_t, std::uint32_t> key{e.first, e.second};
      if (visible_on[key] < 2 || triangles_on[key] < 2) rim.insert(subd_position(mesh, sv));
    }
  }
  std::map<std::pair<P, P>, int> edges;
  for (std::size_t i = 0; i + 2 < o.indices.size(); i += 3) {
    const P& a = out[o.indices[i]];
    const P& b = out[o.indices[i + 1]];
    const P& c = out[o.indices[i + 2]];
    if (a == b || b == c || c == a) continue;  // collapsed by a full morph
    for (const auto& [x, y] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) edges[std::minmax(x, y)] += 1;
  }
  std::size_t open = 0;
  for (const auto& [e, count] : edges) {
    if (count % 2 == 0) continue;
    ++open;
    EXPECT_TRUE(rim.count(e.first) && rim.count(e.second))
        << what << ": an open edge inside the surface at (" << e.first[0] << ", " << e.first[1] << ", " << e.first[2] << ")";
  }
  return open;
}

}  // namespace

TEST(TessellationWatertight, ClosedMeshesAndATerrainStayClosedFromManyCameras) {
  const Mesh meshes[] = {icosphere(), torus(), terrain()};
  const char* names[] = {"icosphere", "torus", "terrain"};
  // Around, near and far, inside the torus' hole (the origin), and the terrain's flat strip
  // seen from exactly its own plane (y = 0).
  const std::array<double, 3> cameras[] = {{0, 0, 3},   {2.5, 1.5, 0.5}, {-0.4, 0.3, 1.6}, {0, 0, 0},
                                           {0.2, 2, -1.8}, {1.2, 0, 0.2}, {8, 3, 8},       {2, 0, -3}};
  LodSettings lod;
  lod.target_edge_pixels = 24;
  lod.max_displacement_m = 0.03f;
  for (int m = 0; m < 3; ++m) {
    std::size_t drawn = 0;  // from inside a closed mesh everything faces away: nothing drawn
    for (const auto& c : cameras) {
      const Output o = run(meshes[m].view(), camera_at(c[0], c[1], c[2]), lod);
      const std::string what = std::string(names[m]) + " from (" + std::to_string(c[0]) + ", " +
                               std::to_string(c[1]) + ", " + std::to_string(c[2]) + ")";
      drawn += o.allocation.allocated;
      for (std::uint32_t i : o.indices) ASSERT_LT(i, o.vertices.size()) << what;
      expect_no_cracks(meshes[m], o, what.c_str());
    }
    EXPECT_GT(drawn, 0u) << names[m];
  }
}

// Hard case from DESIGN.md: the camera exactly in the plane of base triangles (the terrain's
// flat strip at y = 0): nothing is culled as back-facing by rounding, LODs stay finite.
TEST(TessellationWatertight, CameraInATrianglesPlane) {
  const Mesh m = terrain();
  std::vector<TriangleTally> t;
  LodSettings lod;
  lod.max_displacement_m = 0;
  const TallyTotals totals = cull_and_tally(m.view(), camera_at(1.0, 0.0, 0.5), lod, t);
  for (std::size_t i = 0; i < 2 * 10 * 2; ++i) {  // the flat strip's triangles (two rows of quads)
    EXPECT_TRUE(t[i].visible) << i;
    for (float e : t[i].edge_lods) EXPECT_TRUE(std::isfinite(e));
  }
  EXPECT_GT(totals.visible, 0u);
}

TEST(TessellationWatertight, MovingTheCameraOneMillimetreMovesTheSurfaceByLessThanTheBound) {
  // A 2 x 2 patch; the camera, above its corner, moves 1 mm a step in windows around every
  // distance where an edge crosses a whole LOD (1 to 4): the surface after each step lies
  // within the bound of the surface before it (each vertex to the nearest output triangle of
  // the same base triangle, exact point-triangle distance).
  Mesh m;
  for (int j = 0; j <= 2; ++j)
    for (int i = 0; i <= 2; ++i) m.positions.push_back({float(i) * 0.5f, 0, float(j) * 0.5f});
  for (std::uint32_t j = 0; j < 2; ++j)
    for (std::uint32_t i = 0; i < 2; ++i) {
      const std::uint32_t a = j * 3 + i, b = a + 1, c = a + 3, d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  const TessellationMesh mesh = m.view();
  LodSettings lod;
  lod.max_displacement_m = 0.03f;
  lod.ramp_start_m = 1e6f;
  lod.ramp_end_m = 2e6f;
  // Edge LOD = log2(l ppr / (d target)): LOD k is crossed at d = l ppr / (target 2^k).
  std::vector<double> crossings;
  for (double l : {0.5, 0.5 * std::sqrt(2.0)})
    for (int k = 1; k <= 4; ++k) crossings.push_back(l * 1000 / (8.0 * std::pow(2.0, k)));
  double worst = 0;
  std::size_t lod_changes = 0;
  for (double d0 : crossings) {
    std::vector<std::vector<std::array<P, 3>>> before;  // per base triangle
    std::vector<std::vector<P>> points_before;
    std::vector<std::uint32_t> lods_before;
    for (int step = -3; step <= 3; ++step) {
      const Output o = run(mesh, camera_at(0, d0 + 0.001 * step, 0), lod);
      std::vector<std::vector<std::array<P, 3>>> now(mesh.triangle_count);
      std::vector<std::vector<P>> points(mesh.triangle_count);
      for (std::size_t t = 0; t < mesh.triangle_count; ++t) {
        if (o.allocation.first_vertex[t] == kNotAllocated) continue;
        const std::uint32_t v0 = o.allocation.first_vertex[t], i0 = o.allocation.first_index[t];
        for (std::uint32_t i = 0; i < o.tallies[t].vertices; ++i) points[t].push_back(subd_position(mesh, o.vertices[v0 + i]));
        for (std::uint32_t i = 0; i < o.tallies[t].indices; i += 3)
          now[t].push_back({points[t][o.indices[i0 + i] - v0], points[t][o.indices[i0 + i + 1] - v0],
                            points[t][o.indices[i0 + i + 2] - v0]});
      }
      std::vector<std::uint32_t> lods;
      for (const TriangleTally& t : o.tallies) lods.push_back(t.lod);
      if (!before.empty()) {
        lod_changes += lods != lods_before;
        // Both ways: a LOD that drops loses vertices (the old ones must lie near the new
        // surface), one that rises gains them (the new ones near the old surface).
        for (std::size_t t = 0; t < mesh.triangle_count; ++t) {
          for (const P& p : points[t]) {
            double best = 1e300;
            for (const auto& tri : before[t]) best = std::min(best, point_triangle_distance(p, tri));
            worst = std::max(worst, best);
          }
          for (const P& p : points_before[t]) {
            double best = 1e300;
            for (const auto& tri : now[t]) best = std::min(best, point_triangle_distance(p, tri));
            worst = std::max(worst, best);
          }
        }
      }
      before = now;
      points_before = points;
      lods_before = lods;
    }
  }
  EXPECT_GT(lod_changes, 0u);  // the windows do straddle whole-LOD crossings
  const double bound = morph_surface_step_bound_m(0.5 * std::sqrt(2.0));  // the diagonals are the longest edges
  EXPECT_LT(worst, bound) << "worst surface step " << worst << " m for a 1 mm camera step";
  std::printf("worst surface step for a 1 mm camera step: %.3g m (bound %.3g m)\n", worst, bound);
}

TEST(TessellationWatertight, DegenerateBaseTrianglesAndTinyPoolsAreSafe) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 0, 1}, {0, 0, 1}};
  m.indices = {0, 1, 2,   // collinear
               3, 4, 0,   // two equal corners
               0, 3, 1};  // a proper one
  LodSettings lod;
  for (const PoolSizes pools : {PoolSizes{0, 0}, PoolSizes{3, 3}, PoolSizes{1u << 20, 3u << 20}}) {
    std::vector<TriangleTally> t;
    (void)cull_and_tally(m.view(), camera_at(0.3, 0.5, 0.3), lod, t);
    const PoolAllocation a = allocate_pools(t, pools);
    EXPECT_LE(a.vertices_used, pools.vertices);
    EXPECT_LE(a.indices_used, pools.indices);
    std::vector<formats::SubdVertex> vertices(a.vertices_used);
    std::vector<std::uint32_t> indices(a.indices_used);
    tessellate(m.view(), t, a, setup_work(t, a), kBumps, vertices, indices);
    morph(m.view(), t, a, kBumps, vertices);
    for (const formats::SubdVertex& v : vertices)
      for (float x : subd_position(m.view(), v)) EXPECT_TRUE(std::isfinite(x));
    for (std::uint32_t i : indices) EXPECT_LT(i, vertices.size());
    if (pools.vertices == 0) {
      EXPECT_EQ(a.allocated, 0u);
    }
    if (pools.vertices == 3) {
      EXPECT_LE(a.allocated, 1u);  // one LOD 0 triangle at most
    }
  }
}
