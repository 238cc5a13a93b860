#include "probeforge/formats/half.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace probeforge::formats;

namespace {

// Reference decoder straight from the IEEE 754 definition, in double.
double reference_half_value(std::uint16_t h) {
  const int sign = (h >> 15) ? -1 : 1, exp = (h >> 10) & 31, mant = h & 1023;
  if (exp == 31) return mant ? std::nan("") : sign * INFINITY;
  if (exp == 0) return sign * std::ldexp(double(mant), -24);
  return sign * std::ldexp(double(1024 + mant), exp - 25);
}

// Reference encoder: the nearest half by binary search over the (monotone) positive
// encodings, ties to the even encoding; beyond 65504 + half an ulp, infinity.
std::uint16_t reference_float_to_half(float f) {
  const double a = std::fabs(double(f));
  const std::uint16_t sign = std::signbit(f) ? 0x8000 : 0;
  if (a >= 65520.0) return sign | 0x7C00;
  std::uint16_t lo = 0, hi = 0x7BFF;
  while (hi - lo > 1) {
    const std::uint16_t mid = std::uint16_t((lo + hi) / 2);
    (reference_half_value(mid) <= a ? lo : hi) = mid;
  }
  const double dlo = a - reference_half_value(lo), dhi = reference_half_value(hi) - a;
  std::uint16_t best = dlo < dhi ? lo : dhi < dlo ? hi : ((lo & 1) ? hi : lo);
  if (a >= reference_half_value(0x7BFF)) best = 0x7BFF;
  return std::uint16_t(sign | best);
}

}  // namespace

TEST(Half, EveryHalfDecodesExactlyAndRoundTrips) {
  for (std::uint32_t h = 0; h < 65536; ++h) {
    const float f = half_to_float(std::uint16_t(h));
    const double want = reference_half_value(std::uint16_t(h));
    if (std::isnan(want)) {
      EXPECT_TRUE(std::isnan(f)) << h;
      EXPECT_TRUE(std::isnan(half_to_float(float_to_half(f))));
      continue;
    }
    EXPECT_EQ(double(f), want) << "half " << h;
    EXPECT_EQ(float_to_half(f), h) << "half " << h;
  }
}

TEST(Half, FloatToHalfRoundsToNearestEven) {
  std::mt19937 rng(7);
  for (int i = 0; i < 300000; ++i) {
    const std::uint32_t bits = rng();
    float f;
    std::memcpy(&f, &bits, 4);
    if (std::isnan(f) || std::isinf(f)) continue;
    ASSERT_EQ(float_to_half(f), reference_float_to_half(f)) << "float bits " << bits;
  }
  // Ties and edges: halfway between halves, the subnormal range, overflow.
  for (float f : {65504.0f, 65519.0f, 65520.0f, 1e-8f, 2.9802322e-08f, 5.9604645e-08f, 8.940697e-08f,
                  6.1035156e-05f, 1.0f + 1.0f / 2048.0f, 1.0f + 3.0f / 2048.0f, 2049.0f, 2051.0f})
    EXPECT_EQ(float_to_half(f), reference_float_to_half(f)) << f;
}
