// Tessellator passes 1 to 4 on small meshes: edge LODs that neighbours agree on, culling that
// is conservative by the displacement bound, pools that never overflow, every allocated
// vertex written once, and shared edges and corners that decode to the same bits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include "../support/grid_mesh.h"
#include "../support/tessellation_camera.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_allocate.h"
#include "probeforge/runtime/tessellation_lod.h"
#include "probeforge/runtime/tessellation_morph.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::camera_at;
using probeforge::testing::grid_mesh;
using probeforge::testing::GridMesh;

namespace {

using P = std::array<float, 3>;

}  // namespace

TEST(Tessellator, EdgeLodIsSymmetricMonotoneAndRampsOut) {
  const TessellationCamera cam = camera_at(0, 1.7, 0);
  const LodSettings s;
  const P a{1, 0, 1}, b{2, 0, 1.5f};
  EXPECT_EQ(edge_lod(a, b, cam, s), edge_lod(b, a, cam, s));  // bit for bit
  float previous = 1e9f;
  for (int i = 0; i <= 250; ++i) {
    const float z = 0.5f + 0.1f * float(i);
    const float lod = edge_lod({0, 0, z}, {1, 0, z}, cam, s);
    EXPECT_GE(lod, 0.0f);
    EXPECT_LE(lod, float(kMaxTessellationLod));
    EXPECT_LE(lod, previous + 1e-6f);  // farther never finer
    previous = lod;
    if (z > 20.5f) {
      EXPECT_EQ(lod, 0.0f) << z;  // beyond ramp_end (20 m from the camera)
    }
  }
  EXPECT_EQ(edge_lod({0, 1.7f, 0}, {0.001f, 1.7f, 0}, cam, s) >= 0, true);  // on the camera: finite
  EXPECT_EQ(edge_lod({0, 1.7f, 0}, {5, 1.7f, 0}, cam, s), float(kMaxTessellationLod));
  EXPECT_EQ(edge_lod({1, 0, 1}, {1, 0, 1}, cam, s), 0.0f);  // zero length
  const float nan = std::nanf("");
  EXPECT_EQ(edge_lod({nan, 0, 0}, {1, 0, 0}, cam, s), 0.0f);
}

TEST(Tessellator, TriangleLodIsTheCeilingOfItsLargestEdgeLodAndNeighboursAgree) {
  const GridMesh m = grid_mesh(6, 6);
  const TessellationCamera cam = camera_at(0.3, 1.2, 0.2);
  std::vector<TriangleTally> t;
  cull_and_tally(m.view(), cam, {}, t);
  std::map<std::pair<std::uint32_t, std::uint32_t>, float> lod_of_edge;
  for (std::size_t i = 0; i < t.size(); ++i) {
    ASSERT_TRUE(t[i].visible);
    const float top = std::max({t[i].edge_lods[0], t[i].edge_lods[1], t[i].edge_lods[2]});
    EXPECT_EQ(t[i].lod, std::min<std::uint32_t>(std::uint32_t(std::ceil(top)), kMaxTessellationLod));
    EXPECT_EQ(t[i].vertices, make_triangle_grid(t[i].lod).num_verts);
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = m.indices[3 * i + std::size_t(k)], b = m.indices[3 * i + std::size_t((k + 1) % 3)];
      if (b < a) std::swap(a, b);
      auto [it, fresh] = lod_of_edge.emplace(std::pair{a, b}, t[i].edge_lods[std::size_t(k)]);
      if (!fresh) {
        EXPECT_EQ(std::memcmp(&it->second, &t[i].edge_lods[std::size_t(k)], 4), 0);  // bit for bit
      }
    }
  }
}

// cull_and_tally() gives triangles whose every corner is past the ramp's end LOD 0 without
// asking each edge (it compares squared distances, without roots): every tally must still
// be what edge_lod() gives each edge, bit for bit, for long edges whose corners sit exactly
// at the ramp's end, a float step inside it and outside it, and for ramps of no width and
// inverted ones.
TEST(Tessellator, TalliesPastTheRampAreWhatEachEdgeGives) {
  const TessellationCamera cam = camera_at(0, 0, 0);
  LodSettings ramp;  // 15 - 20 m
  LodSettings no_width;
  no_width.ramp_start_m = no_width.ramp_end_m = 18;
  LodSettings inverted;
  inverted.ramp_start_m = 20;
  inverted.ramp_end_m = 15;
  std::vector<P> positions;
  std::vector<std::uint32_t> indices;
  // Corners at distances around each setting's ramp end, on the x axis and off it (edges of
  // 13 - 28 m, hundreds of pixels at 20 m: any ramp factor above zero gives a LOD above 0).
  for (const float end : {20.0f, 18.0f, 15.0f})
    for (const float r : {std::nextafter(end, 0.0f), end, std::nextafter(end, 100.0f), end + 0.5f}) {
      const std::uint32_t base = std::uint32_t(positions.size());
      positions.push_back({r, 0, 0});
      positions.push_back({r * 0.8f, 0, r * 0.6f});   // |(0.8, 0.6)| = 1, up to rounding
      positions.push_back({r * 0.6f, 0, -r * 0.8f});  // facing +Y or -Y: both kept, no bound
      indices.insert(indices.end(), {base, base + 1, base + 2, base, base + 2, base + 1});
    }
  const TessellationMesh mesh{positions.data(), positions.size(), indices.data(), indices.size() / 3};
  std::size_t lod_zero = 0, finer = 0;
  for (LodSettings s : {ramp, no_width, inverted}) {
    s.max_displacement_m = 1e6f;  // no back-face culling: every triangle is tallied
    std::vector<TriangleTally> t;
    const TallyTotals totals = cull_and_tally(mesh, cam, s, t);
    ASSERT_EQ(totals.visible, t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
      float top = 0;
      for (int k = 0; k < 3; ++k) {
        const P& a = positions[indices[3 * i + std::size_t(k)]];
        const P& b = positions[indices[3 * i + std::size_t((k + 1) % 3)]];
        const float want = edge_lod(a, b, cam, s);
        EXPECT_EQ(std::memcmp(&want, &t[i].edge_lods[std::size_t(k)], 4), 0)
            << "triangle " << i << " edge " << k << ": " << t[i].edge_lods[std::size_t(k)] << " want " << want;
        top = std::max(top, want);
      }
      EXPECT_EQ(t[i].lod, std::min<std::uint32_t>(std::uint32_t(std::ceil(top)), kMaxTessellationLod));
      EXPECT_EQ(t[i].vertices, make_triangle_grid(t[i].lod).num_verts);
      (t[i].lod == 0 ? lod_zero : finer) += 1;
    }
  }
  EXPECT_GT(lod_zero, 0u);  // both sides of the boundary are in the test
  EXPECT_GT(finer, 0u);
}

// Cull and tally over ranges of triangles (what one thread runs): any cut of the mesh, run
// last range first or a thread a range, gives every tally and the totals of the whole pass.
// The view mixes every outcome: frustum-culled, back-facing (a flipped quad), a bad index,
// past the ramp and LODs up to 7.
TEST(Tessellator, CullAndTallyOverRangesIsTheWholePass) {
  GridMesh m = grid_mesh(16, 16);
  std::swap(m.indices[30], m.indices[31]);             // one triangle turned away
  m.indices[100] = std::uint32_t(m.positions.size());  // one bad index
  TessellationCamera cam = camera_at(4, 0.5, 4);
  cam.frustum[0] = {-1, 0, 0, 12};  // x <= 12
  LodSettings s;
  s.ramp_start_m = 5;
  s.ramp_end_m = 8;
  s.max_displacement_m = 0.1f;  // the turned triangle is 0.5 m behind the camera: culled
  std::vector<TriangleTally> whole;
  const TallyTotals all = cull_and_tally(m.view(), cam, s, whole);
  ASSERT_GT(all.culled_frustum, 0u);
  ASSERT_GT(all.culled_backface, 0u);
  ASSERT_EQ(all.bad_index, 1u);
  const auto same = [](const TriangleTally& a, const TriangleTally& b) {
    return a.visible == b.visible && a.lod == b.lod && a.vertices == b.vertices && a.indices == b.indices &&
           std::memcmp(a.edge_lods.data(), b.edge_lods.data(), sizeof a.edge_lods) == 0;
  };
  const auto same_totals = [](const TallyTotals& a, const TallyTotals& b) {
    return a.visible == b.visible && a.culled_frustum == b.culled_frustum && a.culled_backface == b.culled_backface &&
           a.bad_index == b.bad_index && a.sliver_capped == b.sliver_capped && a.vertices == b.vertices &&
           a.indices == b.indices;
  };
  const std::size_t n = whole.size();
  for (const std::size_t parts : {1u, 2u, 3u, 7u}) {
    std::vector<std::size_t> cut;
    for (std::size_t k = 0; k <= parts; ++k) cut.push_back(n * k / parts);
    // Last range first, into stale tallies (every one is written in full).
    std::vector<TriangleTally> reversed(n);
    for (TriangleTally& x : reversed) x = {true, {9, 9, 9}, 9, 99, 99};
    TallyTotals sum;
    for (std::size_t k = parts; k-- > 0;)
      sum += cull_and_tally_triangles(m.view(), cam, s, reversed, cut[k], cut[k + 1]);
    EXPECT_TRUE(same_totals(sum, all)) << parts << " ranges";
    for (std::size_t t = 0; t < n; ++t) ASSERT_TRUE(same(reversed[t], whole[t])) << parts << " ranges, triangle " << t;
    // At once, a thread a range.
    std::vector<TriangleTally> threaded(n);
    std::vector<TallyTotals> totals(parts);
    {
      std::vector<std::jthread> threads;
      for (std::size_t k = 0; k < parts; ++k)
        threads.emplace_back(
            [&, k] { totals[k] = cull_and_tally_triangles(m.view(), cam, s, threaded, cut[k], cut[k + 1]); });
    }
    TallyTotals threaded_sum;
    for (const TallyTotals& x : totals) threaded_sum += x;
    EXPECT_TRUE(same_totals(threaded_sum, all)) << parts << " ranges at once";
    for (std::size_t t = 0; t < n; ++t) ASSERT_TRUE(same(threaded[t], whole[t])) << parts << " ranges at once, " << t;
  }
  // A range past the mesh, or past a short vector, writes nothing out of bounds.
  std::vector<TriangleTally> short_out(10);
  const TallyTotals clipped = cull_and_tally_triangles(m.view(), cam, s, short_out, 0, n + 50);
  EXPECT_EQ(clipped.visible + clipped.culled_frustum + clipped.culled_backface + clipped.bad_index, 10u);
}

TEST(Tessellator, CullingIsConservativeByTheDisplacementBound) {
  const GridMesh m = grid_mesh(2, 2);
  std::vector<TriangleTally> t;
  // Below the ground (facing +Y): back-facing by 3 m, more than the 1 m bound: culled.
  TallyTotals totals = cull_and_tally(m.view(), camera_at(1, -3, 1), {}, t);
  EXPECT_EQ(totals.culled_backface, t.size());
  // 0.5 m below: displacement could still show it: kept.
  totals = cull_and_tally(m.view(), camera_at(1, -0.5, 1), {}, t);
  EXPECT_EQ(totals.visible, t.size());
  // A frustum plane x >= 10 culls the whole grid (x up to 2, grown by 1 m)...
  TessellationCamera cam = camera_at(1, 2, 1);
  cam.frustum[0] = {1, 0, 0, -10};
  totals = cull_and_tally(m.view(), cam, {}, t);
  EXPECT_EQ(totals.culled_frustum, t.size());
  // A plane counts in whichever slot it sits, after unused (all-zero) ones too.
  TessellationCamera last_slot = camera_at(1, 2, 1);
  last_slot.frustum[5] = {1, 0, 0, -10};
  EXPECT_EQ(cull_and_tally(m.view(), last_slot, {}, t).culled_frustum, t.size());
  // ...x >= 1.5 culls none: even the quads at x in [0, 1] could reach it displaced by 1 m.
  cam.frustum[0] = {1, 0, 0, -1.5};
  totals = cull_and_tally(m.view(), cam, {}, t);
  EXPECT_EQ(totals.visible, t.size());
  // Culling a triangle does not change its neighbours' edges: with no displacement and the
  // plane x >= 1.2, the quads at x in [0, 1] go and those at [1, 2] keep their edge LODs.
  LodSettings flat;
  flat.max_displacement_m = 0;
  std::vector<TriangleTally> all, some;
  cull_and_tally(m.view(), camera_at(0, 1, 0), flat, all);
  cam = camera_at(0, 1, 0);
  cam.frustum[0] = {1, 0, 0, -1.2};
  totals = cull_and_tally(m.view(), cam, flat, some);
  EXPECT_EQ(totals.culled_frustum, t.size() / 2);
  for (std::size_t i = 0; i < all.size(); ++i)
    if (some[i].visible) {
      EXPECT_EQ(some[i].edge_lods, all[i].edge_lods);
    }
  // A bad index is counted and skipped.
  GridMesh bad = grid_mesh(1, 1);
  bad.indices[4] = 99;
  totals = cull_and_tally(bad.view(), camera_at(0, 1, 0), {}, t);
  EXPECT_EQ(totals.bad_index, 1u);
  EXPECT_EQ(totals.visible, 1u);
}

// The forms that reuse a frame's allocation and work list give what fresh calls give, with
// nothing of the previous frame's left over, whether it had more triangles or fewer.
TEST(Tessellator, ReusedAllocationsAndWorkListsMatchFreshOnes) {
  const GridMesh big = grid_mesh(6, 6), small = grid_mesh(2, 3);
  std::vector<TriangleTally> a, b;
  LodSettings s;
  s.target_edge_pixels = 30;
  cull_and_tally(big.view(), camera_at(3, 0.8, 3), s, a);
  cull_and_tally(small.view(), camera_at(5, 4, 5), s, b);
  PoolAllocation reused;
  std::vector<TessellationWork> work;
  for (const std::vector<TriangleTally>* t : {&a, &b, &a}) {
    for (const PoolSizes pools : {PoolSizes{1u << 20, 3u << 20}, PoolSizes{40, 60}}) {
      allocate_pools(*t, pools, reused);
      const PoolAllocation fresh = allocate_pools(*t, pools);
      EXPECT_EQ(reused.first_vertex, fresh.first_vertex);
      EXPECT_EQ(reused.first_index, fresh.first_index);
      EXPECT_EQ(reused.vertices_used, fresh.vertices_used);
      EXPECT_EQ(reused.indices_used, fresh.indices_used);
      EXPECT_EQ(reused.allocated, fresh.allocated);
      EXPECT_EQ(reused.dropped, fresh.dropped);
      EXPECT_EQ(reused.dropped_vertices, fresh.dropped_vertices);
      EXPECT_EQ(reused.draw.index_count, fresh.draw.index_count);
      EXPECT_EQ(reused.morphing, fresh.morphing);
      for (std::uint32_t per : {kDefaultWorkersPerItem, 7u}) {
        setup_work(*t, reused, per, work);
        const std::vector<TessellationWork> expect = setup_work(*t, fresh, per);
        ASSERT_EQ(work.size(), expect.size());
        for (std::size_t i = 0; i < work.size(); ++i) {
          EXPECT_EQ(work[i].triangle, expect[i].triangle);
          EXPECT_EQ(work[i].part, expect[i].part);
          EXPECT_EQ(work[i].first, expect[i].first);
          EXPECT_EQ(work[i].count, expect[i].count);
        }
      }
    }
  }
}

// The morph pass's dispatch: allocate_pools lists, in order, exactly the allocated triangles
// whose edges are not all at their whole LOD (LOD 0 never morphs; a NaN edge LOD is not
// whole), and none it dropped.
TEST(Tessellator, AllocationListsTheTrianglesThatMorph) {
  const GridMesh m = grid_mesh(10, 10);
  std::vector<TriangleTally> t;
  LodSettings s;
  s.target_edge_pixels = 30;
  s.ramp_start_m = 3;
  s.ramp_end_m = 5;
  cull_and_tally(m.view(), camera_at(2.5, 0.6, 2.5), s, t);
  // The first triangle of LOD 1 or more, at its whole LOD but for a NaN edge.
  const std::uint32_t nan_edge = std::uint32_t(
      std::find_if(t.begin(), t.end(), [](const TriangleTally& x) { return x.visible && x.lod > 0; }) - t.begin());
  ASSERT_LT(nan_edge, t.size());
  t[nan_edge].edge_lods = {float(t[nan_edge].lod), std::numeric_limits<float>::quiet_NaN(), float(t[nan_edge].lod)};
  std::uint64_t vertices = 0;
  for (const TriangleTally& x : t) vertices += x.vertices;
  const PoolAllocation a = allocate_pools(t, {std::uint32_t(vertices * 3 / 4), 3u << 20});
  ASSERT_GT(a.dropped, 0u);
  std::size_t lod0 = 0;
  std::vector<std::uint32_t> expect;
  for (std::uint32_t i = 0; i < t.size(); ++i) {
    if (a.first_vertex[i] == kNotAllocated) continue;
    const float l = float(t[i].lod);
    const bool at_whole = t[i].edge_lods[0] == l && t[i].edge_lods[1] == l && t[i].edge_lods[2] == l;
    lod0 += t[i].lod == 0;
    if (t[i].lod != 0 && !at_whole) expect.push_back(i);
  }
  EXPECT_GT(lod0, 0u);            // the view has triangles that do not morph,
  EXPECT_GT(expect.size(), 10u);  // and ones that do
  EXPECT_EQ(a.morphing, expect);
  EXPECT_TRUE(std::find(a.morphing.begin(), a.morphing.end(), nan_edge) != a.morphing.end());
}

TEST(Tessellator, PoolsNeverOverflowAndDropWholeTriangles) {
  const GridMesh m = grid_mesh(8, 8);
  std::vector<TriangleTally> t;
  const TallyTotals totals = cull_and_tally(m.view(), camera_at(0.1, 0.8, 0.1), {}, t);
  ASSERT_EQ(totals.visible, t.size());
  for (std::uint32_t capacity : {1u << 30, std::uint32_t(totals.vertices / 3), 100u, 2u}) {
    PoolSizes pools{capacity, capacity * 3};
    const PoolAllocation a = allocate_pools(t, pools);
    EXPECT_LE(a.vertices_used, pools.vertices);
    EXPECT_LE(a.indices_used, pools.indices);
    EXPECT_EQ(a.allocated + a.dropped, totals.visible);
    EXPECT_EQ(a.draw.index_count, a.indices_used);
    // Ranges are contiguous in triangle order and never overlap.
    std::uint32_t next_v = 0, next_i = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (a.first_vertex[i] == kNotAllocated) continue;
      EXPECT_EQ(a.first_vertex[i], next_v);
      EXPECT_EQ(a.first_index[i], next_i);
      next_v += t[i].vertices;
      next_i += t[i].indices;
    }
    EXPECT_EQ(next_v, a.vertices_used);
    if (capacity == (1u << 30)) {
      EXPECT_EQ(a.dropped, 0u);
    }
    if (capacity == 2u) {
      EXPECT_EQ(a.allocated, 0u);  // even LOD 0 needs 3 vertices
    }
  }
}

TEST(Tessellator, EveryAllocatedVertexIsWrittenOnceAndSharedEdgesDecodeToTheSameBits) {
  for (double height : {0.6, 3.0}) {  // fine and coarse LODs
    const GridMesh m = grid_mesh(3, 3, 0.0f);
    std::vector<TriangleTally> t;
    LodSettings s;
    s.target_edge_pixels = 40;
    cull_and_tally(m.view(), camera_at(1.5, height, 1.5), s, t);
    // Same LOD everywhere for this test (morphing across LODs is the next pass).
    std::uint32_t lod = 0;
    for (const auto& x : t) lod = std::max(lod, x.lod);
    for (auto& x : t) {
      x.lod = lod;
      x.vertices = make_triangle_grid(lod).num_verts;
      x.indices = make_triangle_grid(lod).index_count;
    }
    const PoolAllocation a = allocate_pools(t, {1u << 22, 3u << 22});
    ASSERT_EQ(a.dropped, 0u);
    const std::vector<TessellationWork> work = setup_work(t, a, 64);
    std::vector<formats::SubdVertex> vertices(a.vertices_used);
    std::vector<std::uint32_t> indices(a.indices_used, kNotAllocated);
    std::memset(vertices.data(), 0xFF, vertices.size() * sizeof(formats::SubdVertex));
    tessellate(m.view(), t, a, work, {}, vertices, indices);
    // Every vertex slot written (no 0xFF left), every index inside its own triangle's range.
    for (const auto& v : vertices)
      ASSERT_NE(formats::decode_subd_vertex(v).base_triangle, formats::kSubdMaxBaseTriangle);
    for (std::size_t tri = 0; tri < t.size(); ++tri)
      for (std::uint32_t k = 0; k < t[tri].indices; ++k) {
        const std::uint32_t i = indices[a.first_index[tri] + k];
        ASSERT_GE(i, a.first_vertex[tri]);
        ASSERT_LT(i, a.first_vertex[tri] + t[tri].vertices);
      }
    // Decoded positions: on the plane, and points shared by several triangles identical bits.
    std::map<std::array<std::int64_t, 2>, P> seen;  // grid point (in 1/2^L m) -> position
    const double n = double(1u << lod);
    for (const auto& v : vertices) {
      const P p = subd_position(m.view(), v);
      ASSERT_EQ(p[1], 0.0f);
      const std::array<std::int64_t, 2> key{std::llround(p[0] * n), std::llround(p[2] * n)};
      ASSERT_NEAR(p[0] * n, double(key[0]), 1e-3);
      auto [it, fresh] = seen.emplace(key, p);
      if (!fresh) {
        ASSERT_EQ(std::memcmp(it->second.data(), p.data(), sizeof(P)), 0) << "a crack at " << p[0] << "," << p[2];
      }
    }
    // The tessellated triangles cover the 3 x 3 m area: the grid has (3 n + 1)^2 points.
    EXPECT_EQ(seen.size(), std::size_t((3 * n + 1) * (3 * n + 1))) << "lod " << lod;
  }
}

// tessellate() copies a per-LOD template and patches the base triangle in: every vertex it
// writes, at every LOD, with and without displacement, is what make_subd_vertex gives for
// that grid point, including base triangle indices that need all three index bytes.
TEST(Tessellator, TemplatesWriteWhatMakeSubdVertexWould) {
  GridMesh m = grid_mesh(1, 1);
  const std::uint32_t far_triangle = 0x012345;  // index bytes 0x45, 0x23, 0x01
  while (m.indices.size() / 3 <= far_triangle) m.indices.insert(m.indices.end(), {0, 2, 1});
  const TessellationMesh mesh = m.view();
  const Displacement wave = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
    return std::array<float, 3>{0.01f * p[0], 0.2f * std::sin(5.0f * p[0] + 3.0f * p[2]), 0};
  };
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod)
    for (const bool displaced : {false, true}) {
      std::vector<TriangleTally> tallies(mesh.triangle_count);
      for (std::uint32_t t : {1u, far_triangle}) {
        tallies[t].visible = true;
        tallies[t].lod = lod;
        tallies[t].vertices = make_triangle_grid(lod).num_verts;
        tallies[t].indices = make_triangle_grid(lod).index_count;
      }
      const PoolAllocation a = allocate_pools(tallies, {1u << 20, 3u << 20});
      std::vector<formats::SubdVertex> vertices(a.vertices_used);
      std::vector<std::uint32_t> indices(a.indices_used);
      const Displacement d = displaced ? wave : Displacement{};
      tessellate(mesh, tallies, a, setup_work(tallies, a, 7), d, vertices, indices);
      if (!displaced) {
        // The portable copies write what the fastest path (AVX2, where present) writes.
        std::vector<formats::SubdVertex> portable(a.vertices_used);
        std::vector<std::uint32_t> portable_indices(a.indices_used);
        tessellate(mesh, tallies, a, setup_work(tallies, a, 7), d, portable, portable_indices,
                   TessellatePath::portable);
        ASSERT_EQ(std::memcmp(portable.data(), vertices.data(), vertices.size() * sizeof(formats::SubdVertex)), 0)
            << "lod " << lod;
        ASSERT_EQ(portable_indices, indices) << "lod " << lod;
      }
      const TriangleGrid g = make_triangle_grid(lod);
      for (std::uint32_t t : {1u, far_triangle})
        for (std::uint32_t y = 0; y <= g.num_edges; ++y)
          for (std::uint32_t x = 0; x + y <= g.num_edges; ++x) {
            const formats::SubdVertex want = make_subd_vertex(mesh, t, float(g.num_edges - x - y) / float(g.num_edges),
                                                              float(x) / float(g.num_edges), d);
            const formats::SubdVertex& got = vertices[a.first_vertex[t] + vertex_index(g, x, y)];
            ASSERT_EQ(std::memcmp(want.bytes, got.bytes, 12), 0)
                << "lod " << lod << " triangle " << t << " (" << x << ", " << y << ")";
          }
      // Indices: each grid triangle's corners, offset into the pool.
      for (std::uint32_t t : {1u, far_triangle})
        for (std::uint32_t y = 0; y < g.num_edges; ++y)
          for (std::uint32_t x = 0; x < triangles_in_row(g, y); ++x) {
            const auto corners = triangle_vertices(x, y);
            for (int k = 0; k < 3; ++k)
              ASSERT_EQ(indices[a.first_index[t] + 3 * triangle_index(g, x, y) + std::uint32_t(k)],
                        a.first_vertex[t] + vertex_index(g, corners[std::size_t(k)][0], corners[std::size_t(k)][1]));
          }
    }
}

// Undisplaced, tessellating copies per-LOD templates (whole triangles in slot order when one
// item holds them); the displaced path encodes every vertex itself. With a zero
// displacement both must write the same pools, at every LOD and item size, and every output
// triangle must be a grid triangle: 1 / 4^L of its base triangle's area, facing the same way.
TEST(Tessellator, TemplateCopiesWriteWhatEncodingEachVertexWrites) {
  const GridMesh m = grid_mesh(2, 2, 0.0f);
  const Displacement zero = [](std::uint32_t, float, float, const std::array<float, 3>&) {
    return std::array<float, 3>{0, 0, 0};
  };
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    std::vector<TriangleTally> t(m.indices.size() / 3);
    const TriangleGrid g = make_triangle_grid(lod);
    for (auto& x : t) {
      x.visible = true;
      x.lod = lod;
      x.edge_lods = {float(lod), float(lod), float(lod)};
      x.vertices = g.num_verts;
      x.indices = g.index_count;
    }
    const PoolAllocation a = allocate_pools(t, {1u << 22, 3u << 22});
    ASSERT_EQ(a.dropped, 0u);
    // Item sizes: whole triangles up to LOD 4, and runs of slots and rows whose lengths are
    // and are not multiples of a vector (the copies' overlapping last vector).
    for (std::uint32_t per_item : {256u, 5u, 8u, 11u, 24u})
      for (const TessellatePath path : {TessellatePath::fastest, TessellatePath::portable}) {
        const std::vector<TessellationWork> work = setup_work(t, a, per_item);
        std::vector<formats::SubdVertex> copied(a.vertices_used), encoded(a.vertices_used);
        std::vector<std::uint32_t> indices(a.indices_used), indices2(a.indices_used);
        tessellate(m.view(), t, a, work, {}, copied, indices, path);
        tessellate(m.view(), t, a, work, zero, encoded, indices2);
        ASSERT_EQ(std::memcmp(copied.data(), encoded.data(), copied.size() * sizeof(formats::SubdVertex)), 0)
            << "LOD " << lod << ", " << per_item << " workers an item, path " << int(path);
        ASSERT_EQ(indices, indices2);
        for (std::size_t tri = 0; tri < t.size(); ++tri)
          for (std::uint32_t k = 0; k < g.index_count; k += 3) {
            P p[3];
            for (int c = 0; c < 3; ++c)
              p[c] = subd_position(m.view(), copied[indices[a.first_index[tri] + k + std::uint32_t(c)]]);
            // Signed area seen from +Y (the grid's base triangles are 0.5 m^2, counter-clockwise).
            const double area = 0.5 * ((double(p[2][0]) - p[0][0]) * (double(p[1][2]) - p[0][2]) -
                                       (double(p[1][0]) - p[0][0]) * (double(p[2][2]) - p[0][2]));
            ASSERT_NEAR(area, 0.5 / double(1u << (2 * lod)), 1e-9)
                << "LOD " << lod << " triangle " << tri << " index " << k;
          }
      }
  }
}

// Runs of LOD 0 triangles (everything past the ramp: most of a view) are written a block of
// triangles at a time. Runs of every length from 1 to 40, broken by triangles at other
// LODs, by culled ones and by ones a full pool dropped, on both paths: every vertex is what
// make_subd_vertex gives and every index its grid corner, and nothing is written outside
// the allocated slots.
TEST(Tessellator, RunsOfLodZeroTrianglesWriteWhatEachTriangleWouldAlone) {
  const GridMesh m = grid_mesh(30, 30);  // 1,800 triangles
  const TessellationMesh mesh = m.view();
  std::vector<TriangleTally> tallies(mesh.triangle_count);
  std::vector<bool> culled(mesh.triangle_count, false);
  std::uint32_t t = 0, run = 1;
  while (t < mesh.triangle_count) {
    t += run;                                                         // a run of LOD 0 (tallies start at LOD 0)
    if (t < mesh.triangle_count) tallies[t++].lod = 1 + run % 3;      // broken by another LOD
    if (run % 4 == 0 && t < mesh.triangle_count) culled[t++] = true;  // or by a culled triangle
    run = run % 40 + 1;
  }
  for (std::uint32_t i = 0; i < tallies.size(); ++i) {
    TriangleTally& x = tallies[i];
    const TriangleGrid g = make_triangle_grid(x.lod);
    x.visible = !culled[i];
    x.edge_lods = {float(x.lod), float(x.lod), float(x.lod)};
    x.vertices = x.visible ? g.num_verts : 0;
    x.indices = x.visible ? g.index_count : 0;
  }
  // A pool that drops the last triangles whole, so runs near the end stop at a dropped one.
  std::uint64_t all_vertices = 0, all_indices = 0;
  for (const auto& x : tallies) all_vertices += x.vertices, all_indices += x.indices;
  const PoolAllocation a = allocate_pools(tallies, {std::uint32_t(all_vertices * 9 / 10), std::uint32_t(all_indices)});
  ASSERT_GT(a.dropped, 0u);
  for (const TessellatePath path : {TessellatePath::fastest, TessellatePath::portable}) {
    // One slot past each pool, to catch a write beyond what was allocated.
    std::vector<formats::SubdVertex> vertices(a.vertices_used + 1);
    std::vector<std::uint32_t> indices(a.indices_used + 1, 0xDEADBEEFu);
    std::memset(vertices.data(), 0xAB, vertices.size() * sizeof(formats::SubdVertex));
    tessellate(mesh, tallies, a, setup_work(tallies, a), {}, vertices, indices, path);
    EXPECT_EQ(vertices.back().bytes[0], 0xAB);
    EXPECT_EQ(indices.back(), 0xDEADBEEFu);
    std::size_t checked = 0;
    for (std::uint32_t tri = 0; tri < tallies.size(); ++tri) {
      if (a.first_vertex[tri] == kNotAllocated) continue;
      const TriangleGrid g = make_triangle_grid(tallies[tri].lod);
      for (std::uint32_t y = 0; y <= g.num_edges; ++y)
        for (std::uint32_t x = 0; x + y <= g.num_edges; ++x) {
          const formats::SubdVertex want = make_subd_vertex(mesh, tri, float(g.num_edges - x - y) / float(g.num_edges),
                                                            float(x) / float(g.num_edges), {});
          ASSERT_EQ(std::memcmp(want.bytes, vertices[a.first_vertex[tri] + vertex_index(g, x, y)].bytes, 12), 0)
              << "triangle " << tri << " path " << int(path);
        }
      for (std::uint32_t y = 0; y < g.num_edges; ++y)
        for (std::uint32_t x = 0; x < triangles_in_row(g, y); ++x) {
          const auto corners = triangle_vertices(x, y);
          for (int k = 0; k < 3; ++k)
            ASSERT_EQ(indices[a.first_index[tri] + 3 * triangle_index(g, x, y) + std::uint32_t(k)],
                      a.first_vertex[tri] + vertex_index(g, corners[std::size_t(k)][0], corners[std::size_t(k)][1]))
                << "triangle " << tri << " path " << int(path);
        }
      ++checked;
    }
    EXPECT_EQ(checked, a.allocated);
  }
}

// Tessellate and morph given inputs that disagree with the allocation (pools not resized for
// the frame, tallies raised since allocate and setup_work, a work list naming a triangle past
// the allocation or a span past its LOD) write nothing past the pools the allocation placed:
// the slots beyond them, filled before, are untouched, and too-small pools get nothing.
TEST(Tessellator, PassesGivenInputsThatDisagreeWriteNothingPastThePools) {
  const GridMesh m = grid_mesh(6, 6);
  const TessellationMesh mesh = m.view();
  LodSettings lod;
  lod.target_edge_pixels = 40;
  std::vector<TriangleTally> tallies;
  cull_and_tally(mesh, camera_at(1.5, 0.8, 1.5), lod, tallies);
  const PoolAllocation a = allocate_pools(tallies, {1u << 20, 1u << 22});
  const std::vector<TessellationWork> work = setup_work(tallies, a, 7);
  ASSERT_GT(a.morphing.size(), 5u);
  const Displacement bumps = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
    return std::array<float, 3>{0, 0.01f * std::sin(3.0f * p[0]), 0};
  };
  formats::SubdVertex filler;
  std::memset(filler.bytes, 0xAB, sizeof filler.bytes);
  const auto untouched_from = [&](const std::vector<formats::SubdVertex>& v, std::size_t first) {
    for (std::size_t k = first; k < v.size(); ++k)
      if (std::memcmp(v[k].bytes, filler.bytes, sizeof filler.bytes) != 0) return false;
    return true;
  };
  const auto untouched_indices_from = [](const std::vector<std::uint32_t>& v, std::size_t first) {
    return std::all_of(v.begin() + std::ptrdiff_t(first), v.end(), [](std::uint32_t i) { return i == 0xABABABABu; });
  };
  // Raised by two LODs (counts to match), edges fractional: every triangle's grid outgrows
  // where it was placed.
  std::vector<TriangleTally> raised = tallies;
  for (TriangleTally& t : raised) {
    if (!t.visible) continue;
    t.lod = std::min(t.lod + 2, kMaxTessellationLod);
    t.edge_lods = {float(t.lod) - 0.5f, float(t.lod) - 0.25f, float(t.lod) - 0.75f};
    t.vertices = make_triangle_grid(t.lod).num_verts;
    t.indices = make_triangle_grid(t.lod).index_count;
  }
  // A work list with an item for a triangle past the allocation and one past its template.
  const std::vector<TessellationWork> odd = [&] {
    std::vector<TessellationWork> list = work;
    list.push_back({std::uint32_t(tallies.size() + 5), WorkPart::whole, 0, 15});
    list.push_back({a.morphing.front(), WorkPart::vertices, 100000, 7});
    list.push_back({a.morphing.front(), WorkPart::rows, 0, 1000});
    // The last placed triangle as a whole LOD 4 item: more than it was given, at the pools' end.
    std::uint32_t last = 0;
    for (std::uint32_t t = 0; t < tallies.size(); ++t)
      if (a.first_vertex[t] != kNotAllocated) last = t;
    list.push_back({last, WorkPart::whole, 0, 153});
    return list;
  }();
  int cases = 0;
  for (const bool displaced : {false, true})
    for (const TessellatePath path : {TessellatePath::fastest, TessellatePath::portable}) {
      const Displacement d = displaced ? bumps : Displacement{};
      // Pools one entry short: nothing written, false / 0 back.
      std::vector<formats::SubdVertex> short_vertices(a.vertices_used - 1, filler);
      std::vector<std::uint32_t> short_indices(a.indices_used, 0xABABABABu);
      EXPECT_FALSE(tessellate(mesh, tallies, a, work, d, short_vertices, short_indices, path));
      EXPECT_EQ(morph(mesh, tallies, a, d, short_vertices), 0u);
      EXPECT_TRUE(untouched_from(short_vertices, 0));
      EXPECT_TRUE(untouched_indices_from(short_indices, 0));
      // The pools with 64 slots past the allocation's end, filled.
      for (const std::vector<TriangleTally>* given : {&raised, &tallies}) {
        for (const std::vector<TessellationWork>* items : {&work, &odd}) {
          std::vector<formats::SubdVertex> vertices(a.vertices_used + 64, filler);
          std::vector<std::uint32_t> indices(a.indices_used + 64, 0xABABABABu);
          EXPECT_TRUE(tessellate(mesh, *given, a, *items, d, vertices, indices, path));
          morph(mesh, *given, a, d, vertices);
          EXPECT_TRUE(untouched_from(vertices, a.vertices_used)) << displaced << " " << (given == &raised);
          EXPECT_TRUE(untouched_indices_from(indices, a.indices_used)) << displaced << " " << (given == &raised);
          if (given == &tallies) {
            // With the allocation's own tallies the odd items change nothing.
            std::vector<formats::SubdVertex> plain(a.vertices_used + 64, filler);
            std::vector<std::uint32_t> plain_indices(a.indices_used + 64, 0xABABABABu);
            tessellate(mesh, tallies, a, work, d, plain, plain_indices, path);
            morph(mesh, tallies, a, d, plain);
            EXPECT_EQ(std::memcmp(plain.data(), vertices.data(), plain.size() * sizeof(formats::SubdVertex)), 0);
            EXPECT_EQ(plain_indices, indices);
            EXPECT_FALSE(untouched_from(plain, 0));
          }
          ++cases;
        }
      }
    }
  EXPECT_EQ(cases, 16);
}
