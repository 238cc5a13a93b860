// Analytic checks of the SH lighting math: exact texel solid angles, uniform and
// half-occluded skies, a single bright texel, a lone directional light, de-ringing and
// linearity. Each closed form is written out next to its test.
#include "probeforge/runtime/spherical_harmonics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

using namespace probeforge::runtime;
using probeforge::formats::octahedral_decode;

namespace {

constexpr double kPiD = 3.14159265358979323846;

std::array<float, 3> random_direction(std::mt19937& rng) {
  std::normal_distribution<float> g;
  for (;;) {
    std::array<float, 3> d{g(rng), g(rng), g(rng)};
    const float l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (l > 1e-3f) return {d[0] / l, d[1] / l, d[2] / l};
  }
}

// The L2-truncated irradiance of a delta source of irradiance 1 at angle acos(c):
// sum_l A_l (2l + 1) / (4 pi) P_l(c) = 1/4 + c/2 + 5/32 (3c^2 - 1).
double truncated_delta(double c) { return 0.25 + 0.5 * c + 5.0 / 32.0 * (3 * c * c - 1); }

}  // namespace

TEST(OctahedralProjection, TexelSolidAnglesSumToFourPi) {
  for (int side : {2, 16, 24, 32}) {
    const OctahedralProjection& t = octahedral_projection(side);
    double sum = 0;
    for (double w : t.solid_angle) sum += w;
    EXPECT_NEAR(sum, 4 * kPiD, 1e-6) << side;
  }
}

TEST(OctahedralProjection, TexelSolidAnglesMatchNumericalIntegration) {
  // d omega = du dv / |p|^3 for the octahedron point p(u, v) (the Jacobian of a central
  // projection of the plane |x| + |y| + |z| = 1, whose normal has length sqrt(3) ... the
  // cross product of p's partial derivatives is (+-1, +-1, +-1) and p . that = +-1).
  const int side = 16, sub = 200;
  const OctahedralProjection& t = octahedral_projection(side);
  for (int texel : {0, 7, 8, 17, 100, 119, 136, 255}) {
    const int i = texel % side, j = texel / side;
    double sum = 0;
    for (int b = 0; b < sub; ++b)
      for (int a = 0; a < sub; ++a) {
        const double u = -1 + 2.0 * (i + (a + 0.5) / sub) / side, v = -1 + 2.0 * (j + (b + 0.5) / sub) / side;
        double x = u, z = v, y = 1 - std::fabs(u) - std::fabs(v);
        if (y < 0) {
          x = (1 - std::fabs(v)) * (u >= 0 ? 1 : -1);
          z = (1 - std::fabs(u)) * (v >= 0 ? 1 : -1);
        }
        sum += std::pow(x * x + y * y + z * z, -1.5) * (2.0 / side / sub) * (2.0 / side / sub);
      }
    EXPECT_NEAR(t.solid_angle[std::size_t(texel)], sum, 2e-5 * sum) << "texel " << texel;
  }
}

TEST(OctahedralProjection, TexelsAreNotEqualArea) {
  const OctahedralProjection& t = octahedral_projection(16);
  const auto [lo, hi] = std::minmax_element(t.solid_angle.begin(), t.solid_angle.end());
  EXPECT_GT(*hi / *lo, 1.5);  // 4 pi / N^2 weighting would be wrong by this much
}

TEST(ShLighting, UniformSkyGivesPiLForEveryNormal) {
  const OctahedralProjection& t = octahedral_projection(16);
  const float L[3] = {0.5f, 1.0f, 2.0f};
  std::vector<float> radiance(256 * 3);
  for (int i = 0; i < 256; ++i)
    for (int k = 0; k < 3; ++k) radiance[std::size_t(i * 3 + k)] = L[k];
  const Sh9Rgb sh = project_texels(t, radiance.data());
  std::mt19937 rng(3);
  for (int n = 0; n < 2000; ++n) {
    const auto normal = random_direction(rng);
    const auto e = sh_irradiance(sh, normal);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], kPiD * L[k], 1e-4 * kPiD * L[k]);
  }
}

namespace {

// Max |E_sh - pi L (1 + cos theta) / 2| / (pi L) for a sky above the horizon, ground below,
// with each texel's radiance the sky fraction of its exact solid angle (what a G-buffer
// texel's sky visibility holds).
double half_sky_error(int side) {
  const int sub = 32;
  const OctahedralProjection& t = octahedral_projection(side);
  std::vector<float> radiance(std::size_t(side * side) * 3, 0.0f);
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      double up = 0, all = 0;
      for (int b = 0; b < sub; ++b)
        for (int a = 0; a < sub; ++a) {
          const double u0 = -1 + 2.0 * (i + double(a) / sub) / side, v0 = -1 + 2.0 * (j + double(b) / sub) / side;
          const double w = octahedral_rect_solid_angle(u0, u0 + 2.0 / side / sub, v0, v0 + 2.0 / side / sub);
          const double uc = u0 + 1.0 / side / sub, vc = v0 + 1.0 / side / sub;
          all += w;
          if (std::fabs(uc) + std::fabs(vc) < 1) up += w;
        }
      for (int k = 0; k < 3; ++k) radiance[std::size_t((j * side + i) * 3 + k)] = float(up / all);
    }
  const Sh9Rgb sh = project_texels(t, radiance.data());
  double worst = 0;
  for (int deg = 0; deg <= 180; deg += 5) {
    const double th = deg * kPiD / 180;
    for (double phi : {0.0, 0.7, 2.1}) {
      const std::array<float, 3> n{float(std::sin(th) * std::cos(phi)), float(std::cos(th)),
                                   float(std::sin(th) * std::sin(phi))};
      worst = std::max(worst, std::fabs(sh_irradiance(sh, n)[0] - kPiD * (1 + std::cos(th)) / 2) / kPiD);
    }
  }
  return worst;
}

}  // namespace

TEST(ShLighting, SkyHalfOccludedByAnInfinitePlane) {
  // E = pi L (1 + cos theta) / 2 is exactly bands 0 and 1, so L2 truncation costs nothing;
  // what remains is the horizon cutting texels of the 16 x 16 map: measured 0.57% of pi L,
  // and it shrinks as the map gets finer.
  const double e16 = half_sky_error(16), e32 = half_sky_error(32);
  EXPECT_LT(e16, 0.0075);
  EXPECT_LT(e32, 0.6 * e16);
}

TEST(ShLighting, SingleBrightTexel) {
  // One texel of radiance 1e4 (a lamp seen through a pinhole) and nothing else: close to a
  // delta of irradiance 1e4 * Omega, which L2 reproduces as the truncated series above.
  const int side = 16, hot = 5 * side + 11;
  const OctahedralProjection& t = octahedral_projection(side);
  std::vector<float> radiance(std::size_t(side * side) * 3, 0.0f);
  const float L = 1e4f;
  for (int k = 0; k < 3; ++k) radiance[std::size_t(hot * 3 + k)] = L;
  const Sh9Rgb sh = project_texels(t, radiance.data());
  const double e_total = L * t.solid_angle[hot];
  // The texel as 64 x 64 pieces of exact solid angle, for the references.
  std::vector<std::pair<std::array<double, 3>, double>> pieces;
  const int sub = 64;
  for (int b = 0; b < sub; ++b)
    for (int a = 0; a < sub; ++a) {
      const double u0 = -1 + 2.0 * (11 + double(a) / sub) / side, v0 = -1 + 2.0 * (5 + double(b) / sub) / side;
      const double w = octahedral_rect_solid_angle(u0, u0 + 2.0 / side / sub, v0, v0 + 2.0 / side / sub);
      const auto d = octahedral_decode({float(u0 + 1.0 / side / sub), float(v0 + 1.0 / side / sub)});
      pieces.push_back({{d[0], d[1], d[2]}, w});
    }
  std::mt19937 rng(5);
  for (int n = 0; n < 500; ++n) {
    const auto normal = random_direction(rng);
    double l2 = 0, truth = 0;
    for (const auto& [d, w] : pieces) {
      const double c = normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2];
      l2 += L * w * truncated_delta(c);
      truth += L * w * std::max(0.0, c);
    }
    const double e = sh_irradiance_unclamped(sh, normal)[0];
    ASSERT_TRUE(std::isfinite(e));
    EXPECT_NEAR(e, l2, 1e-3 * e_total);                      // the L2 closed form over the texel
    EXPECT_NEAR(e, truth, 0.09375 * e_total + 1e-3 * e_total);  // the truth, within truncation
  }
}

TEST(ShLighting, LoneDirectionalLightAndTheDocumentedTruncationError) {
  Sh9Rgb sh;
  const std::array<float, 3> d{0.48f, 0.6f, 0.64f};  // unit
  sh_add_directional(sh, d, {3.0f, 3.0f, 3.0f});
  double worst = 0, worst_c = 0;
  for (int k = 0; k <= 2000; ++k) {
    const double c = -1 + 2.0 * k / 2000;
    // A normal at angle acos(c) from d.
    const double s = std::sqrt(std::max(0.0, 1 - c * c));
    const std::array<double, 3> perp{0.8, 0.0, -0.6};  // unit, orthogonal to d
    const std::array<float, 3> n{float(c * d[0] + s * perp[0]), float(c * d[1] + s * perp[1]), float(c * d[2] + s * perp[2])};
    const double e = sh_irradiance_unclamped(sh, n)[0];
    EXPECT_NEAR(e, 3.0 * truncated_delta(c), 1e-5 * 3.0);
    const double err = std::fabs(e - 3.0 * std::max(0.0, c));
    if (err > worst) worst = err, worst_c = c;
  }
  EXPECT_NEAR(worst, 0.09375 * 3.0, 1e-3);  // the header's bound, reached near c = 0
  EXPECT_NEAR(worst_c, 0.0, 0.01);
}

TEST(ShLighting, DeringingRemovesNegativeLobes) {
  Sh9Rgb sh;
  sh_add_directional(sh, {0.0f, 1.0f, 0.0f}, {1.0f, 2.0f, 4.0f});
  std::mt19937 rng(9);
  float before = 1e9f;
  for (int n = 0; n < 20000; ++n) before = std::fmin(before, sh_irradiance_unclamped(sh, random_direction(rng))[0]);
  EXPECT_LT(before, -0.03f);  // a delta rings: min of 1/4 + c/2 + 5/32 (3c^2 - 1) is -0.0396
  const float t = sh_dering(sh);
  EXPECT_GT(t, 0.0f);
  EXPECT_LT(t, 1.0f);
  for (int n = 0; n < 20000; ++n) {
    const auto dir = random_direction(rng);
    const auto e = sh_irradiance_unclamped(sh, dir);
    for (int k = 0; k < 3; ++k) EXPECT_GE(e[k], -1e-3f * float(1 << k));
    for (float v : sh_irradiance(sh, dir)) EXPECT_GE(v, 0.0f);
  }
  // The light still comes from above: de-ringing keeps the dominant direction.
  EXPECT_GT(sh_irradiance(sh, {0, 1, 0})[0], sh_irradiance(sh, {0, -1, 0})[0] * 3);
  // Smooth light needs no windowing at all.
  Sh9Rgb sky;
  sh_add_directional(sky, {0, 1, 0}, {1, 1, 1});
  for (auto& c : sky.c) c = {c[0] * 0.1f, c[1] * 0.1f, c[2] * 0.1f};
  sky.c[0] = {1, 1, 1};
  EXPECT_EQ(sh_dering(sky), 0.0f);
}

// The window is the smallest step that clears the grid, checked against a plain evaluation
// at each of the 32 x 32 grid's directions (the library works from a table of the basis).
TEST(ShLighting, DeringingPicksTheSmallestWindowThatClearsTheGrid) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  // Lowest irradiance of channel k over the grid with bands 1 and 2 scaled by s1 and s1^2.
  auto lowest_on_grid = [](const Sh9Rgb& sh, int k, float s1) {
    double lowest = 1e30;
    for (int j = 0; j < 32; ++j)
      for (int i = 0; i < 32; ++i) {
        const auto d = probeforge::formats::octahedral_decode(
            probeforge::formats::octahedral_coord(float(i) + 0.5f, float(j) + 0.5f, 32));
        float y[kShCoefficients];
        sh_basis(d, y);
        double e = 0;
        for (int c = 0; c < kShCoefficients; ++c) {
          const int band = kShBandOf[c];
          e += double(kShBandKernel[band]) * sh.c[c][k] * y[c] * (band == 0 ? 1.0 : band == 1 ? s1 : double(s1) * s1);
        }
        lowest = std::min(lowest, e);
      }
    return lowest;
  };
  int ringing = 0;
  for (int n = 0; n < 200; ++n) {
    Sh9Rgb sh;
    for (int l = 0; l <= n % 3; ++l) sh_add_directional(sh, random_direction(rng), {unit(rng), unit(rng), unit(rng)});
    for (int k = 0; k < 3; ++k) sh.c[0][k] += 0.05f * float(n % 4) * unit(rng);
    const Sh9Rgb before = sh;
    const float t = sh_dering(sh);
    for (int k = 0; k < 3; ++k) {
      // Channel k's own step, from what it did to band 1.
      float tk = 0;
      for (int step = 0; step <= 16; ++step) {
        const float s1 = 1.0f - float(step) / 16.0f;
        if (sh.c[1][k] == before.c[1][k] * s1 && sh.c[2][k] == before.c[2][k] * s1 &&
            sh.c[3][k] == before.c[3][k] * s1) {
          tk = float(step) / 16.0f;
          break;
        }
      }
      EXPECT_LE(tk, t);
      EXPECT_GE(lowest_on_grid(before, k, 1.0f - tk), -1e-6) << "sample " << n << " channel " << k;
      if (tk > 0) {
        ++ringing;
        EXPECT_LT(lowest_on_grid(before, k, 1.0f - (tk - 1.0f / 16.0f)), 1e-6) << "sample " << n << " channel " << k;
      }
    }
  }
  EXPECT_GT(ringing, 100);  // most of these rang: the test saw the window at work
}

TEST(ShLighting, DoublingTheLightDoublesEveryCoefficientExactly) {
  const OctahedralProjection& t = octahedral_projection(16);
  std::vector<float> a(256 * 3), b(256 * 3);
  std::mt19937 rng(11);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = std::uniform_real_distribution<float>(0, 10)(rng);
    b[i] = 2 * a[i];
  }
  const Sh9Rgb sa = project_texels(t, a.data()), sb = project_texels(t, b.data());
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(sb.c[std::size_t(i)][std::size_t(k)], 2 * sa.c[std::size_t(i)][std::size_t(k)]);
}

TEST(ShLighting, DominantLightOfALoneDirectionalLightIsItself) {
  Sh9Rgb sh;
  const std::array<float, 3> d{-0.36f, 0.48f, 0.8f};  // unit
  sh_add_directional(sh, d, {2.0f, 1.0f, 0.5f});
  std::array<float, 3> dir, rgb;
  sh_dominant_light(sh, dir, rgb);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(dir[std::size_t(k)], d[std::size_t(k)], 1e-5f);
  EXPECT_NEAR(rgb[0], 2.0f, 1e-5f);
  EXPECT_NEAR(rgb[1], 1.0f, 1e-5f);
  EXPECT_NEAR(rgb[2], 0.5f, 1e-5f);
  // A uniform sky has no direction: +Y by convention, finite colour.
  Sh9Rgb sky;
  sky.c[0] = {1, 1, 1};
  sh_dominant_light(sky, dir, rgb);
  EXPECT_EQ(dir, (std::array<float, 3>{0, 1, 0}));
  for (float v : rgb) EXPECT_TRUE(std::isfinite(v));
}

// Band 4 (PROBE_SH_BAND4). Quadrature for the checks below, independent of the octahedral
// tables: a Fibonacci sphere of N points, each of weight 4 pi / N.
namespace {

template <typename F>
void for_each_fibonacci_point(int n, F f) {
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, phi = i * 2.399963229728653, s = std::sqrt(1 - z * z);
    f(std::array<float, 3>{float(s * std::cos(phi)), float(s * std::sin(phi)), float(z)}, 4 * kPiD / n);
  }
}

// The delta source's irradiance with band 4: the L2 series plus A_4 (9 / 4 pi) P_4(c).
double band4_delta(double c) {
  return truncated_delta(c) - 3.0 / 256.0 * (35 * c * c * c * c - 30 * c * c + 3);
}

}  // namespace

TEST(ShBand4, BasisIsOrthonormalAndOrthogonalToTheL2Bands) {
  double gram[kShBand4Coefficients][kShBand4Coefficients + kShCoefficients] = {};
  for_each_fibonacci_point(400000, [&](const std::array<float, 3>& d, double w) {
    float y4[kShBand4Coefficients], y2[kShCoefficients];
    sh_band4_basis(d, y4);
    sh_basis(d, y2);
    for (int i = 0; i < kShBand4Coefficients; ++i) {
      for (int j = 0; j < kShBand4Coefficients; ++j) gram[i][j] += w * y4[i] * y4[j];
      for (int j = 0; j < kShCoefficients; ++j) gram[i][kShBand4Coefficients + j] += w * y4[i] * y2[j];
    }
  });
  for (int i = 0; i < kShBand4Coefficients; ++i) {
    for (int j = 0; j < kShBand4Coefficients; ++j) EXPECT_NEAR(gram[i][j], i == j ? 1.0 : 0.0, 1e-4) << i << ", " << j;
    for (int j = 0; j < kShCoefficients; ++j)
      EXPECT_NEAR(gram[i][kShBand4Coefficients + j], 0.0, 1e-4) << i << ", L2 " << j;
  }
}

TEST(ShBand4, ClampedCosineTakesBandFourToMinusPiOver24) {
  // Radiance Y_4m gives irradiance A_4 Y_4m(n) for every normal (Funk-Hecke), A_4 = -pi/24.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const std::array<float, 3> n = random_direction(rng);
    float yn[kShBand4Coefficients];
    sh_band4_basis(n, yn);
    double e[kShBand4Coefficients] = {};
    for_each_fibonacci_point(400000, [&](const std::array<float, 3>& d, double w) {
      const double c = double(n[0]) * d[0] + double(n[1]) * d[1] + double(n[2]) * d[2];
      if (c <= 0) return;
      float y[kShBand4Coefficients];
      sh_band4_basis(d, y);
      for (int m = 0; m < kShBand4Coefficients; ++m) e[m] += w * c * y[m];
    });
    for (int m = 0; m < kShBand4Coefficients; ++m) EXPECT_NEAR(e[m], -kPiD / 24 * yn[m], 2e-4) << m;
  }
}

TEST(ShBand4, LoneDirectionalLightReadsTheDocumentedTruncation) {
  Sh9Rgb sh;
  const std::array<float, 3> d{0.48f, 0.6f, 0.64f};
  sh_add_directional(sh, d, {3.0f, 3.0f, 3.0f});
  float band4[kShBand4Coefficients];
  sh_band4_basis(d, band4);
  for (float& b : band4) b *= 3.0f;
  double worst_high = 0, worst_low = 0, worst_high_c = 0, worst_low_c = 0;
  for (int k = 0; k <= 2000; ++k) {
    const double c = -1 + 2.0 * k / 2000, s = std::sqrt(std::max(0.0, 1 - c * c));
    const std::array<double, 3> perp{0.8, 0.0, -0.6};
    const std::array<float, 3> n{float(c * d[0] + s * perp[0]), float(c * d[1] + s * perp[1]),
                                 float(c * d[2] + s * perp[2])};
    const double e = sh_irradiance_band4(sh, band4, n)[0];
    EXPECT_NEAR(e, std::max(0.0, 3.0 * band4_delta(c)), 2e-5 * 3.0) << c;  // clamped at zero
    const double err = 3.0 * band4_delta(c) - 3.0 * std::max(0.0, c);
    if (err > worst_high) worst_high = err, worst_high_c = c;
    if (err < worst_low) worst_low = err, worst_low_c = c;
  }
  // The header's bounds: 0.0586 E too high at c = 0 (L2: 0.0938), 0.0313 E too low at c = -1.
  EXPECT_NEAR(worst_high, 0.05859375 * 3.0, 1e-4);
  EXPECT_NEAR(worst_high_c, 0.0, 0.01);
  EXPECT_NEAR(worst_low, -0.03125 * 3.0, 1e-4);
  EXPECT_NEAR(worst_low_c, -1.0, 0.01);
}

TEST(ShBand4, ProjectingTexelsRecoversABandFourRadiance) {
  // Radiance 1 + Y_4m at every texel's centre: band 4 is that coefficient alone (to the
  // map's discretization), and a constant radiance has no band 4 at all (the projection
  // gives the midpoint rule's residual back).
  const OctahedralProjection& t = octahedral_projection(16);
  for (int m = 0; m < kShBand4Coefficients; ++m) {
    std::vector<float> radiance(256 * 3);
    for (int texel = 0; texel < 256; ++texel) {
      const auto d = octahedral_decode(
          probeforge::formats::octahedral_coord(float(texel % 16) + 0.5f, float(texel / 16) + 0.5f, 16));
      float y[kShBand4Coefficients];
      sh_band4_basis(d, y);
      for (int k = 0; k < 3; ++k) radiance[std::size_t(texel * 3 + k)] = 1.0f + y[m];
    }
    float band4[kShBand4Coefficients];
    project_texels_band4(t, radiance.data(), band4);
    // Texels hold one value each: at 16 x 16 that keeps 94 - 97% of a band-4 function (the
    // G-buffer's resolution, not the projection: the same texels' exact integrals are
    // used) and leaks under 2% into the other coefficients.
    for (int j = 0; j < kShBand4Coefficients; ++j)
      if (j == m) {
        EXPECT_GT(band4[j], 0.93) << m;
        EXPECT_LE(band4[j], 1.0) << m;
      } else {
        EXPECT_NEAR(band4[j], 0.0, 0.02) << m << ", " << j;
      }
    std::fill(radiance.begin(), radiance.end(), 2.0f);
    project_texels_band4(t, radiance.data(), band4);
    for (int j = 0; j < kShBand4Coefficients; ++j) EXPECT_NEAR(band4[j], 0.0, 1e-5) << j;
  }
}

TEST(ShBand4, WindowKeepsLuminanceNonNegativeScalesOnlyWhenItMustAndDoublesExactly) {
  // Probes of 1 - 3 directional lights over ambient, de-rung as the bake does, with their
  // band 4: after the window, the luminance irradiance is non-negative over a grid of
  // normals finer than the window's; the window is 1 where the full band already is; and
  // doubling every light doubles every windowed coefficient bit for bit.
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int windowed = 0, whole = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Sh9Rgb sh;
    float band4[kShBand4Coefficients] = {};
    const float ambient = trial % 3 == 0 ? 0.0f : 2 * u(rng);
    sh.c[0] = {ambient * 3.5449077f, ambient * 3.5449077f,
               ambient * 3.5449077f};  // radiance `ambient`: sqrt(4 pi) x it
    const int lights = 1 + trial % 3;
    for (int l = 0; l < lights; ++l) {
      const std::array<float, 3> d = random_direction(rng);
      const std::array<float, 3> e{1 + 4 * u(rng), 1 + 4 * u(rng), 1 + 4 * u(rng)};
      sh_add_directional(sh, d, e);
      float y[kShBand4Coefficients];
      sh_band4_basis(d, y);
      const float lum = 0.2126f * e[0] + 0.7152f * e[1] + 0.0722f * e[2];
      for (int m = 0; m < kShBand4Coefficients; ++m) band4[m] += lum * y[m];
    }
    sh_dering(sh);
    Sh9Rgb sh2 = sh;
    float band4_2[kShBand4Coefficients];
    for (int m = 0; m < kShBand4Coefficients; ++m) band4_2[m] = 2 * band4[m];
    for (auto& c : sh2.c)
      for (float& v : c) v *= 2;
    // Whether the whole band keeps the grid non-negative, to tell when the window must act.
    auto min_luminance = [&](const Sh9Rgb& s, const float* b4, int grid) {
      double lowest = 1e30;
      for (int j = 0; j < grid; ++j)
        for (int i = 0; i < grid; ++i) {
          const auto n =
              octahedral_decode(probeforge::formats::octahedral_coord(float(i) + 0.5f, float(j) + 0.5f, grid));
          const auto e2 = sh_irradiance_unclamped(s, n);
          float y[kShBand4Coefficients];
          sh_band4_basis(n, y);
          double extra = 0;
          for (int m = 0; m < kShBand4Coefficients; ++m) extra += double(b4[m]) * y[m];
          lowest = std::min(lowest, 0.2126 * e2[0] + 0.7152 * e2[1] + 0.0722 * e2[2] + -kPiD / 24 * extra);
        }
      return lowest;
    };
    const bool whole_band_fits = min_luminance(sh, band4, 32) >= 0;
    const float s = sh_band4_window(sh, band4);
    const float s2 = sh_band4_window(sh2, band4_2);
    EXPECT_EQ(s, s2);
    for (int m = 0; m < kShBand4Coefficients; ++m) EXPECT_EQ(band4_2[m], 2 * band4[m]) << trial << ", " << m;
    if (whole_band_fits) {
      EXPECT_EQ(s, 1.0f) << trial;
      ++whole;
    } else {
      EXPECT_LT(s, 1.0f) << trial;
      ++windowed;
    }
    // On the window's grid it is exact; between its directions, a little below zero at most.
    EXPECT_GE(min_luminance(sh, band4, 32), -1e-5 * std::fabs(sh.c[0][1])) << trial;
    EXPECT_GE(min_luminance(sh, band4, 96),
              -0.02 * 0.2820948 * kPiD * (0.2126 * sh.c[0][0] + 0.7152 * sh.c[0][1] + 0.0722 * sh.c[0][2]))
        << trial;
  }
  EXPECT_GT(windowed, 20);  // both cases occur
  EXPECT_GT(whole, 20);
}

TEST(ShBand4, BringsTheIrradianceOfTexelsCloserToTheirExactConvolution) {
  // Probes that see a bright floor with hot spots below the horizon and a dim ceiling above
  // (the case of an indoor level lit by lamps near the floor): L2 (de-rung) and L2 + band 4
  // (windowed), projected from the texels as the bake does, against the texels' exact
  // convolution with the clamped cosine (each texel as 4 x 4 pieces of exact solid angle).
  const int side = 16, sub = 4;
  const OctahedralProjection& table = octahedral_projection(side);
  std::vector<std::array<double, 3>> piece_dir;
  std::vector<double> piece_w;
  std::vector<int> piece_texel;
  for (int t = 0; t < side * side; ++t)
    for (int b = 0; b < sub; ++b)
      for (int a = 0; a < sub; ++a) {
        const double u0 = -1 + 2.0 * (t % side + double(a) / sub) / side,
                     v0 = -1 + 2.0 * (t / side + double(b) / sub) / side;
        const double du = 2.0 / side / sub;
        const auto d = octahedral_decode({float(u0 + du / 2), float(v0 + du / 2)});
        piece_dir.push_back({d[0], d[1], d[2]});
        piece_w.push_back(octahedral_rect_solid_angle(u0, u0 + du, v0, v0 + du));
        piece_texel.push_back(t);
      }
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  double l2_all = 0, band4_all = 0, l2_dim = 0, band4_dim = 0;
  for (int probe = 0; probe < 40; ++probe) {
    std::array<float, 3> spots[3];
    for (auto& s : spots) {
      s = random_direction(rng);
      s[1] = -std::fabs(s[1]);
    }
    std::vector<float> radiance(std::size_t(side * side) * 3);
    for (int t = 0; t < side * side; ++t) {
      const auto d = octahedral_decode(
          probeforge::formats::octahedral_coord(float(t % side) + 0.5f, float(t / side) + 0.5f, side));
      float L = d[1] > 0 ? 0.03f : 0.4f;
      for (const auto& s : spots)
        L += d[1] > 0 ? 0.0f : 2.0f * std::pow(std::max(0.0f, d[0] * s[0] + d[1] * s[1] + d[2] * s[2]), 6.0f);
      for (int k = 0; k < 3; ++k) radiance[std::size_t(t * 3 + k)] = L;
    }
    Sh9Rgb sh = project_texels(table, radiance.data());
    sh_dering(sh);
    float band4[kShBand4Coefficients];
    project_texels_band4(table, radiance.data(), band4);
    sh_band4_window(sh, band4);
    for (int n = 0; n < 200; ++n) {
      const auto normal = random_direction(rng);
      double exact = 0;
      for (std::size_t i = 0; i < piece_w.size(); ++i) {
        const double c = normal[0] * piece_dir[i][0] + normal[1] * piece_dir[i][1] + normal[2] * piece_dir[i][2];
        if (c > 0) exact += radiance[std::size_t(piece_texel[i] * 3)] * c * piece_w[i];
      }
      const double e2 = std::fabs(sh_irradiance(sh, normal)[0] - exact);
      const double e4 = std::fabs(sh_irradiance_band4(sh, band4, normal)[0] - exact);
      l2_all += e2;
      band4_all += e4;
      if (normal[1] > 0.5f) l2_dim += e2 / exact, band4_dim += e4 / exact;
    }
  }
  std::printf("mean absolute error: L2 %.4f, with band 4 %.4f; facing up (relative): %.4f, %.4f\n", l2_all / 8000,
              band4_all / 8000, l2_dim, band4_dim);
  EXPECT_LT(band4_all, 0.3 * l2_all);  // 0.10 when written
  EXPECT_LT(band4_dim, 0.3 * l2_dim);  // 0.13
}
