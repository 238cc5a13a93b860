#include "probeforge/bake/reference_irradiance.h"

#include <gtest/gtest.h>

#include "../support/scene_builder.h"

using namespace probeforge;
using namespace probeforge::bake;

namespace {

// A 2 km ground square of albedo `a` at y = 0 under a constant sky of radiance L.
Scene ground(float a) {
  Scene s;
  probeforge::testing::add_triangle(s, {-1000, 0, -1000}, {1000, 0, 1000}, {1000, 0, -1000});
  probeforge::testing::add_triangle(s, {-1000, 0, -1000}, {-1000, 0, 1000}, {1000, 0, 1000});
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
