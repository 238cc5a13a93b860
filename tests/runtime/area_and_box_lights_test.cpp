// GI-only area lights against a dense quadrature and against the exact irradiance of a
// polygon (Lambert's formula); box lights inside and outside their box, and shadowed; the
// point and spot lights' factor against its plain statement.
#include "probeforge/runtime/area_light_sh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/probe_relight.h"

using namespace probeforge;
using namespace probeforge::runtime;

namespace {

using D3 = std::array<double, 3>;

D3 cross(const D3& a, const D3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(const D3& a, const D3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
D3 unit(const D3& a) {
  const double l = std::sqrt(dot(a, a));
  return {a[0] / l, a[1] / l, a[2] / l};
}

// Exact irradiance at the origin with normal n from a polygon of constant radiance L that
// it sees whole (Lambert): E = L / 2 * sum over edges of angle(v_i, v_i+1) * n . unit(v_i x v_i+1),
// with the vertices ordered so that the sum is positive for a polygon in front of n.
double lambert_irradiance(const std::vector<D3>& v, const D3& n, double L) {
  double s = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const D3 a = unit(v[i]), b = unit(v[(i + 1) % v.size()]);
    const double angle = std::acos(std::clamp(dot(a, b), -1.0, 1.0));
    s += angle * dot(n, unit(cross(a, b)));
  }
  return L / 2 * std::fabs(s);
}

AreaLight panel(const D3& center, double half_u, double half_v, float radiance) {
  AreaLight a;  // in the XZ plane, lit side facing -Y (a ceiling panel)
  a.center = center;
  a.axis_u = {1, 0, 0};
  a.axis_v = {0, 0, 1};
  a.emit = {0, -1, 0};
  a.half_size_m = {float(half_u), float(half_v)};
  a.radiance = {radiance, radiance, radiance};
  return a;
}

}  // namespace

TEST(AreaLightSh, MatchesADenseQuadratureOfEveryCoefficient) {
  for (double height : {0.3, 1.0, 4.0}) {
    const AreaLight a = panel({0.4, height, -0.2}, 1.0, 0.5, 2.0f);
    Sh9Rgb sh{};
    const int patches = add_area_light(sh, a, {0, 0, 0}, nullptr);
    EXPECT_GE(patches, 64);
    // Reference: 1024 x 1024 patches.
    double ref[kShCoefficients] = {};
    const int s = 1024;
    for (int j = 0; j < s; ++j)
      for (int i = 0; i < s; ++i) {
        const D3 c{0.4 - 1.0 + (i + 0.5) * 2.0 / s, height, -0.2 - 0.5 + (j + 0.5) * 1.0 / s};
        const double r2 = dot(c, c), r = std::sqrt(r2);
        const double omega = (2.0 / s) * (1.0 / s) * (height / r) / r2;
        float y[kShCoefficients];
        sh_basis({float(c[0] / r), float(c[1] / r), float(c[2] / r)}, y);
        for (int k = 0; k < kShCoefficients; ++k) ref[k] += 2.0 * omega * y[k];
      }
    for (int k = 0; k < kShCoefficients; ++k)
      EXPECT_NEAR(sh.c[std::size_t(k)][0], ref[k], 2e-3 * std::fabs(ref[0])) << "height " << height << " coefficient " << k;
  }
}

TEST(AreaLightSh, IrradianceMatchesLambertsFormulaWithinL2Truncation) {
  // A 2 x 1 m panel 1 m above the probe subtends about 1.2 sr; facing it, L2 irradiance is
  // within 3% of the exact value (measured 1.1% to 2.4% for these normals: the cosine lobe
  // is mostly bands 0-2).
  const float L = 3.0f;
  const AreaLight a = panel({0, 1, 0}, 1.0, 0.5, L);
  Sh9Rgb sh{};
  add_area_light(sh, a, {0, 0, 0}, nullptr);
  const std::vector<D3> corners{{-1, 1, -0.5}, {1, 1, -0.5}, {1, 1, 0.5}, {-1, 1, 0.5}};
  for (const D3& n : {D3{0, 1, 0}, unit({0.5, 1, 0}), unit({0, 1, 0.8})}) {
    const double exact = lambert_irradiance(corners, n, L);
    const double got = sh_irradiance(sh, {float(n[0]), float(n[1]), float(n[2])})[0];
    EXPECT_NEAR(got, exact, 0.03 * exact) << n[0] << "," << n[1] << "," << n[2];
  }
  // The back of the panel gives nothing.
  Sh9Rgb back{};
  add_area_light(back, panel({0, -1, 0}, 1.0, 0.5, L), {0, 0, 0}, nullptr);
  for (const auto& c : back.c) EXPECT_EQ(c[0], 0.0f);
}

TEST(AreaLightSh, PatchesBehindWhatTheProbeSeesAddNothing) {
  formats::ProbeGBuffer g{};
  for (auto& t : g.texel) t.depth_half = formats::float_to_half(0.5f);  // a closed ball of radius 0.5
  const ProbeDepthField field = make_depth_field(g, {0, 0, 0});
  Sh9Rgb sh{};
  add_area_light(sh, panel({0, 1, 0}, 1.0, 0.5, 3.0f), {0, 0, 0}, &field);
  for (const auto& c : sh.c) EXPECT_EQ(c[0], 0.0f);
  // A probe touching the panel's plane, and a degenerate panel: finite, no crash.
  Sh9Rgb edge{};
  add_area_light(edge, panel({0, 0, 0}, 1.0, 0.5, 3.0f), {0.2, 0, 0.1}, nullptr);
  for (const auto& c : edge.c) EXPECT_TRUE(std::isfinite(c[0]));
  EXPECT_EQ(add_area_light(edge, panel({0, 1, 0}, 0.0, 0.5, 3.0f), {0, 0, 0}, nullptr), 0);
}

TEST(BoxLight, LightsInsideItsBoxOnlyAndFacingOnly) {
  BoxLight b;
  b.center = {10, 0, 0};
  const float s = std::sqrt(0.5f);
  b.axis = {{{s, s, 0}, {-s, s, 0}, {0, 0, 1}}};  // turned 45 degrees about Z
  b.half_extents_m = {2, 1, 3};
  b.to_light = {0, 1, 0};
  b.irradiance = {4, 2, 1};
  EXPECT_FLOAT_EQ(box_light_irradiance(b, {10, 0, 0}, {0, 1, 0})[0], 4.0f);
  EXPECT_FLOAT_EQ(box_light_irradiance(b, {10, 0, 0}, {0.6f, 0.8f, 0})[1], 1.6f);
  EXPECT_EQ(box_light_irradiance(b, {10, 0, 0}, {0, -1, 0})[0], 0.0f);
  EXPECT_EQ(box_light_irradiance(b, {10, 0, 3.01}, {0, 1, 0})[0], 0.0f);   // past the box's z face
  EXPECT_GT(box_light_irradiance(b, {10 + 1.9 * s, 1.9 * s, 0}, {0, 1, 0})[0], 0.0f);  // inside, along axis 0
  EXPECT_EQ(box_light_irradiance(b, {12, 0, 0}, {0, 1, 0})[0], 0.0f);     // outside the turned box
  // From the centre straight up (to_light), the turned box is left at y = sqrt(2) * 1.
  EXPECT_NEAR(box_light_exit_distance(b, {10, 0, 0}), std::sqrt(2.0), 1e-6);
  EXPECT_EQ(box_light_exit_distance(b, {12, 0, 0}), 0.0);
}

TEST(BoxLight, RelightingLightsTheTexelsWhoseHitsAreInTheBoxAndCullsFarBoxes) {
  // A probe 1 m above an infinite floor (the lower hemisphere's texels hit it) and a box
  // light over x > 0 only: lit texels are exactly those hitting the floor at x > 0.
  formats::ProbeGBuffer g{};
  std::array<double, 256> hit_x{};
  for (int t = 0; t < 256; ++t) {
    const auto w = formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
    auto& tex = g.texel[t];
    tex.albedo_rgb565 = 0xFFFF;
    tex.normal_oct[0] = tex.normal_oct[1] = 128;  // about +Y
    if (w[1] < -0.05f) {
      const float d = 1.0f / -w[1];
      tex.depth_half = formats::float_to_half(d);
      hit_x[std::size_t(t)] = double(w[0]) * formats::half_to_float(tex.depth_half);
    } else {
      tex.sky_visibility = 255;
      tex.depth_half = 0x7BFF;
      hit_x[std::size_t(t)] = std::nan("");
    }
  }
  LightSet lights;
  BoxLight b;
  b.center = {25, 1, 0};
  b.half_extents_m = {25, 5, 50};
  b.to_light = {0, 1, 0};
  b.irradiance = {3, 3, 3};
  lights.boxes.push_back(b);
  RelightStats stats;
  std::vector<float> radiance;
  relight_probe(g, {0, 1, 0}, lights, {}, stats, &radiance);
  int lit = 0;
  for (int t = 0; t < 256; ++t) {
    const bool inside = hit_x[std::size_t(t)] > 0 && hit_x[std::size_t(t)] < 50;
    if (inside) EXPECT_GT(radiance[std::size_t(t * 3)], 0.5f) << t;
    else EXPECT_EQ(radiance[std::size_t(t * 3)], 0.0f) << t;
    lit += inside;
  }
  EXPECT_GT(lit, 20);
  EXPECT_EQ(stats.lights_culled, 0u);
  lights.boxes[0].center = {500, 1, 0};  // far from every hit
  RelightStats far;
  relight_probe(g, {0, 1, 0}, lights, {}, far);
  EXPECT_EQ(far.lights_culled, 1u);
}

namespace {

// local_light_factor() as it was before it skipped surfaces facing clearly away: the root,
// the direction, then the cosine's sign.
float plain_local_light_factor(const LocalLight& l, const Vec3& x, const std::array<float, 3>& n) {
  const double dx = l.position[0] - x[0], dy = l.position[1] - x[1], dz = l.position[2] - x[2];
  const double r2 = dx * dx + dy * dy + dz * dz;
  if (!(r2 > 1e-8)) return 0;
  const double r = std::sqrt(r2), inv_r = 1.0 / r;
  const std::array<float, 3> to_light{float(dx * inv_r), float(dy * inv_r), float(dz * inv_r)};
  const float c = n[0] * to_light[0] + n[1] * to_light[1] + n[2] * to_light[2];
  if (c <= 0) return 0;
  float window = 1;
  if (l.range_m > 0) {
    const double q = r / l.range_m;
    const double w = std::clamp(1.0 - q * q * q * q, 0.0, 1.0);
    window = float(w * w);
    if (window <= 0) return 0;
  }
  float cone = 1;
  if (l.spot) {
    const float cd = -(to_light[0] * l.direction[0] + to_light[1] * l.direction[1] + to_light[2] * l.direction[2]);
    const float denom = std::fmax(1e-3f, l.cos_inner - l.cos_outer);
    const float s = std::clamp((cd - l.cos_outer) / denom, 0.0f, 1.0f);
    cone = s * s;
    if (cone <= 0) return 0;
  }
  return float(window * cone * c * (inv_r * inv_r));
}

}  // namespace

// The shortcut for surfaces facing away returns exactly what the full computation does, at
// grazing angles too (cosines within 1e-4 of zero, either side of its -1e-5 threshold).
TEST(LocalLightFactor, SkippingSurfacesFacingAwayChangesNoResult) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> pos(-20.0, 20.0), unit(-1.0, 1.0), tiny(-1e-4, 1e-4);
  int grazing = 0, lit = 0;
  for (int i = 0; i < 200000; ++i) {
    LocalLight l;
    l.position = {pos(rng), pos(rng), pos(rng)};
    l.range_m = i % 3 == 0 ? float(30 + pos(rng)) : 0.0f;
    l.spot = i % 5 == 0;
    l.direction = {0, -1, 0};
    l.cos_inner = 0.9f;
    l.cos_outer = 0.5f;
    const Vec3 x{pos(rng) + 1000.0, pos(rng), pos(rng) - 1000.0};
    l.position[0] += 1000.0;
    l.position[2] -= 1000.0;
    std::array<double, 3> d{l.position[0] - x[0], l.position[1] - x[1], l.position[2] - x[2]};
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& c : d) c /= len;
    std::array<double, 3> m{unit(rng), unit(rng), unit(rng)};
    if (i % 2 == 0) {
      // A normal at a grazing angle: perpendicular to the light's direction, tilted by a
      // cosine within 1e-4 of zero.
      const double along = m[0] * d[0] + m[1] * d[1] + m[2] * d[2];
      for (int a = 0; a < 3; ++a) m[std::size_t(a)] -= along * d[std::size_t(a)];
      const double ml = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
      const double c = tiny(rng), s = std::sqrt(1 - c * c);
      for (int a = 0; a < 3; ++a) m[std::size_t(a)] = m[std::size_t(a)] / ml * s + c * d[std::size_t(a)];
      ++grazing;
    }
    const double ml = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
    const std::array<float, 3> n{float(m[0] / ml), float(m[1] / ml), float(m[2] / ml)};
    const float got = local_light_factor(l, x, n), want = plain_local_light_factor(l, x, n);
    ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0) << "sample " << i << ": " << got << " against " << want;
    lit += want > 0;
  }
  EXPECT_GT(grazing, 90000);
  EXPECT_GT(lit, 40000);  // lit and unlit both seen
}
