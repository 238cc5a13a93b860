#include "probeforge/formats/half.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace probeforge::formats;

// GCC's _Float16 is the reference: IEEE binary16 with round-to-nearest-even conversion.
TEST(Half, EveryHalfRoundTripsThroughFloatAndMatchesTheReference) {
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const float f = half_to_float(std::uint16_t(h));
    _Float16 ref;
    const std::uint16_t bits = std::uint16_t(h);
    std::memcpy(&ref, &bits, 2);
    if (std::isnan(float(ref))) {
      EXPECT_TRUE(std::isnan(f)) << h;
      EXPECT_TRUE(std::isnan(half_to_float(float_to_half(f))));
      continue;
    }
    EXPECT_EQ(f, float(ref)) << "half " << h;
    EXPECT_EQ(float_to_half(f), h) << "half " << h;
  }
}

TEST(Half, FloatToHalfRoundsLikeTheReference) {
  std::mt19937 rng(7);
  for (int i = 0; i < 2000000; ++i) {
    std::uint32_t bits = rng();
    float f;
    std::memcpy(&f, &bits, 4);
    if (std::isnan(f)) continue;
    const _Float16 ref = _Float16(f);
    std::uint16_t ref_bits;
    std::memcpy(&ref_bits, &ref, 2);
    ASSERT_EQ(float_to_half(f), ref_bits) << "float bits " << bits;
  }
  for (float f : {65504.0f, 65519.0f, 65520.0f, 1e-8f, 2.9802322e-08f, 5.9604645e-08f, 6.1035156e-05f})
    EXPECT_EQ(float_to_half(f), [&] { _Float16 r = _Float16(f); std::uint16_t b; std::memcpy(&b, &r, 2); return b; }()) << f;
}
