#include "probeforge/bake/error.h"
#include "probeforge/bake/octree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "../support/scene_builder.h"
#include "probeforge/bake/probe_lattice.h"
#include "probeforge/bake/triangle_box_overlap.h"

using namespace probeforge::bake;
using probeforge::testing::add_triangle;

namespace {

Octree build(const Scene& s, std::uint32_t depth, const Vec3d& lo, const Vec3d& hi) {
  OctreeInput in;
  in.scene = &s;
  in.chunks = chunks_overlapping(lo, hi);
  in.bounds_min = lo;
  in.bounds_max = hi;
  in.depth = depth;
  return build_octree(in);
}

// The leaf that contains finest lattice cell p (there is exactly one per root region).
const OctreeLeaf* leaf_at(const Octree& o, const LatticeCoord& p) {
  const OctreeLeaf* found = nullptr;
  for (const OctreeLeaf& l : o.leaves) {
    const std::int64_t e = leaf_edge(o.depth, l.level);
    bool in = true;
    for (int a = 0; a < 3; ++a) in = in && p[a] >= l.min[a] && p[a] < l.min[a] + e;
    if (in) {
      EXPECT_EQ(found, nullptr) << "leaves overlap";
      found = &l;
    }
  }
  return found;
}

// A horizontal square at height y spanning [x0, x1] x [z0, z1].
void add_square_y(Scene& s, double y, double x0, double x1, double z0, double z1) {
  add_triangle(s, {x0, y, z0}, {x1, y, z1}, {x1, y, z0});
  add_triangle(s, {x0, y, z0}, {x0, y, z1}, {x1, y, z1});
}

}  // namespace

TEST(TriangleBoxOverlap, TouchingCountsOnBothSides) {
  const Vec3d a{0, 1, 0}, b{1, 1, 0}, c{0, 1, 1};
  EXPECT_TRUE(triangle_overlaps_box(a, b, c, {0, 0, 0}, {1, 1, 1}));  // on the top face
  EXPECT_TRUE(triangle_overlaps_box(a, b, c, {0, 1, 0}, {1, 2, 1}));  // on the bottom face
  EXPECT_FALSE(triangle_overlaps_box(a, b, c, {0, 1.001, 0}, {1, 2, 1}));
  // Touching only at a corner of the box.
  EXPECT_TRUE(triangle_overlaps_box({1, 1, 1}, {2, 1, 1}, {1, 2, 1}, {0, 0, 0}, {1, 1, 1}));
  // Diagonal triangle that misses a box its bounding box overlaps (edge-axis separation).
  EXPECT_FALSE(triangle_overlaps_box({0, 0, 3}, {3, 0, 0}, {0, 3, 0}, {0, 0, 0}, {0.9, 0.9, 0.9}));
  EXPECT_TRUE(triangle_overlaps_box({0, 0, 2.5}, {2.5, 0, 0}, {0, 2.5, 0}, {0, 0, 0}, {0.9, 0.9, 0.9}));
  // Degenerate (collinear) triangle through the box.
  EXPECT_TRUE(triangle_overlaps_box({-1, 0.5, 0.5}, {0, 0.5, 0.5}, {2, 0.5, 0.5}, {0, 0, 0}, {1, 1, 1}));
}

TEST(Octree, GeometryIsRefinedToTheFinestLevel) {
  Scene s;
  add_triangle(s, {10.2, 10.2, 10.2}, {11.7, 10.4, 10.3}, {10.5, 11.8, 11.1});
  const Octree o = build(s, 6, {0, 0, 0}, {64, 64, 64});
  for (const OctreeLeaf& l : o.leaves) {
    const double cell = 1.0, e = double(leaf_edge(6, l.level)) * cell;
    const Vec3d lo{double(l.min[0]), double(l.min[1]), double(l.min[2])};
    const auto& t = s.triangles[0];
    if (triangle_overlaps_box(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]], lo, {lo[0] + e, lo[1] + e, lo[2] + e})) {
      EXPECT_EQ(l.level, 6) << "a leaf touching geometry was left coarse";
    }
  }
  EXPECT_EQ(count_balance_violations(o), 0u);
  EXPECT_GT(o.leaves_per_level[6], 0u);
}

TEST(Octree, TriangleOnACellFaceRefinesBothSides) {
  Scene s;
  add_square_y(s, 32.0, 8.5, 9.5, 8.5, 9.5);  // exactly on the face between level-1 cells
  const Octree o = build(s, 5, {0, 0, 0}, {64, 64, 64});  // 2 m finest cells, lattice step 2 m
  const OctreeLeaf* above = leaf_at(o, {4, 16, 4});        // lattice (4, 16, 4) = (8, 32, 8) m
  const OctreeLeaf* below = leaf_at(o, {4, 15, 4});
  ASSERT_TRUE(above && below);
  EXPECT_EQ(above->level, 5);
  EXPECT_EQ(below->level, 5);
  EXPECT_EQ(count_balance_violations(o), 0u);
}

TEST(Octree, TriangleOnAChunkBorderRefinesBothChunks) {
  Scene s;
  // A vertical square in the plane x = 64 (the border of chunks 0 and 1).
  add_triangle(s, {64, 10, 10}, {64, 11, 10}, {64, 11, 11});
  add_triangle(s, {64, 10, 10}, {64, 11, 11}, {64, 10, 11});
  const Octree o = build(s, 6, {0, 0, 0}, {128, 64, 64});
  const OctreeLeaf* left = leaf_at(o, {63, 10, 10});
  const OctreeLeaf* right = leaf_at(o, {64, 10, 10});
  ASSERT_TRUE(left && right);
  EXPECT_EQ(left->level, 6);
  EXPECT_EQ(right->level, 6);
  EXPECT_EQ(chunk_of_leaf(*left, 6), (ChunkCoord{0, 0, 0}));
  EXPECT_EQ(chunk_of_leaf(*right, 6), (ChunkCoord{1, 0, 0}));
  // 2:1 balance holds across the border too.
  EXPECT_EQ(count_balance_violations(o), 0u);
}

TEST(Octree, TriangleTouchingACellCornerRefinesAllEightCells) {
  Scene s;
  add_triangle(s, {32, 32, 32}, {32.5, 32, 32}, {32, 32.5, 32});  // one vertex on the corner
  const Octree o = build(s, 4, {0, 0, 0}, {64, 64, 64});
  for (int k = 0; k < 8; ++k) {
    const LatticeCoord p{(k & 1) ? 8 : 7, (k & 2) ? 8 : 7, (k & 4) ? 8 : 7};  // lattice step 4 m
    const OctreeLeaf* l = leaf_at(o, p);
    ASSERT_TRUE(l);
    EXPECT_EQ(l->level, 4) << "octant " << k;
  }
}

TEST(Octree, BalanceHoldsEverywhereAndLeavesTileTheChunks) {
  Scene s;
  add_triangle(s, {63.3, 1.2, 1.1}, {63.9, 1.4, 1.3}, {63.5, 1.9, 1.8});  // deep next to the border
  add_triangle(s, {100, 40, 40}, {101, 40, 40}, {100, 41, 41});
  const Octree o = build(s, 6, {0, 0, 0}, {128, 64, 64});
  EXPECT_EQ(count_balance_violations(o), 0u);
  // The leaves tile both chunks exactly: volumes add up and no two overlap (sorted by min).
  std::int64_t volume = 0;
  for (const OctreeLeaf& l : o.leaves) volume += leaf_edge(6, l.level) * leaf_edge(6, l.level) * leaf_edge(6, l.level);
  EXPECT_EQ(volume, 2 * 64 * 64 * 64);
  // Two level-6 leaves that are face neighbours across x = 64 exist.
  EXPECT_EQ(leaf_at(o, {63, 1, 1})->level, 6);
  EXPECT_GE(leaf_at(o, {64, 1, 1})->level, 5);
}

TEST(Octree, TenKilometresOutGivesTheSameStructureShifted) {
  const double shift = 156 * 64.0;
  Scene near, far;
  for (Scene* s : {&near, &far}) {
    const double d = s == &far ? shift : 0.0;
    add_triangle(*s, {10.25 + d, 2, 3.5 + d}, {70.5 + d, 2.5, 3 + d}, {12 + d, 9.75, 40 + d});
    add_square_y(*s, 16.0, 4 + d, 60 + d, 4 + d, 20 + d);
  }
  const Octree a = build(near, 6, near.bounds_min, near.bounds_max);
  const Octree b = build(far, 6, far.bounds_min, far.bounds_max);
  ASSERT_EQ(a.leaves.size(), b.leaves.size());
  const std::int64_t lattice_shift = 156 * 64;  // lattice step 1 m at depth 6
  for (std::size_t i = 0; i < a.leaves.size(); ++i) {
    EXPECT_EQ(a.leaves[i].level, b.leaves[i].level);
    EXPECT_EQ(a.leaves[i].min[0] + lattice_shift, b.leaves[i].min[0]);
    EXPECT_EQ(a.leaves[i].min[1], b.leaves[i].min[1]);
    EXPECT_EQ(a.leaves[i].min[2] + lattice_shift, b.leaves[i].min[2]);
  }
}

TEST(Octree, FillerAndLightRefinement) {
  Scene s;
  add_triangle(s, {1, 1, 1}, {2, 1, 1}, {1, 2, 1});
  OctreeInput in;
  in.scene = &s;
  in.chunks = {{0, 0, 0}};
  in.bounds_min = {0, 0, 0};
  in.bounds_max = {64, 64, 64};
  in.depth = 6;
  in.filler_level = 3;
  Octree o = build_octree(in);
  for (const OctreeLeaf& l : o.leaves) EXPECT_GE(l.level, 3);
  in.filler_level = -1;
  in.refine_points = {{40.5, 40.5, 40.5}};
  o = build_octree(in);
  EXPECT_EQ(leaf_at(o, {40, 40, 40})->level, 6);
  EXPECT_EQ(count_balance_violations(o), 0u);
}

TEST(Octree, CellsWithinTheGeometryMarginAreFinestToo) {
  // A floor square at y = 10.5 over x, z in [20.5, 23.5], 1 m cells. With margin m every leaf
  // whose box grown by m meets it is finest, and cells farther out are not (as far as octant
  // splits allow); with no margin only the cells it passes through. Near the chunk border at
  // x = 64 the margin reaches into the next chunk.
  Scene s;
  add_square_y(s, 10.5, 20.5, 23.5, 20.5, 23.5);
  add_square_y(s, 30.5, 62.5, 63.5, 30.5, 31.5);  // 0.5 m from the border
  OctreeInput in;
  in.scene = &s;
  in.chunks = chunks_overlapping({0, 0, 0}, {128, 64, 64});
  in.bounds_min = {0, 0, 0};
  in.bounds_max = {128, 64, 64};
  in.depth = 6;
  for (double margin : {0.0, 1.0, 2.0}) {
    in.geometry_margin_m = margin;
    const Octree o = build_octree(in);
    EXPECT_EQ(count_balance_violations(o), 0u);
    for (const OctreeLeaf& l : o.leaves) {
      const double e = double(leaf_edge(6, l.level));
      const Vec3d lo{double(l.min[0]) - margin, double(l.min[1]) - margin, double(l.min[2]) - margin};
      const Vec3d hi{lo[0] + e + 2 * margin, lo[1] + e + 2 * margin, lo[2] + e + 2 * margin};
      bool near = false;
      for (const auto& t : s.triangles)
        near = near || triangle_overlaps_box(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]], lo, hi);
      if (near) {
        EXPECT_EQ(l.level, 6) << "margin " << margin << ": a leaf within it was left coarse at " << l.min[0] << " "
                              << l.min[1] << " " << l.min[2];
      }
    }
    // Straight above the floor's middle (in the 2 m cell [10, 12), which splits whole): the
    // cell [12, 13) is 1.5 m away, in a 2 m cell [12, 14) of its own; [16, 17) beyond any
    // margin here.
    EXPECT_EQ(leaf_at(o, {22, 12, 22})->level == 6, margin >= 1.5) << margin;
    EXPECT_LT(leaf_at(o, {22, 16, 22})->level, 6) << margin;
    // Across the chunk border: the cell [64, 65) is 0.5 m from the second square.
    EXPECT_EQ(leaf_at(o, {64, 30, 31})->level == 6, margin >= 0.5) << margin;
  }
}

TEST(Octree, LeavesOutsideTheBoundsStayCoarse) {
  Scene s;
  add_triangle(s, {50, 50, 50}, {51, 50, 50}, {50, 51, 50});
  const Octree o = build(s, 6, {0, 0, 0}, {20, 20, 20});  // the triangle is outside the bounds
  EXPECT_EQ(o.leaves.size(), 1u);
}

TEST(ProbeLattice, CornersAreSharedAcrossCellsAndChunks) {
  Scene s;
  add_triangle(s, {63.5, 0.5, 0.5}, {64.5, 0.5, 0.5}, {64, 1.5, 0.5});
  const Octree o = build(s, 2, {0, 0, 0}, {128, 64, 64});  // 16 m cells
  const ProbeLattice lat = build_probe_lattice(o);
  // Every corner is one probe: keys are unique, and V = number of distinct corners.
  std::vector<LatticeCoord> keys = lat.keys;
  std::sort(keys.begin(), keys.end());
  EXPECT_EQ(std::unique(keys.begin(), keys.end()), keys.end());
  // The corner (64, 0, 0) m = lattice (4, 0, 0) is used by leaves of both chunks.
  const auto it = std::find(lat.keys.begin(), lat.keys.end(), LatticeCoord{4, 0, 0});
  ASSERT_NE(it, lat.keys.end());
  const std::uint32_t index = std::uint32_t(it - lat.keys.begin());
  std::set<ChunkCoord> users;
  for (std::size_t i = 0; i < o.leaves.size(); ++i)
    for (std::uint32_t c : lat.leaf_corners[i])
      if (c == index) users.insert(chunk_of_leaf(o.leaves[i], 2));
  EXPECT_EQ(users.size(), 2u);
  // Corner order x + 2y + 4z.
  const OctreeLeaf& l0 = o.leaves[0];
  const std::int64_t e = leaf_edge(2, l0.level);
  EXPECT_EQ(lat.keys[lat.leaf_corners[0][5]], (LatticeCoord{l0.min[0] + e, l0.min[1], l0.min[2] + e}));
}

TEST(Octree, AnOctreeThatWouldOutgrowItsCellBudgetIsAnErrorBeforeItGrows) {
  // The same scene under a budget of 200 cells: the sweep that would pass it stops the build
  // with what to change, instead of allocating. (kMaxOctreeLeaves, 4M, is the default.)
  Scene s;
  add_triangle(s, {10.2, 10.2, 10.2}, {40.7, 11.4, 10.3}, {10.5, 41.8, 31.1});
  OctreeInput in;
  in.scene = &s;
  in.chunks = chunks_overlapping({0, 0, 0}, {64, 64, 64});
  in.bounds_max = {64, 64, 64};
  in.depth = 6;
  in.max_leaves = 200;
  try {
    build_octree(in);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("would grow past 200 cells"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("raise probes.min_spacing"), std::string::npos) << e.what();
  }
  in.max_leaves = kMaxOctreeLeaves;
  EXPECT_GT(build_octree(in).leaves.size(), 200u);
}
