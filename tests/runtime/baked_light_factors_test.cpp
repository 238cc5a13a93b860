// The relighter's use of baked light factors (FORMAT.md, "Local light factors"): a light the
// bake traced lights each texel by intensity x its factor, exactly and linearly in the
// intensity; a moved light, or one whose range or cone changed, falls back to the texel's
// mean hit point and the probe-depth test; a light with no factors lights nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/probe_relight.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

constexpr float kPiF = 3.14159265358979323846f;

// A probe at `center` inside a closed sphere of radius 2: every texel hits a white wall
// facing the probe.
formats::ProbeGBuffer closed_sphere() {
  formats::ProbeGBuffer g{};
  for (int t = 0; t < 256; ++t) {
    formats::GBufferTexel& tex = g.texel[t];
    const auto w = formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
    const auto oc = formats::octahedral_encode({-w[0], -w[1], -w[2]});
    tex.normal_oct[0] = std::uint8_t(std::lround((oc[0] * 0.5f + 0.5f) * 255.0f));
    tex.normal_oct[1] = std::uint8_t(std::lround((oc[1] * 0.5f + 0.5f) * 255.0f));
    tex.albedo_rgb565 = 0xFFFF;
    tex.sky_visibility = 0;
    tex.depth_half = formats::float_to_half(2.0f);
  }
  return g;
}

int count_lit(const std::vector<float>& radiance) {
  int lit = 0;
  for (int t = 0; t < 256; ++t) lit += radiance[std::size_t(t * 3)] > 0;
  return lit;
}

formats::BakedLocalLight baked_point(float x, float y, float z, float range) {
  formats::BakedLocalLight b{};
  b.position_m[0] = x, b.position_m[1] = y, b.position_m[2] = z;
  b.range_m = range;
  b.cos_inner = 1;
  return b;
}

}  // namespace

TEST(BakedLightFactors, ALightWhereTheBakeHadItIsLitByItsFactorsAlone) {
  const formats::ProbeGBuffer g = closed_sphere();
  LightSet lights;
  LocalLight lamp;
  lamp.position = {74.5, 20.25, 30};  // chunk (1, 0, 0); the probe sits at (74, 20, 30)
  lamp.intensity = {5, 4, 3};
  lights.locals.push_back(lamp);
  const std::vector<formats::BakedLocalLight> baked{baked_point(10.5f, 20.25f, 30.0f, 0)};
  formats::ProbeLightFactors f{};
  f.light = 0;
  f.scale = 0.25f;
  for (int t = 0; t < 256; t += 3) f.code[t] = std::uint8_t(t % 2 ? 255 : 128);  // every third texel
  const std::vector<formats::ProbeLightFactors> factors{f};
  const BakedLightFactors bf{baked, factors, {64, 0, 0}};

  std::vector<float> radiance;
  RelightStats stats;
  relight_probe(g, {74, 20, 30}, lights, {}, stats, &radiance, bf);
  EXPECT_EQ(stats.lights_by_factors, 1u);
  for (int t = 0; t < 256; ++t) {
    // White albedo, no sky: radiance = intensity x factor / pi, nothing where the code is 0.
    const float c = float(f.code[t]) / 255.0f;
    for (int k = 0; k < 3; ++k)
      EXPECT_FLOAT_EQ(radiance[std::size_t(t * 3 + k)], lamp.intensity[std::size_t(k)] * f.scale * c * c / kPiF) << t;
  }
  EXPECT_EQ(count_lit(radiance), 86);

  // Colour and intensity are free to change: the radiances scale exactly.
  LightSet brighter = lights;
  brighter.locals[0].intensity = {10, 8, 6};
  std::vector<float> doubled;
  RelightStats brighter_stats;
  relight_probe(g, {74, 20, 30}, brighter, {}, brighter_stats, &doubled, bf);
  EXPECT_EQ(brighter_stats.lights_by_factors, 1u);
  for (std::size_t i = 0; i < radiance.size(); ++i) EXPECT_EQ(doubled[i], 2 * radiance[i]) << i;

  // Without factors (the depth test, which in a closed sphere lets every texel see the lamp
  // inside it) every texel is lit: what a moved lamp gets.
  RelightStats depth_stats;
  relight_probe(g, {74, 20, 30}, lights, {}, depth_stats, &radiance);
  EXPECT_EQ(depth_stats.lights_by_factors, 0u);
  EXPECT_EQ(count_lit(radiance), 256);

  LightSet moved = lights;
  moved.locals[0].position[0] += 0.01;  // 1 cm: no longer the baked light
  RelightStats moved_stats;
  relight_probe(g, {74, 20, 30}, moved, {}, moved_stats, &radiance, bf);
  EXPECT_EQ(moved_stats.lights_by_factors, 0u);
  EXPECT_EQ(count_lit(radiance), 256);

  LightSet nudged = lights;
  nudged.locals[0].position[1] += 0.0004;  // within the 1 mm tolerance (float storage)
  RelightStats nudged_stats;
  relight_probe(g, {74, 20, 30}, nudged, {}, nudged_stats, &radiance, bf);
  EXPECT_EQ(nudged_stats.lights_by_factors, 1u);
  EXPECT_EQ(count_lit(radiance), 86);
}

TEST(BakedLightFactors, ANewRangeOrConeFallsBackAndALightWithoutFactorsLightsNothing) {
  const formats::ProbeGBuffer g = closed_sphere();
  LightSet lights;
  LocalLight lamp;
  lamp.position = {0.5, 0, 0};
  lamp.intensity = {5, 5, 5};
  lamp.range_m = 5;
  lights.locals.push_back(lamp);
  lights.locals.push_back(lamp);  // light 1: the bake found it reaches no texel
  lights.locals[1].position = {-0.5, 0, 0};
  LocalLight spot = lamp;  // light 2: a spot shining down
  spot.position = {0, 0.5, 0};
  spot.spot = true;
  spot.direction = {0, -1, 0};
  spot.cos_inner = 0.9f;
  spot.cos_outer = 0.5f;
  lights.locals.push_back(spot);
  std::vector<formats::BakedLocalLight> baked{baked_point(0.5f, 0, 0, 5), baked_point(-0.5f, 0, 0, 5),
                                              baked_point(0, 0.5f, 0, 5)};
  baked[2].spot = 1;
  baked[2].direction[1] = -1;
  baked[2].cos_inner = 0.9f;
  baked[2].cos_outer = 0.5f;
  formats::ProbeLightFactors f0{}, f2{};
  f0.light = 0;
  f0.scale = 1;
  f0.code[0] = 255;  // texel 0 only
  f2.light = 2;
  f2.scale = 1;
  f2.code[1] = 255;  // texel 1 only
  const std::vector<formats::ProbeLightFactors> factors{f0, f2};
  const BakedLightFactors bf{baked, factors, {0, 0, 0}};

  std::vector<float> radiance;
  RelightStats stats;
  relight_probe(g, {0, 0, 0}, lights, {}, stats, &radiance, bf);
  EXPECT_EQ(stats.lights_by_factors, 3u);
  EXPECT_EQ(count_lit(radiance), 2);
  EXPECT_GT(radiance[0], 0);
  EXPECT_GT(radiance[3], 0);

  LightSet changed = lights;
  changed.locals[0].range_m = 4;       // the window changed: every hit's factor would
  changed.locals[1].range_m = 0;       // infinite now
  changed.locals[2].cos_outer = 0.4f;  // a wider cone
  RelightStats changed_stats;
  relight_probe(g, {0, 0, 0}, changed, {}, changed_stats, &radiance, bf);
  EXPECT_EQ(changed_stats.lights_by_factors, 0u);
  EXPECT_GT(count_lit(radiance), 100);  // lit at their mean hit points, unshadowed in the sphere

  LightSet turned = lights;
  turned.locals[2].direction = {0, 0, -1};  // the spot turned
  RelightStats turned_stats;
  relight_probe(g, {0, 0, 0}, turned, {}, turned_stats, &radiance, bf);
  EXPECT_EQ(turned_stats.lights_by_factors, 2u);
}
