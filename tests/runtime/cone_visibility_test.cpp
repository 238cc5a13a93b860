// Cone visibility against numerically integrated references: the cone-limited irradiance
// of random SH radiance, the overlap of two cones, and the talk's ConeVisibility formula.
#include "probeforge/runtime/cone_visibility.h"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <random>

#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

using Dir = std::array<float, 3>;

Dir random_direction(std::mt19937& rng) {
  std::normal_distribution<float> g;
  for (;;) {
    Dir d{g(rng), g(rng), g(rng)};
    const float l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (l > 1e-3f) return {d[0] / l, d[1] / l, d[2] / l};
  }
}

double dot(const Dir& a, const Dir& b) { return double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2]; }

// f integrated over the sphere: a 256 x 256 octahedral grid with exact texel solid angles,
// each texel split 4 x 4 (the cone edges cut texels).
template <class F>
double integrate(const F& f) {
  const int n = 256, sub = 4;
  const OctahedralProjection& p = octahedral_projection(n);
  double sum = 0;
  for (int t = 0; t < n * n; ++t) {
    double texel = 0;
    for (int b = 0; b < sub; ++b)
      for (int a = 0; a < sub; ++a)
        texel += f(formats::octahedral_decode(
            formats::octahedral_coord(float(t % n) + (a + 0.5f) / sub, float(t / n) + (b + 0.5f) / sub, n)));
    sum += texel / (sub * sub) * p.solid_angle[std::size_t(t)];
  }
  return sum;
}

}  // namespace

TEST(ConeVisibility, IsTheTalksFormula) {
  const Dir up{0, 1, 0};
  const float c = std::cos(0.6f);
  EXPECT_EQ(cone_visibility(up, c, up), 1.0f);                                       // the axis
  EXPECT_EQ(cone_visibility(up, c, {std::sin(0.5f), std::cos(0.5f), 0}), 1.0f);     // inside
  // Outside the cone: 1 - (coneCos - cos) / falloff, down to 0 at falloff in cosine.
  const float t = std::cos(0.9f);
  EXPECT_NEAR(cone_visibility(up, c, {std::sin(0.9f), t, 0}, 0.5f), 1 - (c - t) / 0.5f, 1e-6);
  EXPECT_EQ(cone_visibility(up, c, {0, -1, 0}, 0.5f), 0.0f);
  EXPECT_EQ(cone_visibility(up, c, {1, 0, 0}, 0.0f), 0.0f);  // a hard edge
  // Continuous and monotone as a direction swings out of the cone.
  float previous = 1;
  for (int i = 0; i <= 3000; ++i) {
    const float a = float(i) * 0.001f;
    const float v = cone_visibility(up, c, {std::sin(a), std::cos(a), 0});
    EXPECT_LE(v, previous + 1e-6f);
    EXPECT_LE(previous - v, 0.01f);
    previous = v;
  }
}

TEST(ConeVisibility, ShIrradianceInAConeMatchesNumericalIntegration) {
  // Random radiance SH (plus a constant term so it is mostly positive), random cone: the
  // closed-form zonal harmonics equal the integral of L(w) max(0, d.w) over the cone.
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-0.4f, 0.4f);
  for (int trial = 0; trial < 6; ++trial) {
    Sh9Rgb sh;
    for (int i = 0; i < kShCoefficients; ++i) sh.c[std::size_t(i)] = {u(rng), u(rng), u(rng)};
    sh.c[0] = {2, 2, 2};
    const Dir d = random_direction(rng);
    const float cone_cos = trial == 0 ? 0.0f : std::cos(0.2f + 0.25f * float(trial));
    const double expect = integrate([&](const Dir& w) {
      const double t = dot(d, w);
      if (t < cone_cos || t <= 0) return 0.0;
      float y[kShCoefficients];
      sh_basis(w, y);
      double l = 0;
      for (int i = 0; i < kShCoefficients; ++i) l += sh.c[std::size_t(i)][0] * y[i];
      return l * t;
    });
    EXPECT_NEAR(sh_irradiance_in_cone(sh, d, cone_cos)[0], expect, 2e-3 * std::fabs(expect)) << "cos " << cone_cos;
  }
  // No cone (cos 0) is the unoccluded irradiance, and a closed cone lets nothing through.
  Sh9Rgb sky;
  sky.c[0] = {1, 1, 1};
  EXPECT_NEAR(sh_irradiance_in_cone(sky, {0, 1, 0}, 0.0f)[0], sh_irradiance(sky, {0, 1, 0})[0], 1e-6);
  EXPECT_NEAR(sh_irradiance_in_cone(sky, {0, 1, 0}, 1.0f)[0], 0.0f, 1e-7);
}

TEST(ConeVisibility, ConeOverlapMatchesNumericalIntegration) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> angle(0.05f, 3.0f);
  for (int trial = 0; trial < 24; ++trial) {
    const Dir a = random_direction(rng), b = trial % 4 == 0 ? a : random_direction(rng);
    const float ca = std::cos(angle(rng)), cb = std::cos(angle(rng));
    const double expect = integrate([&](const Dir& w) { return dot(a, w) >= ca && dot(b, w) >= cb ? 1.0 : 0.0; });
    EXPECT_NEAR(cone_overlap_solid_angle(a, ca, b, cb), expect, 2e-3 + 2e-3 * expect)
        << "trial " << trial << " cos " << ca << " " << cb << " apart " << std::acos(std::clamp(dot(a, b), -1.0, 1.0));
  }
  // Opposite directions, degenerate cones: finite.
  EXPECT_EQ(cone_overlap_solid_angle({0, 1, 0}, 0.5f, {0, -1, 0}, 0.5f), 0.0);
  EXPECT_TRUE(std::isfinite(cone_overlap_solid_angle({0, 1, 0}, 1.0f, {0, 1, 0}, -1.0f)));
}

TEST(ConeVisibility, SpecularOcclusionIsTheOpenFractionOfTheLobe) {
  const Dir up{0, 1, 0};
  EXPECT_NEAR(specular_occlusion(up, std::cos(1.0f), up, std::cos(0.3f)), 1.0f, 1e-6);  // lobe inside
  EXPECT_NEAR(specular_occlusion(up, std::cos(0.3f), {0, -1, 0}, std::cos(0.3f)), 0.0f, 1e-6);
  // A lobe centred on the cone's edge is about half open.
  const float half = specular_occlusion(up, std::cos(0.8f), {std::sin(0.8f), std::cos(0.8f), 0}, std::cos(0.1f));
  EXPECT_NEAR(half, 0.5f, 0.02f);
  // A mirror (zero-width lobe) falls back to the hard cone test.
  EXPECT_EQ(specular_occlusion(up, std::cos(0.5f), {std::sin(0.4f), std::cos(0.4f), 0}, 1.0f), 1.0f);
  EXPECT_EQ(specular_occlusion(up, std::cos(0.5f), {std::sin(0.6f), std::cos(0.6f), 0}, 1.0f), 0.0f);
}
