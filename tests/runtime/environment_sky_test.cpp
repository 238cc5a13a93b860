// Equirectangular skies: the documented direction mapping, texel means that keep the map's
// exact integral, a constant map that relights exactly like a constant sky, a hemisphere
// sky against its closed form, and bad pixels refused.
#include "probeforge/runtime/environment_sky.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"
#include "probeforge/runtime/probe_relight.h"
#include "probeforge/runtime/spherical_harmonics.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

constexpr double kPiD = 3.14159265358979323846;

EnvironmentMap map_of(int w, int h, const std::function<std::array<float, 3>(int i, int j)>& px) {
  std::vector<float> rgb(std::size_t(w * h) * 3);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const auto c = px(i, j);
      for (int k = 0; k < 3; ++k) rgb[std::size_t((j * w + i) * 3 + k)] = c[std::size_t(k)];
    }
  EnvironmentMap m;
  EXPECT_TRUE(make_environment_map(w, h, std::move(rgb), m));
  return m;
}

// A G-buffer that sees open sky in every texel.
formats::ProbeGBuffer open_sky() {
  formats::ProbeGBuffer g{};
  for (auto& t : g.texel) {
    t.sky_visibility = 255;
    t.depth_half = 0x7BFF;  // 65504: no hit
  }
  return g;
}

Sh9Rgb relight_with(const SkyLight& sky) {
  LightSet lights;
  lights.sky = sky;
  RelightStats stats;
  return relight_probe(open_sky(), {0, 0, 0}, lights, {}, stats);
}

}  // namespace

TEST(EnvironmentSky, DirectionsLandWhereTheHeaderSays) {
  // 8 x 4 map, pixel value = its column + 10 * its row: the documented centres come back.
  const EnvironmentMap m = map_of(8, 4, [](int i, int j) { return std::array<float, 3>{float(i + 10 * j), 0, 0}; });
  auto at = [&](double u, double v) {
    const double phi = u * 2 * kPiD - kPiD, theta = v * kPiD;
    return environment_radiance(m, {float(std::sin(theta) * std::sin(phi)), float(std::cos(theta)),
                                    float(-std::sin(theta) * std::cos(phi))})[0];
  };
  EXPECT_NEAR(at(4.5 / 8, 1.5 / 4), 4 + 10, 1e-4);  // pixel (4, 1)
  EXPECT_NEAR(at(6.5 / 8, 2.5 / 4), 6 + 20, 1e-4);  // pixel (6, 2)
  // -Z is the centre column (u = 0.5: between pixels 3 and 4), +X three quarters across.
  EXPECT_NEAR(environment_radiance(m, {0, 0, -1})[0], 0.5 * (3 + 4) + 0.5 * (10 + 20), 1e-4);
  EXPECT_NEAR(environment_radiance(m, {1, 0, 0})[0], 0.5 * (5 + 6) + 15, 1e-4);
  // The poles read the first and last rows, and wrapping in u joins column 7 to column 0.
  EXPECT_NEAR(at(0.5 / 8, 0.01), 0.0, 1e-3);
  EXPECT_NEAR(at(0.0, 1.5 / 4), 0.5 * (7 + 0) + 10, 1e-4);
  EXPECT_TRUE(std::isfinite(environment_radiance(m, {0, 1, 0})[0]));
  EXPECT_TRUE(std::isfinite(environment_radiance(m, {0, -1, 0})[0]));
}

TEST(EnvironmentSky, TexelMeansKeepTheMapsIntegral) {
  // Sum over texels of mean x exact texel solid angle equals the map's own integral, sum of
  // pixel value x pixel solid angle, whatever the map's size.
  for (const std::array<int, 2> size : {std::array<int, 2>{6, 3}, {64, 32}, {1000, 500}}) {
    const int w = size[0], h = size[1];
    auto value = [&](int i, int j) { return float(1 + (i * 7 + j * 13) % 11) * (j < h / 2 ? 3.0f : 1.0f); };
    const EnvironmentMap m = map_of(w, h, [&](int i, int j) { return std::array<float, 3>{value(i, j), 0, 0}; });
    double expect = 0;
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < w; ++i)
        expect += value(i, j) * (2 * kPiD / w) * (std::cos(kPiD * j / h) - std::cos(kPiD * (j + 1) / h));
    const OctahedralProjection& proj = octahedral_projection(16);
    double got = 0;
    for (int t = 0; t < 256; ++t) got += double(m.texel_mean[std::size_t(t)][0]) * proj.solid_angle[std::size_t(t)];
    EXPECT_NEAR(got / expect, 1.0, 2e-3) << w << " x " << h;
  }
}

TEST(EnvironmentSky, AConstantMapRelightsLikeAConstantSky) {
  SkyLight constant;
  constant.kind = SkyLight::Kind::constant;
  constant.zenith = {0.3f, 0.6f, 1.2f};
  SkyLight env;
  env.kind = SkyLight::Kind::environment;
  env.environment = std::make_shared<const EnvironmentMap>(
      map_of(37, 19, [](int, int) { return std::array<float, 3>{0.3f, 0.6f, 1.2f}; }));
  const Sh9Rgb a = relight_with(constant), b = relight_with(env);
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(b.c[std::size_t(i)][std::size_t(k)], a.c[std::size_t(i)][std::size_t(k)], 1e-5 + 1e-5 * std::fabs(a.c[0][std::size_t(k)]));
  const auto e = sh_irradiance(b, {0.48f, 0.6f, 0.64f});
  EXPECT_NEAR(e[2], kPiD * 1.2, 1e-4 * kPiD * 1.2);
}

TEST(EnvironmentSky, UpperHemisphereSkyMatchesItsClosedForm) {
  // L above the horizon, 0 below: E(n) = pi L (1 + n.y) / 2, exactly bands 0 and 1.
  const float L = 2.0f;
  SkyLight env;
  env.kind = SkyLight::Kind::environment;
  env.environment = std::make_shared<const EnvironmentMap>(
      map_of(256, 128, [&](int, int j) { return std::array<float, 3>{j < 64 ? L : 0.0f, 0, 0}; }));
  const Sh9Rgb sh = relight_with(env);
  for (const std::array<float, 3>& n : {std::array<float, 3>{0, 1, 0}, {1, 0, 0}, {0, -1, 0}, {0.6f, 0.8f, 0}}) {
    const double expect = kPiD * L * (1 + n[1]) / 2;
    EXPECT_NEAR(sh_irradiance(sh, n)[0], expect, 0.0075 * kPiD * L) << n[0] << "," << n[1];
  }
}

TEST(EnvironmentSky, BadPixelsAndSizesAreRefused) {
  EnvironmentMap m;
  EXPECT_FALSE(make_environment_map(2, 1, {1, 1, 1, 1, 1}, m));  // one value short
  EXPECT_FALSE(make_environment_map(0, 1, {}, m));
  EXPECT_FALSE(make_environment_map(1, 1, {1, -1, 1}, m));
  EXPECT_FALSE(make_environment_map(1, 1, {1, std::numeric_limits<float>::quiet_NaN(), 1}, m));
  EXPECT_FALSE(make_environment_map(1, 1, {1, std::numeric_limits<float>::infinity(), 1}, m));
  EXPECT_TRUE(make_environment_map(1, 1, {1, 2, 3}, m));  // a single pixel is a constant sky
  EXPECT_NEAR(environment_radiance(m, {0.3f, -0.9f, 0.1f})[2], 3.0f, 1e-6);
  for (const auto& t : m.texel_mean) EXPECT_FLOAT_EQ(t[1], 2.0f);
}
