// The octahedral map every per-probe direction table uses (G-buffer, depth, irradiance):
// a unit direction folded onto the octahedron |x| + |y| + |z| = 1 and unwrapped onto the
// square [-1, 1]^2. +Y (up) is the centre of the square, -Y its four corners, and the
// horizon the inner diamond |u| + |v| = 1. u follows x, v follows z on the upper half.
//
// Texel (i, j) of an N x N map covers u in [-1 + 2i/N, -1 + 2(i+1)/N], likewise v with j;
// rows are j, stored row after row. A bordered map stores (N + 2)^2 texels: stored texel
// (i + 1, j + 1) is map texel (i, j), and the one-texel border repeats the texel across the
// square's edge (octahedral_wrap), so a 2x2 filter never reads outside the stored map.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace probeforge::formats {

using OctDirection = std::array<float, 3>;
using OctCoord = std::array<float, 2>;

inline constexpr int kGBufferSide = 16;      // G-buffer texels per axis
inline constexpr int kDepthSide = 24;        // weighting depth map, texels per axis
inline constexpr int kDepthStoredSide = 26;  // with its one-texel border

// Any non-zero direction to [-1, 1]^2. Exact on poles and axes; never NaN for finite input.
inline OctCoord octahedral_encode(const OctDirection& d) {
  const float l1 = std::fabs(d[0]) + std::fabs(d[1]) + std::fabs(d[2]);
  if (!(l1 > 0.0f)) return {0.0f, 0.0f};  // the zero vector maps to +Y, by convention
  float u = d[0] / l1, v = d[2] / l1;
  if (d[1] < 0.0f) {
    const float fu = (1.0f - std::fabs(v)) * (u >= 0.0f ? 1.0f : -1.0f);
    const float fv = (1.0f - std::fabs(u)) * (v >= 0.0f ? 1.0f : -1.0f);
    u = fu;
    v = fv;
  }
  return {u, v};
}

// [-1, 1]^2 to a unit direction.
inline OctDirection octahedral_decode(const OctCoord& c) {
  float x = c[0], z = c[1];
  const float y = 1.0f - std::fabs(x) - std::fabs(z);
  if (y < 0.0f) {
    const float fx = (1.0f - std::fabs(z)) * (x >= 0.0f ? 1.0f : -1.0f);
    const float fz = (1.0f - std::fabs(x)) * (z >= 0.0f ? 1.0f : -1.0f);
    x = fx;
    z = fz;
  }
  const float len = std::sqrt(x * x + y * y + z * z);
  return {x / len, y / len, z / len};
}

// The texel of an N x N map that holds direction d (clamped into the map).
inline std::array<int, 2> octahedral_texel(const OctDirection& d, int n) {
  const OctCoord c = octahedral_encode(d);
  int i = int(std::floor((c[0] * 0.5f + 0.5f) * float(n)));
  int j = int(std::floor((c[1] * 0.5f + 0.5f) * float(n)));
  i = i < 0 ? 0 : (i >= n ? n - 1 : i);
  j = j < 0 ? 0 : (j >= n ? n - 1 : j);
  return {i, j};
}

// The square coordinate of a point (fi, fj) in texel units (0 .. N) of an N x N map.
inline OctCoord octahedral_coord(float fi, float fj, int n) {
  return {2.0f * fi / float(n) - 1.0f, 2.0f * fj / float(n) - 1.0f};
}

// Map texel (i, j), with i and j in -1 .. N, to the texel inside 0 .. N-1 that holds the
// same directions: crossing an edge of the square mirrors the other coordinate, crossing a
// corner goes to the opposite corner.
inline std::array<int, 2> octahedral_wrap(int i, int j, int n) {
  if (i < 0) { i = 0; j = n - 1 - j; }
  else if (i >= n) { i = n - 1; j = n - 1 - j; }
  if (j < 0) { j = 0; i = n - 1 - i; }
  else if (j >= n) { j = n - 1; i = n - 1 - i; }
  return {i, j};
}

}  // namespace probeforge::formats
