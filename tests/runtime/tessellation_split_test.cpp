// Tessellate and morph split across threads (tessellation_split.h): the parts cover every
// work item and base triangle once, keep each triangle's items in one part, weigh about the
// same, and give the pools the same bytes as one thread, run in any order or at once.
#include "probeforge/runtime/tessellation_split.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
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

// A view of a 12 x 12 m grid from 0.4 m above one corner's quarter: LODs 0 to 7 with
// fractional edges (so morph moves vertices), triangles of LOD 5 and up split into many
// items, and, with `tight` pools, the last triangles dropped.
struct View {
  GridMesh grid = grid_mesh(12, 12);
  std::vector<TriangleTally> tallies;
  PoolAllocation allocation;
  std::vector<TessellationWork> work;

  View(bool tight, std::uint32_t workers_per_item) {
    LodSettings s;
    s.target_edge_pixels = 40;
    s.max_displacement_m = 0.05f;
    s.ramp_start_m = 4;  // LOD 0 past 6 m: runs of LOD 0 triangles, which tessellate writes as blocks
    s.ramp_end_m = 6;
    cull_and_tally(grid.view(), camera_at(3.3, 0.4, 3.6), s, tallies);
    std::uint64_t vertices = 0, indices = 0;
    for (const TriangleTally& t : tallies) vertices += t.vertices, indices += t.indices;
    allocate_pools(tallies,
                   tight ? PoolSizes{std::uint32_t(vertices * 4 / 5), std::uint32_t(indices)}
                         : PoolSizes{std::uint32_t(vertices), std::uint32_t(indices)},
                   allocation);
    setup_work(tallies, allocation, workers_per_item, work);
  }
};

const Displacement kWaves = [](std::uint32_t, float, float, const std::array<float, 3>& p) {
  return std::array<float, 3>{0, 0.05f * std::sin(3 * p[0]) * std::cos(2 * p[2]), 0};
};

struct Pools {
  std::vector<formats::SubdVertex> vertices;
  std::vector<std::uint32_t> indices;
  std::uint64_t morphed = 0;
  bool operator==(const Pools& o) const {
    return vertices.size() == o.vertices.size() && indices == o.indices && morphed == o.morphed &&
           std::memcmp(vertices.data(), o.vertices.data(), vertices.size() * sizeof(formats::SubdVertex)) == 0;
  }
};

Pools empty_pools(const View& v) {
  Pools p;
  p.vertices.resize(v.allocation.vertices_used);
  std::memset(p.vertices.data(), 0xAB, p.vertices.size() * sizeof(formats::SubdVertex));
  p.indices.assign(v.allocation.indices_used, 0xDEADBEEFu);
  return p;
}

// A part as a frame runs it: tessellate leaving the morphing triangles' vertices to morph
// (the whole-list runs they are compared with write the grid first: the same bytes after).
void run_part(const View& v, const Displacement& d, const TessellationPart& part, Pools& p) {
  const std::span<const TessellationWork> items(v.work);
  tessellate_items(v.grid.view(), v.tallies, v.allocation,
                   items.subspan(part.first_item, part.end_item - part.first_item), d, p.vertices, p.indices,
                   TessellatePath::fastest, MorphingVertices::leave_to_morph);
  // Counted apart and added: parts that run at once must not share a counter.
  const std::uint64_t n =
      morph_triangles(v.grid.view(), v.tallies, v.allocation, d, p.vertices, part.first_triangle, part.end_triangle);
  p.morphed += n;
}

}  // namespace

TEST(TessellationSplit, PartsCoverEveryItemAndTriangleOnceAndKeepTrianglesWhole) {
  for (const bool tight : {false, true})
    for (const std::uint32_t per_item : {kDefaultWorkersPerItem, 7u}) {
      const View v(tight, per_item);
      const std::uint32_t triangles = std::uint32_t(v.tallies.size());
      if (tight) {
        ASSERT_GT(v.allocation.dropped, 0u);
      }
      std::uint64_t heaviest = 0;  // the most pool bytes one triangle takes
      for (std::uint32_t t = 0; t < triangles; ++t) {
        if (v.allocation.first_vertex[t] == kNotAllocated) continue;
        heaviest =
            std::max<std::uint64_t>(heaviest, 12 * std::uint64_t(v.tallies[t].vertices) + 4 * v.tallies[t].indices);
      }
      const std::uint64_t total =
          12 * std::uint64_t(v.allocation.vertices_used) + 4 * std::uint64_t(v.allocation.indices_used);
      for (std::uint32_t n = 0; n <= 9; ++n) {
        const std::vector<TessellationPart> parts = split_tessellation(v.work, v.allocation, triangles, n);
        ASSERT_EQ(parts.size(), std::max(n, 1u));
        EXPECT_EQ(parts.front().first_item, 0u);
        EXPECT_EQ(parts.front().first_triangle, 0u);
        EXPECT_EQ(parts.back().end_item, v.work.size());
        EXPECT_EQ(parts.back().end_triangle, triangles);
        for (std::size_t k = 0; k < parts.size(); ++k) {
          const TessellationPart& p = parts[k];
          if (k > 0) {
            EXPECT_EQ(p.first_item, parts[k - 1].end_item) << n << " parts, part " << k;
            EXPECT_EQ(p.first_triangle, parts[k - 1].end_triangle) << n << " parts, part " << k;
          }
          ASSERT_LE(p.first_item, p.end_item);
          ASSERT_LE(p.first_triangle, p.end_triangle);
          std::uint64_t bytes = 0;
          for (std::size_t i = p.first_item; i < p.end_item; ++i) {
            // Each item's triangle is morphed by the same part, after it.
            const std::uint32_t t = v.work[i].triangle;
            ASSERT_GE(t, p.first_triangle) << n << " parts, part " << k << ", item " << i;
            ASSERT_LT(t, p.end_triangle) << n << " parts, part " << k << ", item " << i;
            if (i == p.first_item || v.work[i - 1].triangle != t)
              bytes += 12 * std::uint64_t(v.tallies[t].vertices) + 4 * v.tallies[t].indices;
          }
          // About equal shares: a part overshoots its share by at most the triangle that
          // crosses its cut.
          EXPECT_LE(bytes, total / parts.size() + heaviest) << n << " parts, part " << k;
        }
      }
    }
}

TEST(TessellationSplit, AnySplitWritesTheSameBytesAsOneThread) {
  for (const bool tight : {false, true})
    for (const std::uint32_t per_item : {kDefaultWorkersPerItem, 7u})
      for (const Displacement& d : {Displacement{}, kWaves}) {
        const View v(tight, per_item);
        Pools one = empty_pools(v);
        tessellate(v.grid.view(), v.tallies, v.allocation, v.work, d, one.vertices, one.indices);
        one.morphed = morph(v.grid.view(), v.tallies, v.allocation, d, one.vertices);
        ASSERT_GT(one.morphed, 0u);  // the view morphs: the split of morph is tested too
        for (const std::uint32_t n : {2u, 3u, 5u, 8u}) {
          const std::vector<TessellationPart> parts =
              split_tessellation(v.work, v.allocation, std::uint32_t(v.tallies.size()), n);
          // Last part first, on one thread.
          Pools reversed = empty_pools(v);
          for (std::size_t k = parts.size(); k-- > 0;) run_part(v, d, parts[k], reversed);
          EXPECT_TRUE(reversed == one) << n << " parts in reverse, tight " << tight << ", " << per_item
                                       << " workers an item, displaced " << bool(d);
          // At once, a thread a part.
          Pools threaded = empty_pools(v);
          std::vector<std::uint64_t> morphed(parts.size(), 0);
          {
            std::vector<std::jthread> threads;
            for (std::size_t k = 0; k < parts.size(); ++k)
              threads.emplace_back([&, k] {
                const std::span<const TessellationWork> items(v.work);
                const TessellationPart& p = parts[k];
                tessellate_items(v.grid.view(), v.tallies, v.allocation,
                                 items.subspan(p.first_item, p.end_item - p.first_item), d, threaded.vertices,
                                 threaded.indices, TessellatePath::fastest, MorphingVertices::leave_to_morph);
                morphed[k] = morph_triangles(v.grid.view(), v.tallies, v.allocation, d, threaded.vertices,
                                             p.first_triangle, p.end_triangle);
              });
          }
          for (const std::uint64_t m : morphed) threaded.morphed += m;
          EXPECT_TRUE(threaded == one) << n << " parts at once, tight " << tight << ", " << per_item
                                       << " workers an item, displaced " << bool(d);
        }
      }
}

// Nothing visible (the camera below the grid, every triangle back-facing): no work items,
// every part empty but the last, which takes every triangle for morph (which finds nothing
// to do), and running the parts writes nothing.
TEST(TessellationSplit, AFrameWithNothingVisibleSplitsIntoEmptyParts) {
  const GridMesh m = grid_mesh(4, 4);
  std::vector<TriangleTally> tallies;
  const TallyTotals totals = cull_and_tally(m.view(), camera_at(2, -3, 2), LodSettings{}, tallies);
  ASSERT_EQ(totals.visible, 0u);
  const PoolAllocation a = allocate_pools(tallies, {});
  const std::vector<TessellationWork> work = setup_work(tallies, a);
  ASSERT_TRUE(work.empty());
  for (const std::uint32_t n : {1u, 3u}) {
    const std::vector<TessellationPart> parts = split_tessellation(work, a, std::uint32_t(tallies.size()), n);
    ASSERT_EQ(parts.size(), n);
    for (std::size_t k = 0; k < parts.size(); ++k) {
      EXPECT_EQ(parts[k].first_item, 0u);
      EXPECT_EQ(parts[k].end_item, 0u);
      EXPECT_EQ(parts[k].first_triangle, 0u);
      EXPECT_EQ(parts[k].end_triangle, k + 1 == parts.size() ? tallies.size() : 0u);
    }
    std::vector<formats::SubdVertex> vertices;
    std::vector<std::uint32_t> indices;
    for (const TessellationPart& p : parts) {
      tessellate_items(m.view(), tallies, a, {}, {}, vertices, indices);
      EXPECT_EQ(morph_triangles(m.view(), tallies, a, {}, vertices, p.first_triangle, p.end_triangle), 0u);
    }
  }
  // No triangles at all.
  const std::vector<TessellationPart> none = split_tessellation({}, PoolAllocation{}, 0, 2);
  ASSERT_EQ(none.size(), 2u);
  EXPECT_EQ(none.back().end_triangle, 0u);
  // A work list that names triangles the allocation does not hold (not setup_work's): parts
  // still cover it, and nothing past the allocation is read (the sanitizer build checks).
  const std::vector<TessellationWork> stray = {{3, WorkPart::whole, 0, 3}, {9, WorkPart::whole, 0, 3}};
  const std::vector<TessellationPart> odd = split_tessellation(stray, PoolAllocation{}, 10, 2);
  ASSERT_EQ(odd.size(), 2u);
  EXPECT_EQ(odd.front().first_item, 0u);
  EXPECT_EQ(odd.back().end_item, stray.size());
  EXPECT_EQ(odd.back().end_triangle, 10u);
}
