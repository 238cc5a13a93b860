#include "probeforge/bake/reference_irradiance.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../support/scene_builder.h"

using namespace probeforge;
using namespace probeforge::bake;

namespace {

// A 2 km ground square of albedo `a` at y = 0 under a constant sky of radiance L.
Scene ground(float a) {
  Scene s;
  probeforge::testing::add_ground_square(s, 1000);
  s.materials[0].base_color = {a, a, a, 1};
  return s;
}

}  // namespace

TEST(ReferenceIrradiance, SkyAboveAGroundPlane) {
  const Scene s = ground(0.5f);
  const RayScene rays(s);
  runtime::LightSet lights;
  lights.sky.kind = runtime::SkyLight::Kind::constant;
  lights.sky.zenith = {1, 1, 1};
  const double pi = 3.14159265358979323846;
  ReferenceOptions o;
  o.paths = 20000;
  // Facing up: the whole sky, pi L, whatever the bounces.
  EXPECT_NEAR(reference_irradiance(rays, lights, {0, 1, 0}, {0, 1, 0}, o)[0], pi, 1e-4);
  // Facing down: the ground; with no reflection allowed it is black, with one it is a pi L
  // (the ground receives pi L and reflects a L into every direction).
  o.bounces = 0;
  EXPECT_NEAR(reference_irradiance(rays, lights, {0, 1, 0}, {0, -1, 0}, o)[0], 0.0, 1e-6);
  o.bounces = 1;
  EXPECT_NEAR(reference_irradiance(rays, lights, {0, 1, 0}, {0, -1, 0}, o)[0], 0.5 * pi, 0.03 * pi);
  // Facing sideways: half sky, half ground: pi L (1 + a) / 2.
  EXPECT_NEAR(reference_irradiance(rays, lights, {0, 1, 0}, {1, 0, 0}, o)[0], pi * 0.75, 0.03 * pi);
}

TEST(ReferenceIrradiance, ShadowedSunAndPointLight) {
  Scene s = ground(1.0f);
  probeforge::testing::add_box(s, {-5, 2, -5}, {5, 2.5, 5});  // a roof over the origin
  const RayScene rays(s);
  runtime::LightSet lights;
  lights.sun.enabled = true;
  lights.sun.to_sun = {0, 1, 0};
  lights.sun.irradiance = {2, 2, 2};
  ReferenceOptions o;
  o.paths = 4000;
  o.bounces = 1;
  // Under the roof the ground is in shadow; out in the open it is lit with 2, reflecting 2/pi,
  // so a downward-facing point sees E = pi * 2 / pi = 2 there, and nothing under the roof.
  EXPECT_NEAR(reference_irradiance(rays, lights, {100, 0.5, 100}, {0, -1, 0}, o)[0], 2.0, 0.02);
  EXPECT_LT(reference_irradiance(rays, lights, {0, 0.05, 0}, {0, -1, 0}, o)[0], 0.02);
  // A point light of intensity I at height h above the ground: E on the ground facing up
  // below it is I / h^2.
  runtime::LightSet lamp;
  runtime::LocalLight l;
  l.position = {50, 3, 50};
  l.intensity = {9, 9, 9};
  lamp.locals.push_back(l);
  // Seen from just above the ground, facing down, bounces 1: the ground's radiance right
  // under the lamp is I / h^2 / pi; farther away it falls off, so E < I / h^2.
  const double e = reference_irradiance(rays, lamp, {50, 0.01, 50}, {0, -1, 0}, o)[0];
  EXPECT_GT(e, 0.5);
  EXPECT_LT(e, 1.0 + 1e-3);
}

TEST(ReferenceIrradiance, AreaLightSeenWholeMatchesLambertsFormula) {
  // A 2 x 2 m panel of radiance 3 facing down, 1 m above a point facing up, nothing else:
  // Lambert's formula for a square of half side 1 at height 1 seen from below its centre is
  // E = L * 4 * (1 / sqrt(2)) * atan(1 / sqrt(2)) (= 2.0 L * 1.3063...).
  const Scene s = ground(0.0f);
  const RayScene rays(s);
  runtime::LightSet lights;
  runtime::AreaLight a;
  a.center = {0, 2, 0};
  a.axis_u = {1, 0, 0};
  a.axis_v = {0, 0, 1};
  a.emit = {0, -1, 0};
  a.half_size_m = {1, 1};
  a.radiance = {3, 3, 3};
  lights.areas.push_back(a);
  ReferenceOptions o;
  o.paths = 40000;
  o.bounces = 1;
  const double exact = 3.0 * 4 * (1 / std::sqrt(2.0)) * std::atan(1 / std::sqrt(2.0));
  EXPECT_NEAR(reference_irradiance(rays, lights, {0, 1, 0}, {0, 1, 0}, o)[0], exact, 0.02 * exact);
  // Above the panel (its unlit side) nothing.
  EXPECT_EQ(reference_irradiance(rays, lights, {0, 3, 0}, {0, -1, 0}, o)[0], 0.0f);
}

TEST(ReferenceIrradiance, BoxLightLightsOnlyInsideItsBoxAndIsShadowed) {
  Scene s = ground(1.0f);
  probeforge::testing::add_box(s, {-5, 2, -5}, {5, 2.5, 5});  // a roof over the origin
  const RayScene rays(s);
  runtime::LightSet lights;
  runtime::BoxLight b;
  b.center = {100, 5, 100};
  b.half_extents_m = {20, 10, 20};
  b.to_light = {0, 1, 0};
  b.irradiance = {2, 2, 2};
  lights.boxes.push_back(b);
  b.center = {0, 5, 0};  // a second box over the roof: the ground under it is in shadow
  lights.boxes.push_back(b);
  ReferenceOptions o;
  o.paths = 4000;
  o.bounces = 1;
  // Ground lit with 2 inside the first box reflects 2 / pi: a downward point sees 2.
  EXPECT_NEAR(reference_irradiance(rays, lights, {100, 0.5, 100}, {0, -1, 0}, o)[0], 2.0, 0.02);
  EXPECT_LT(reference_irradiance(rays, lights, {0, 0.05, 0}, {0, -1, 0}, o)[0], 0.02);
  EXPECT_LT(reference_irradiance(rays, lights, {200, 0.5, 200}, {0, -1, 0}, o)[0], 1e-6);  // outside both
}

namespace {

struct Spread {
  double mean = 0, standard_error = 0;
};

// The mean of `seeds` independent estimates and its standard error.
Spread over_seeds(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x, const Vec3f& n,
                  ReferenceOptions o, int seeds) {
  std::vector<double> v;
  for (int s = 0; s < seeds; ++s) {
    o.seed = std::uint64_t(100 + s);
    v.push_back(reference_irradiance(rays, lights, x, n, o)[0]);
  }
  Spread out;
  for (double e : v) out.mean += e / seeds;
  double var = 0;
  for (double e : v) var += (e - out.mean) * (e - out.mean) / (seeds - 1);
  out.standard_error = std::sqrt(var / seeds);
  return out;
}

}  // namespace

// A lamp 2 cm above a ground plane makes a hot spot that eye paths alone find rarely and
// then count thousands of times over. Its one-bounce light at a point 1 m up, facing down,
// is a closed integral: with rho = h tan(theta) about the lamp's foot the lamp's irradiance
// I h / (h^2 + rho^2)^1.5 times the area element is I sin(theta) dtheta dphi, and the
// point sees ground at y with the kernel a / pi * cos cos / d^2 = a / (pi d^4) (height 1).
TEST(ReferenceIrradiance, LightPathsAgreeWithEyePathsAndCutTheirNoise) {
  const Scene s = ground(0.5f);
  const RayScene rays(s);
  runtime::LightSet lights;
  runtime::LocalLight l;
  const double h = 0.02;
  l.position = {0, h, 0};
  l.intensity = {1, 1, 1};
  lights.locals.push_back(l);
  const Vec3d x{0.7, 1.0, 0};
  const Vec3f down{0, -1, 0};
  const double pi = 3.14159265358979323846;
  double exact = 0;
  const int nt = 20000, np = 256;
  for (int i = 0; i < nt; ++i) {
    const double theta = (i + 0.5) * (pi / 2) / nt, rho = h * std::tan(theta);
    for (int j = 0; j < np; ++j) {
      const double phi = (j + 0.5) * 2 * pi / np;
      const double dx = rho * std::cos(phi) - x[0], dz = rho * std::sin(phi) - x[2];
      const double d2 = dx * dx + 1.0 + dz * dz;
      exact += std::sin(theta) * 0.5 / (pi * d2 * d2) * ((pi / 2) / nt) * (2 * pi / np);
    }
  }
  ReferenceOptions o;
  o.paths = 4000;
  o.bounces = 1;
  const Spread mis = over_seeds(rays, lights, x, down, o, 8);
  o.light_paths_per_path = 0;
  const Spread eye = over_seeds(rays, lights, x, down, o, 8);
  // Both are unbiased; the eye paths alone are so noisy here that only their error bar
  // holds them to the answer.
  EXPECT_NEAR(mis.mean, exact, 0.01 * exact);
  EXPECT_NEAR(eye.mean, exact, 4 * eye.standard_error);
  EXPECT_LT(mis.standard_error, eye.standard_error / 10) << "eye " << eye.standard_error << " mis " << mis.standard_error;
}

// Paths of two reflections (lamp -> floor -> wall -> point and the like) weighted both ways
// still sum to one: the combined estimate agrees with the eye paths' own where neither
// has a hot spot to miss.
TEST(ReferenceIrradiance, LightPathsAgreeWithEyePathsOverTwoBounces) {
  Scene s = ground(0.8f);
  probeforge::testing::add_triangle(s, {0, 0, -1000}, {0, 1000, 1000}, {0, 0, 1000});  // a wall x = 0, facing +x
  probeforge::testing::add_triangle(s, {0, 0, -1000}, {0, 1000, -1000}, {0, 1000, 1000});
  const RayScene rays(s);
  ASSERT_GT(rays.normal(3)[0], 0.5f);
  runtime::LightSet lights;
  runtime::LocalLight l;
  l.position = {0.6, 0.5, 0};
  l.intensity = {2, 2, 2};
  lights.locals.push_back(l);
  const Vec3d x{1.5, 1.2, 0.3};
  const Vec3f toward_wall{-1, 0, 0};
  ReferenceOptions o;
  o.paths = 20000;
  o.bounces = 2;
  const Spread mis = over_seeds(rays, lights, x, toward_wall, o, 8);
  o.light_paths_per_path = 0;
  const Spread eye = over_seeds(rays, lights, x, toward_wall, o, 8);
  o.bounces = 1;
  const Spread once = over_seeds(rays, lights, x, toward_wall, o, 8);
  ASSERT_GT(eye.mean - once.mean, 0.15 * eye.mean);  // the second reflection is a sixth or more of it
  const double bar = 4 * std::sqrt(mis.standard_error * mis.standard_error + eye.standard_error * eye.standard_error);
  EXPECT_NEAR(mis.mean, eye.mean, bar) << "second reflection " << eye.mean - once.mean;
  EXPECT_LT(bar, 0.02 * eye.mean) << mis.mean << " " << eye.mean;  // and the comparison is tight enough to mean something
}
