// The SubD vertex (the talk's "SubD Vertex 2.0", 12 bytes): what the tessellator writes per
// output vertex and a vertex shader (or the CPU reference) turns into a position by
// interpolating its base triangle. Layout, little-endian, FORMAT.md "SubD vertex":
//
//   bits  0 .. 23  base triangle index (up to 16,777,215 base triangles per draw)
//   bits 24 .. 35  u, barycentric weight of the base triangle's vertex 0, in 1/2048
//   bits 36 .. 47  v, barycentric weight of vertex 1, in 1/2048 (vertex 2: 1 - u - v)
//   bytes 6 .. 11  displacement x, y, z: int16, metres * 32767, so +/- 1 m
//
// Precision: a grid vertex of LOD L <= 11 sits at (x / 2^L, y / 2^L), a multiple of 1/2048,
// so every grid barycentric of every LOD (0 .. 7) is stored exactly. A morphed (fractional)
// barycentric is rounded to the nearest 1/2048: each weight moves by at most 1/4096, so a
// decoded position moves by at most (|p0 - p2| + |p1 - p2|) / 4096 from the exact one (under
// 1 mm for a 2 m base triangle). Displacement: within 1/65534 m of the value, clamped to
// +/- 1 m. Encoding keeps u + v <= 1 and never produces NaN (NaN input encodes as 0).
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace probeforge::formats {

struct SubdVertex {
  std::uint8_t bytes[12];
};
static_assert(sizeof(SubdVertex) == 12);

inline constexpr std::uint32_t kSubdBarycentricScale = 2048;
inline constexpr std::uint32_t kSubdMaxBaseTriangle = (1u << 24) - 1;

struct SubdVertexValue {
  std::uint32_t base_triangle = 0;
  float u = 0, v = 0;                     // barycentrics of base vertices 0 and 1
  std::array<float, 3> displacement_m{};  // within +/- 1 m
};

// std::lround's result (nearest, halves away from zero) for finite |x| < 2^31, inline: the
// tessellator encodes every output vertex with five of these, and the libm call was a
// tenth of its time. Exact: the truncation and x minus it are exact in double.
inline std::int32_t subd_round(double x) {
  std::int32_t t = std::int32_t(x);  // toward zero
  const double rest = x - double(t);
  if (rest >= 0.5) ++t;
  if (rest <= -0.5) --t;
  return t;
}

inline std::uint32_t subd_quantize_barycentric(float b) {
  if (!(b > 0)) return 0;  // NaN and negatives to 0
  if (b >= 1) return kSubdBarycentricScale;
  return std::uint32_t(subd_round(double(b) * kSubdBarycentricScale));
}

// Bits 0 .. 47 from the base triangle and the quantized barycentrics u, w (each at most
// kSubdBarycentricScale); w is lowered where rounding took u + w past the triangle.
inline std::uint64_t subd_barycentric_bits(std::uint32_t base_triangle, std::uint32_t u, std::uint32_t w) {
  if (u + w > kSubdBarycentricScale) w = kSubdBarycentricScale - u;
  return std::uint64_t(base_triangle & kSubdMaxBaseTriangle) | (std::uint64_t(u) << 24) | (std::uint64_t(w) << 36);
}

// The displacement's int16: metres clamped to +/- 1 (NaN to 0), times 32767, rounded.
inline std::uint16_t subd_quantize_displacement(float d) {
  if (!(d == d)) d = 0;
  d = std::min(std::max(d, -1.0f), 1.0f);
  return std::uint16_t(std::int16_t(subd_round(double(d) * 32767.0)));
}

inline SubdVertex encode_subd_vertex(const SubdVertexValue& v) {
  const std::uint64_t low =
      subd_barycentric_bits(v.base_triangle, subd_quantize_barycentric(v.u), subd_quantize_barycentric(v.v)) |
      (std::uint64_t(subd_quantize_displacement(v.displacement_m[0])) << 48);
  const std::uint32_t high = std::uint32_t(subd_quantize_displacement(v.displacement_m[1])) |
                             (std::uint32_t(subd_quantize_displacement(v.displacement_m[2])) << 16);
  // Little-endian bytes: two stores where the byte loop took twelve.
  SubdVertex out;
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(out.bytes, &low, 8);
    std::memcpy(out.bytes + 8, &high, 4);
  } else {
    for (int i = 0; i < 8; ++i) out.bytes[i] = std::uint8_t(low >> (8 * i));
    for (int i = 0; i < 4; ++i) out.bytes[8 + i] = std::uint8_t(high >> (8 * i));
  }
  return out;
}

inline SubdVertexValue decode_subd_vertex(const SubdVertex& s) {
  std::uint64_t low = 0;
  std::uint32_t high = 0;
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(&low, s.bytes, 8);
    std::memcpy(&high, s.bytes + 8, 4);
  } else {
    for (int i = 0; i < 8; ++i) low |= std::uint64_t(s.bytes[i]) << (8 * i);
    for (int i = 0; i < 4; ++i) high |= std::uint32_t(s.bytes[8 + i]) << (8 * i);
  }
  SubdVertexValue v;
  v.base_triangle = std::uint32_t(low & kSubdMaxBaseTriangle);
  v.u = float((low >> 24) & 0xFFF) / float(kSubdBarycentricScale);
  v.v = float((low >> 36) & 0xFFF) / float(kSubdBarycentricScale);
  const std::uint16_t q[3] = {std::uint16_t(low >> 48), std::uint16_t(high), std::uint16_t(high >> 16)};
  for (int a = 0; a < 3; ++a) v.displacement_m[std::size_t(a)] = float(std::int16_t(q[a])) / 32767.0f;
  return v;
}

}  // namespace probeforge::formats
