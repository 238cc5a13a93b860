// Triangle quality: the closed values of known triangles, robustness where naive formulas
// fail (collinear and coincident points, needles with aspect 1e6, 10 km from the origin),
// and the classes.
#include "probeforge/bake/sliver_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace probeforge::bake;

TEST(SliverMetrics, KnownTriangles) {
  const double s3 = std::sqrt(3.0);
  const TriangleQuality eq = triangle_quality({0, 0, 0}, {2, 0, 0}, {1, s3, 0});
  EXPECT_EQ(eq.cls, SliverClass::fine);
  EXPECT_NEAR(eq.waste_factor, 1.0, 1e-12);
  EXPECT_NEAR(eq.radius_ratio, 1.0, 1e-12);
  EXPECT_NEAR(eq.edge_ratio, 1.0, 1e-12);
  EXPECT_NEAR(eq.min_angle_deg, 60.0, 1e-9);
  EXPECT_NEAR(eq.area_m2, s3, 1e-12);
  // Right isosceles, legs 1: area 1/2, W = sqrt(3) * 2 / 2, angles 45 and 90,
  // radius ratio R / 2r with R = sqrt(2) / 2, r = (2 - sqrt(2)) / 2.
  const TriangleQuality ri = triangle_quality({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_NEAR(ri.area_m2, 0.5, 1e-15);
  EXPECT_NEAR(ri.waste_factor, s3, 1e-12);
  EXPECT_NEAR(ri.min_angle_deg, 45.0, 1e-9);
  EXPECT_NEAR(ri.max_angle_deg, 90.0, 1e-9);
  EXPECT_NEAR(ri.radius_ratio, (std::sqrt(2.0) / 2) / (2 - std::sqrt(2.0)), 1e-12);
}

TEST(SliverMetrics, DegenerateTrianglesAreFiniteAndTheirOwnClass) {
  for (const auto& t : {std::array<Vec3d, 3>{{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}},   // collinear
                        std::array<Vec3d, 3>{{{0, 0, 0}, {0, 0, 0}, {1, 1, 1}}},   // repeated vertex
                        std::array<Vec3d, 3>{{{3, 3, 3}, {3, 3, 3}, {3, 3, 3}}}}) {  // a point
    const TriangleQuality q = triangle_quality(t[0], t[1], t[2]);
    EXPECT_EQ(q.cls, SliverClass::degenerate);
    for (double v : {q.area_m2, q.waste_factor, q.edge_ratio, q.radius_ratio, q.min_angle_deg, q.max_angle_deg})
      EXPECT_TRUE(std::isfinite(v));
    EXPECT_EQ(q.waste_factor, 0.0);
  }
}

TEST(SliverMetrics, NeedlesCapsAndFarFromTheOrigin) {
  // A needle of aspect 1e6: one edge a micrometre long.
  const TriangleQuality needle = triangle_quality({0, 0, 0}, {1, 0, 0}, {1, 1e-6, 0});
  EXPECT_EQ(needle.cls, SliverClass::needle);
  EXPECT_NEAR(needle.edge_ratio, 1e6, 1e-3);
  EXPECT_NEAR(needle.area_m2, 0.5e-6, 1e-15);
  EXPECT_NEAR(needle.waste_factor, std::sqrt(3.0) * (1 + 1e-12) / (4 * 0.5e-6), 1);
  // A cap: the apex 1 mm off the middle of a 2 m base.
  const TriangleQuality cap = triangle_quality({0, 0, 0}, {2, 0, 0}, {1, 1e-3, 0});
  EXPECT_EQ(cap.cls, SliverClass::cap);
  EXPECT_GT(cap.max_angle_deg, 179.0);
  EXPECT_NEAR(cap.area_m2, 1e-3, 1e-12);
  // The same triangles 10 km from the origin measure the same.
  const Vec3d o{10000.0, -10000.0, 10000.0};
  auto at = [&](const Vec3d& p) { return Vec3d{p[0] + o[0], p[1] + o[1], p[2] + o[2]}; };
  const TriangleQuality far_cap = triangle_quality(at({0, 0, 0}), at({2, 0, 0}), at({1, 1e-3, 0}));
  EXPECT_EQ(far_cap.cls, SliverClass::cap);
  EXPECT_NEAR(far_cap.area_m2 / cap.area_m2, 1.0, 1e-6);
  EXPECT_NEAR(far_cap.waste_factor / cap.waste_factor, 1.0, 1e-6);
  const TriangleQuality far_eq = triangle_quality(at({0, 0, 0}), at({2, 0, 0}), at({1, std::sqrt(3.0), 0}));
  EXPECT_NEAR(far_eq.waste_factor, 1.0, 1e-9);
  // Thresholds move the classes.
  SliverThresholds loose;
  loose.needle_edge_ratio = 1e7;
  EXPECT_EQ(triangle_quality({0, 0, 0}, {1, 0, 0}, {1, 1e-6, 0}, loose).cls, SliverClass::fine);
}

TEST(SliverMetrics, RuntimeCostFollowsTheLongestEdge) {
  // A 4 m needle takes its LOD from its 4 m edge, like a 4 m equilateral triangle: what the
  // tessellator would spend on it, for a sliver of nearly no area.
  const TriangleQuality needle = triangle_quality({0, 0, 0}, {4, 0, 0}, {4, 0.01, 0});
  const TriangleQuality eq = triangle_quality({0, 0, 0}, {4, 0, 0}, {2, 2 * std::sqrt(3.0), 0});
  EXPECT_EQ(needle.lod_at_ramp_in, eq.lod_at_ramp_in);
  EXPECT_EQ(needle.vertices_at_ramp_in, eq.vertices_at_ramp_in);
  EXPECT_GT(needle.lod_at_ramp_in, 0u);
  EXPECT_EQ(needle.vertices_at_max_lod, 8385u);  // LOD 7: (129^2 + 129) / 2
  EXPECT_EQ(needle.indices_at_max_lod, 49152u);
  EXPECT_GT(needle.waste_factor, 100 * eq.waste_factor);
}
