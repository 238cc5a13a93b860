// Bounce gathering (bounce_gather.h): every G-buffer texel asks for bounce light at its own
// rays' hits, with each hit's normal, leaving out rays that escape or meet a back face.
#include "probeforge/bake/bounce_gather.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../support/scene_builder.h"
#include "probeforge/formats/octahedral.h"

using namespace probeforge;
using namespace probeforge::bake;

namespace {

// A 2 km square at y = 0, front face +Y.
Scene ground(bool double_sided) {
  Scene s;
  probeforge::testing::add_ground_square(s, 1000);
  s.materials[0].double_sided = double_sided;
  return s;
}

struct Calls {
  int count = 0;
};

// Answers with the position's x and y and the normal's y, counting calls.
runtime::GiIrradiance recorder(Calls& calls) {
  return [&calls](const runtime::Vec3& x, const std::array<float, 3>& n) {
    calls.count += 1;
    return runtime::Rgb{float(x[0]), float(x[1]), n[1]};
  };
}

}  // namespace

TEST(BounceGather, AsksAtEveryHitOfTheTexelWithItsNormal) {
  const Scene s = ground(false);
  const RayScene rays(s);
  const Vec3d probe{0.25, 1.0, -0.5};
  const int side = formats::kGBufferSide, k = 3;
  int texels_with_hits = 0, texels_without = 0;
  for (int t = 0; t < side * side; ++t) {
    // The same k x k directions, intersected with the plane in closed form. Directions near
    // the horizon may meet the square's edge (1000 m off) instead: texels with any are left
    // out, as the closed form knows only the infinite plane.
    int expected_hits = 0;
    double expected_x = 0;
    bool near_edge = false;
    for (int sy = 0; sy < k; ++sy)
      for (int sx = 0; sx < k; ++sx) {
        const auto d = formats::octahedral_decode(formats::octahedral_coord(
            float(t % side) + (float(sx) + 0.5f) / k, float(t / side) + (float(sy) + 0.5f) / k, side));
        if (!(d[1] < 0)) continue;  // upward: escapes
        const double dist = -probe[1] / d[1];
        near_edge = near_edge || dist > 1000 / 1.5;
        expected_hits += 1;
        expected_x += probe[0] + d[0] * dist;
      }
    if (near_edge) continue;
    Calls calls;
    runtime::Rgb e{-1, -1, -1};
    const bool hit = gather_bounce_irradiance(rays, probe, t, side, k, recorder(calls), e);
    EXPECT_EQ(calls.count, expected_hits) << "texel " << t;
    EXPECT_EQ(hit, expected_hits > 0) << "texel " << t;
    if (expected_hits == 0) {
      ++texels_without;
      continue;
    }
    ++texels_with_hits;
    EXPECT_NEAR(e[0], expected_x / expected_hits, 1e-3 * (1 + std::fabs(expected_x / expected_hits))) << "texel " << t;
    EXPECT_NEAR(e[1], 0.005, 1e-4) << "texel " << t;  // 5 mm off the surface
    EXPECT_EQ(e[2], 1.0f) << "texel " << t;           // the ground's own normal
  }
  EXPECT_GT(texels_with_hits, 60);
  EXPECT_GT(texels_without, 60);
}

TEST(BounceGather, BackFacesAreLeftOutUnlessDoubleSided) {
  const Vec3d below{0, -1, 0};  // under the ground, looking at its back
  const auto down = formats::octahedral_texel({0.1f, -1.0f, 0.05f}, formats::kGBufferSide);
  const int texel = down[1] * formats::kGBufferSide + down[0];
  const auto up = formats::octahedral_texel({0.1f, 1.0f, 0.05f}, formats::kGBufferSide);
  const int up_texel = up[1] * formats::kGBufferSide + up[0];
  {
    const Scene s = ground(false);
    const RayScene rays(s);
    Calls calls;
    runtime::Rgb e{};
    EXPECT_FALSE(gather_bounce_irradiance(rays, below, up_texel, formats::kGBufferSide, 2, recorder(calls), e));
    EXPECT_EQ(calls.count, 0);
    // Looking down from below: nothing there at all.
    EXPECT_FALSE(gather_bounce_irradiance(rays, below, texel, formats::kGBufferSide, 2, recorder(calls), e));
  }
  {
    const Scene s = ground(true);
    const RayScene rays(s);
    Calls calls;
    runtime::Rgb e{};
    EXPECT_TRUE(gather_bounce_irradiance(rays, below, up_texel, formats::kGBufferSide, 2, recorder(calls), e));
    EXPECT_EQ(calls.count, 4);
    EXPECT_EQ(e[2], -1.0f);                // the normal turned toward the probe
    EXPECT_NEAR(e[1], -0.005, 1e-4);       // and the point moved off the surface on its side
  }
}
