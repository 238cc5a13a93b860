// The 12-byte SubD vertex: every grid barycentric of every LOD exact, the documented bound
// for morphed (fractional) ones, displacement precision and clamping, and hostile values.
#include "probeforge/formats/subd_vertex.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace probeforge::formats;

TEST(SubdVertex, EveryGridBarycentricOfEveryLodIsExact) {
  for (std::uint32_t lod = 0; lod <= 7; ++lod) {
    const std::uint32_t n = 1u << lod;
    for (std::uint32_t y = 0; y <= n; ++y)
      for (std::uint32_t x = 0; x + y <= n; ++x) {
        SubdVertexValue v;
        v.base_triangle = 123456 + x;
        v.u = float(x) / float(n);
        v.v = float(y) / float(n);
        const SubdVertexValue d = decode_subd_vertex(encode_subd_vertex(v));
        ASSERT_EQ(d.u, v.u) << lod;
        ASSERT_EQ(d.v, v.v) << lod;
        ASSERT_EQ(d.base_triangle, v.base_triangle);
      }
  }
}

TEST(SubdVertex, MorphedPositionsDecodeWithinTheDocumentedBound) {
  // A 2 m (equilateral) base triangle, random fractional barycentrics: the decoded position
  // is within (|p0 - p2| + |p1 - p2|) / 4096 of the exact one.
  const double p[3][3] = {{0, 0, 0}, {2, 0, 0}, {1, 0, std::sqrt(3.0)}};
  const double bound = (std::hypot(p[0][0] - p[2][0], p[0][2] - p[2][2]) + std::hypot(p[1][0] - p[2][0], p[1][2] - p[2][2])) / 4096;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> r(0, 1);
  double worst = 0;
  for (int i = 0; i < 100000; ++i) {
    float u = r(rng), v = r(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const SubdVertexValue d = decode_subd_vertex(encode_subd_vertex({7, u, v, {}}));
    EXPECT_LE(d.u + d.v, 1.0f);
    double err2 = 0;
    for (int a = 0; a < 3; ++a) {
      const double exact = u * p[0][a] + v * p[1][a] + (1 - u - v) * p[2][a];
      const double got = d.u * p[0][a] + d.v * p[1][a] + (1 - d.u - d.v) * p[2][a];
      err2 += (exact - got) * (exact - got);
    }
    worst = std::max(worst, std::sqrt(err2));
  }
  EXPECT_LE(worst, bound);
  EXPECT_LT(bound, 1e-3);  // under a millimetre
}

TEST(SubdVertex, DisplacementPrecisionClampAndHostileValues) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> r(-1, 1);
  for (int i = 0; i < 10000; ++i) {
    const std::array<float, 3> d{r(rng), r(rng), r(rng)};
    const SubdVertexValue out = decode_subd_vertex(encode_subd_vertex({0, 0.25f, 0.5f, d}));
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(out.displacement_m[std::size_t(a)], d[std::size_t(a)], 1.0 / 65534 + 1e-7);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const SubdVertexValue h = decode_subd_vertex(encode_subd_vertex({kSubdMaxBaseTriangle, nan, inf, {5, -inf, nan}}));
  EXPECT_EQ(h.base_triangle, kSubdMaxBaseTriangle);
  EXPECT_EQ(h.u, 0.0f);
  EXPECT_EQ(h.v, 1.0f);
  EXPECT_EQ(h.displacement_m[0], 1.0f);
  EXPECT_EQ(h.displacement_m[1], -1.0f);
  EXPECT_EQ(h.displacement_m[2], 0.0f);
  // Rounding both weights up may not leave the triangle.
  const SubdVertexValue e = decode_subd_vertex(encode_subd_vertex({0, 0.50012f, 0.49990f, {}}));
  EXPECT_LE(e.u + e.v, 1.0f);
}

// subd_round() stands in for std::lround in the encoder: the same integer for every float
// the encoder can scale, checked where rounding decides (64 floats either side of every
// half-integer of both scales) and at random values in between.
TEST(SubdVertex, InlineRoundingIsLroundAtEveryTieOfBothScales) {
  auto check = [](double scale, float f) {
    const double x = double(f) * scale;
    ASSERT_EQ(subd_round(x), std::lround(x)) << "float " << f << " scaled by " << scale;
  };
  for (double scale : {double(kSubdBarycentricScale), 32767.0}) {
    for (int k = -int(scale); k <= int(scale); ++k) {
      float f = float((k + 0.5) / scale);
      for (int i = 0; i < 64; ++i) f = std::nextafter(f, -2.0f);
      for (int i = 0; i < 128; ++i, f = std::nextafter(f, 2.0f)) check(scale, f);
    }
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> r(-1, 1);
    for (int i = 0; i < 200000; ++i) check(scale, r(rng));
  }
}

// The bytes FORMAT.md documents, whatever the host's byte order or how the encoder stores
// them: base triangle in bits 0 .. 23, u and v in 12 bits each, then the int16 displacements.
TEST(SubdVertex, BytesAreTheDocumentedLittleEndianLayout) {
  SubdVertexValue v;
  v.base_triangle = 0x123456;
  v.u = 3.0f / 2048;
  v.v = 5.0f / 2048;
  v.displacement_m = {1.0f, -1.0f, 0.5f};  // 32767, -32767, 16384 (16383.5 rounded away from zero)
  const SubdVertex s = encode_subd_vertex(v);
  const std::uint64_t bits = 0x123456u | (std::uint64_t(3) << 24) | (std::uint64_t(5) << 36);
  const std::uint8_t expect[12] = {std::uint8_t(bits), std::uint8_t(bits >> 8), std::uint8_t(bits >> 16),
                                   std::uint8_t(bits >> 24), std::uint8_t(bits >> 32), std::uint8_t(bits >> 40),
                                   0xFF, 0x7F, 0x01, 0x80, 0x00, 0x40};
  for (int i = 0; i < 12; ++i) EXPECT_EQ(s.bytes[i], expect[i]) << "byte " << i;
  const SubdVertexValue back = decode_subd_vertex(s);
  EXPECT_EQ(back.base_triangle, v.base_triangle);
  EXPECT_EQ(back.u, v.u);
  EXPECT_EQ(back.v, v.v);
  EXPECT_EQ(back.displacement_m[0], 1.0f);
  EXPECT_EQ(back.displacement_m[1], -1.0f);
  EXPECT_EQ(back.displacement_m[2], 16384.0f / 32767.0f);
}
