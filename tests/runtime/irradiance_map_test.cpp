// Irradiance maps by direct cosine convolution of a probe's texel radiances, their bilinear
// lookup across the octahedral square's seams, and the sampler reading them.
#include "probeforge/runtime/irradiance_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"
#include "probeforge/runtime/spherical_harmonics.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

std::array<float, 3> texel_direction(int t) {
  return formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
}

formats::ProbeIrradiance to_halves(const std::vector<float>& e) {
  formats::ProbeIrradiance m{};
  for (int t = 0; t < 768; ++t) m.rgb_half[t] = formats::float_to_half(e[std::size_t(t)]);
  return m;
}

}  // namespace

// A uniform sky of radiance L gives pi L for every normal; the texel-centre quadrature of the
// clamped cosine is what limits it (measured below 1%).
TEST(IrradianceMap, AUniformSkyGivesPiTimesItsRadianceForEveryNormal) {
  std::vector<float> radiance(768, 0.0f), e(768);
  for (int t = 0; t < 256; ++t) {
    radiance[std::size_t(t) * 3 + 0] = 1.0f;
    radiance[std::size_t(t) * 3 + 1] = 0.5f;
    radiance[std::size_t(t) * 3 + 2] = 2.0f;
  }
  irradiance_map_from_radiance(radiance.data(), e.data());
  double worst = 0;
  for (int t = 0; t < 256; ++t)
    for (int k = 0; k < 3; ++k) {
      const double expected = kPi * radiance[std::size_t(k)];
      worst = std::max(worst, std::fabs(e[std::size_t(t) * 3 + std::size_t(k)] - expected) / expected);
    }
  EXPECT_LT(worst, 0.01);
  std::printf("uniform sky: worst relative error %.4f\n", worst);
}

// One bright texel: the map is that texel's radiance x solid angle x the clamped cosine, and
// exactly zero for every normal facing away, where L2 SH rings (a sixteenth of the light at
// the antipode, and negative lobes the sampler must clamp).
TEST(IrradianceMap, ASingleBrightTexelDoesNotRingIntoTheOppositeHemisphere) {
  const OctahedralProjection& proj = octahedral_projection(16);
  const int bright = 5 * 16 + 9;
  std::vector<float> radiance(768, 0.0f), e(768);
  radiance[std::size_t(bright) * 3] = 100.0f;
  irradiance_map_from_radiance(radiance.data(), e.data());
  const Sh9Rgb sh = project_texels(proj, radiance.data());
  const auto d = texel_direction(bright);
  int away = 0;
  float sh_away_max = 0;
  for (int t = 0; t < 256; ++t) {
    const auto n = texel_direction(t);
    const double c = double(n[0]) * d[0] + double(n[1]) * d[1] + double(n[2]) * d[2];
    const double expected = c > 0 ? 100.0 * proj.solid_angle[std::size_t(bright)] * c : 0.0;
    EXPECT_NEAR(e[std::size_t(t) * 3], expected, 1e-5 * 100.0 * proj.solid_angle[std::size_t(bright)]) << "texel " << t;
    if (c < -0.2) {
      ++away;
      EXPECT_EQ(e[std::size_t(t) * 3], 0.0f);
      sh_away_max = std::max(sh_away_max, std::fabs(sh_irradiance_unclamped(sh, n)[0]));
    }
  }
  EXPECT_GT(away, 50);
  EXPECT_GT(sh_away_max, 0.01f * 100.0f * float(proj.solid_angle[std::size_t(bright)]));  // what the map avoids
}

// At texel centres the lookup returns the stored texel; a smooth map is continuous across
// every edge of the octahedral square (the wrap mirrors the other coordinate).
TEST(IrradianceMap, LookupHitsTexelCentresAndIsContinuousAcrossTheSeams) {
  std::vector<float> e(768);
  auto smooth = [](const std::array<float, 3>& n) { return 2.0f + n[0] + 0.5f * n[1] - 0.7f * n[2]; };
  for (int t = 0; t < 256; ++t) e[std::size_t(t) * 3] = e[std::size_t(t) * 3 + 1] = e[std::size_t(t) * 3 + 2] = smooth(texel_direction(t));
  const formats::ProbeIrradiance map = to_halves(e);
  for (int t = 0; t < 256; ++t)
    EXPECT_NEAR(irradiance_map_lookup(map, texel_direction(t))[0], formats::half_to_float(map.rgb_half[t * 3]), 1e-5f);
  // Directions straddling the y = 0 plane (the square's boundary) and the axes.
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    std::array<float, 3> n{g(rng), 0.0f, g(rng)};
    const float len = std::sqrt(n[0] * n[0] + n[2] * n[2]);
    n[0] /= len;
    n[2] /= len;
    const std::array<float, 3> up{n[0], 1e-4f, n[2]}, down{n[0], -1e-4f, n[2]};
    EXPECT_NEAR(irradiance_map_lookup(map, up)[0], irradiance_map_lookup(map, down)[0], 1e-2f);
    // And against the function itself: bilinear on 16 x 16 texels of a linear function.
    EXPECT_NEAR(irradiance_map_lookup(map, up)[0], smooth(up), 0.08f);
    ++checked;
  }
  EXPECT_EQ(checked, 2000);
}
