// Local-light shadows from a probe's own depths: a light inside the space the probe sees
// reaches every surface it sees, a light behind a wall reaches none of them, open sky hides
// nothing, and degenerate segments give an answer, not NaN.
#include "probeforge/runtime/depth_map_shadow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

using Dir = std::array<float, 3>;
using Point = std::array<double, 3>;

// A G-buffer whose texel t has the depth depth_of(direction of t's centre), no sky.
formats::ProbeGBuffer gbuffer_from(const std::function<float(const Dir&)>& depth_of) {
  formats::ProbeGBuffer g{};
  for (int t = 0; t < 256; ++t) {
    const Dir w = formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
    g.texel[t].depth_half = formats::float_to_half(depth_of(w));
  }
  return g;
}

Point hit_of(const Point& probe, const formats::ProbeGBuffer& g, int t) {
  const Dir w = formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
  const double d = formats::half_to_float(g.texel[t].depth_half);
  return {probe[0] + w[0] * d, probe[1] + w[1] * d, probe[2] + w[2] * d};
}

}  // namespace

TEST(DepthMapShadow, ALightInsideAClosedSphereReachesEverySurfaceTheProbeSees) {
  const Point probe{10, 20, -30};  // away from the origin: nothing may assume it
  const formats::ProbeGBuffer g = gbuffer_from([](const Dir&) { return 3.0f; });
  const ProbeDepthField f = make_depth_field(g, probe);
  for (const Point& light : {Point{11, 21, -30}, Point{10, 18.5, -31}, probe}) {
    int reached = 0;
    for (int t = 0; t < 256; ++t) reached += light_reaches(f, hit_of(probe, g, t), light);
    EXPECT_EQ(reached, 256) << light[0] << "," << light[1] << "," << light[2];
  }
}

TEST(DepthMapShadow, ALightOutsideAClosedSphereReachesNothingInside) {
  const Point probe{0, 0, 0};
  const formats::ProbeGBuffer g = gbuffer_from([](const Dir&) { return 3.0f; });
  const ProbeDepthField f = make_depth_field(g, probe);
  for (const Point& light : {Point{4, 0, 0}, Point{0, -3.5, 0}, Point{2.5, 2.5, 2.5}}) {
    int reached = 0;
    for (int t = 0; t < 256; ++t) reached += light_reaches(f, hit_of(probe, g, t), light);
    EXPECT_EQ(reached, 0) << light[0] << "," << light[1] << "," << light[2];
    EXPECT_TRUE(point_hidden(f, light));
  }
}

TEST(DepthMapShadow, AWallBetweenTheProbeAndALightShadowsTheProbesSide) {
  // A room of radius 6 around the probe, cut by a wall at x = 1: the probe sees the wall in
  // every direction that meets it. A light at x = 3 is behind the wall; one at x = -2 is not.
  const Point probe{0, 1, 0};
  const formats::ProbeGBuffer g = gbuffer_from([](const Dir& w) {
    const float to_wall = w[0] > 1e-3f ? 1.0f / w[0] : 1e9f;
    return std::fmin(6.0f, to_wall);
  });
  const ProbeDepthField f = make_depth_field(g, probe);
  int lit_behind = 0, lit_front = 0;
  for (int t = 0; t < 256; ++t) {
    const Point x = hit_of(probe, g, t);
    lit_behind += light_reaches(f, x, {3, 1, 0});
    // Every hit (the wall's face at x = 1, the room around the probe) sees a light at x = -2.
    lit_front += light_reaches(f, x, {-2, 1.5, 0.5});
  }
  EXPECT_EQ(lit_behind, 0);
  EXPECT_EQ(lit_front, 256);
}

TEST(DepthMapShadow, OpenSkyHidesNothing) {
  const Point probe{0, 0, 0};
  formats::ProbeGBuffer g = gbuffer_from([](const Dir&) { return 1.0f; });
  for (auto& t : g.texel) t.sky_visibility = 255;
  const ProbeDepthField f = make_depth_field(g, probe);
  EXPECT_FALSE(point_hidden(f, {100, 0, 0}));
  EXPECT_TRUE(light_reaches(f, hit_of(probe, g, 37), {0, 50, 0}));
}

TEST(DepthMapShadow, DegenerateSegmentsAndPointsAnswerWithoutNaN) {
  const Point probe{0, 0, 0};
  const formats::ProbeGBuffer g = gbuffer_from([](const Dir&) { return 2.0f; });
  const ProbeDepthField f = make_depth_field(g, probe);
  EXPECT_FALSE(point_hidden(f, probe));                        // the probe itself
  EXPECT_TRUE(light_reaches(f, {1, 0, 0}, {1, 0, 0}));         // a light on the hit
  EXPECT_TRUE(light_reaches(f, probe, probe));                 // everything at one point
  EXPECT_FALSE(point_hidden(f, {0, 1.999, 0}));                // on a pole, just inside
  EXPECT_TRUE(point_hidden(f, {0, -2.5, 0}));                  // the other pole, outside
  EXPECT_FALSE(point_hidden(f, {std::nan(""), 0, 0}));         // NaN in: not hidden, no crash
}
