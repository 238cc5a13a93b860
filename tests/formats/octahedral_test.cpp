#include "probeforge/formats/octahedral.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace probeforge::formats;

namespace {
float angle_between(const OctDirection& a, const OctDirection& b) {
  const float d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::acos(std::fmin(1.0f, std::fmax(-1.0f, d)));
}
OctDirection normalized(OctDirection d) {
  const float l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / l, d[1] / l, d[2] / l};
}
}  // namespace

TEST(Octahedral, PolesAndAxesAreExact) {
  EXPECT_EQ(octahedral_encode({0, 1, 0}), (OctCoord{0, 0}));
  const OctCoord down = octahedral_encode({0, -1, 0});
  EXPECT_EQ(std::fabs(down[0]), 1.0f);
  EXPECT_EQ(std::fabs(down[1]), 1.0f);
  EXPECT_EQ(octahedral_encode({1, 0, 0}), (OctCoord{1, 0}));
  EXPECT_EQ(octahedral_encode({0, 0, -1}), (OctCoord{0, -1}));
  for (const OctCoord& c : {OctCoord{1, 1}, OctCoord{-1, 1}, OctCoord{1, -1}, OctCoord{-1, -1}})
    EXPECT_EQ(octahedral_decode(c), (OctDirection{0, -1, 0}));
  EXPECT_EQ(octahedral_decode({0, 0}), (OctDirection{0, 1, 0}));
  EXPECT_EQ(octahedral_encode({0, 0, 0}), (OctCoord{0, 0}));  // no NaN for the zero vector
}

TEST(Octahedral, EveryTexelCentreRoundTrips) {
  for (int n : {kGBufferSide, kDepthSide, 64})
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const OctDirection d = octahedral_decode(octahedral_coord(i + 0.5f, j + 0.5f, n));
        EXPECT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0f, 1e-6f);
        const OctCoord back = octahedral_encode(d);
        const OctCoord want = octahedral_coord(i + 0.5f, j + 0.5f, n);
        EXPECT_NEAR(back[0], want[0], 1e-6f) << n << " " << i << " " << j;
        EXPECT_NEAR(back[1], want[1], 1e-6f);
        EXPECT_EQ(octahedral_texel(d, n), (std::array<int, 2>{i, j}));
      }
}

TEST(Octahedral, SeamsRoundTripOnEitherSide) {
  // Directions on the horizon (the fold) and on the lower seams x = 0 and z = 0.
  for (int k = 0; k <= 360; ++k) {
    const float a = float(k) * 3.14159265f / 180.0f;
    for (const OctDirection& d : {OctDirection{std::cos(a), 0, std::sin(a)},
                                  normalized({std::cos(a), -1e-7f, std::sin(a)}),
                                  normalized({0, -std::fabs(std::cos(a)), std::sin(a)}),
                                  normalized({std::sin(a), -std::fabs(std::cos(a)), 0})}) {
      const OctDirection back = octahedral_decode(octahedral_encode(d));
      EXPECT_LT(angle_between(d, back), 1e-3f) << k;
    }
  }
}

TEST(Octahedral, WrappedBorderTexelsHoldTheDirectionsBeyondTheEdge) {
  // The direction just outside the square's edge, continued across the fold, is the
  // direction inside the wrapped texel.
  const int n = kDepthSide;
  for (int j = -1; j <= n; ++j)
    for (int i = -1; i <= n; ++i) {
      if (i >= 0 && i < n && j >= 0 && j < n) continue;
      const auto w = octahedral_wrap(i, j, n);
      ASSERT_GE(w[0], 0);
      ASSERT_LT(w[0], n);
      ASSERT_GE(w[1], 0);
      ASSERT_LT(w[1], n);
      // Point on the edge of texel (i, j) shared with the map, moved a hair into the map.
      const float fi = std::fmin(std::fmax(float(i) + 0.5f, 0.001f), float(n) - 0.001f);
      const float fj = std::fmin(std::fmax(float(j) + 0.5f, 0.001f), float(n) - 0.001f);
      const OctDirection edge = octahedral_decode(octahedral_coord(fi, fj, n));
      const OctDirection twin = octahedral_decode(octahedral_coord(w[0] + 0.5f, w[1] + 0.5f, n));
      // The twin's centre is within one texel's angular size of the edge point.
      EXPECT_LT(angle_between(edge, twin), 2.0f * 3.14159265f / float(n)) << i << " " << j;
    }
}
