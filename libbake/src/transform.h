// Private: 4x4 affine transforms (column-major, as glTF) and small vector helpers in double.
#pragma once

#include <array>
#include <cmath>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

using Transform = std::array<double, 16>;

inline Transform identity_transform() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

inline Transform multiply(const Transform& a, const Transform& b) {
  Transform r{};
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  return r;
}

// glTF's T * R * S with a unit quaternion (x, y, z, w); a non-unit quaternion is normalised.
inline Transform trs_transform(const std::array<double, 3>& t, std::array<double, 4> q, const std::array<double, 3>& s) {
  const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (len > 0)
    for (double& v : q) v /= len;
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w),     2 * (x * z - y * w),
                       2 * (x * y - z * w),     1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                       2 * (x * z + y * w),     2 * (y * z - x * w),     1 - 2 * (x * x + y * y)};
  Transform m = identity_transform();
  for (int c = 0; c < 3; ++c)
    for (int row = 0; row < 3; ++row) m[c * 4 + row] = r[c * 3 + row] * s[c];
  m[12] = t[0];
  m[13] = t[1];
  m[14] = t[2];
  return m;
}

inline Vec3d transform_point(const Transform& m, const Vec3d& p) {
  return {m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12], m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
          m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14]};
}

inline Vec3d transform_vector(const Transform& m, const Vec3d& v) {
  return {m[0] * v[0] + m[4] * v[1] + m[8] * v[2], m[1] * v[0] + m[5] * v[1] + m[9] * v[2],
          m[2] * v[0] + m[6] * v[1] + m[10] * v[2]};
}

inline double determinant3(const Transform& m) {
  return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
         m[8] * (m[1] * m[6] - m[5] * m[2]);
}

// The upper 3x3 of (M^-1)^T, for normals; the cofactor matrix, which differs from it only by
// the positive or negative factor det(M), and normals are normalised afterwards (the sign is
// fixed by multiplying with sign(det)).
inline Transform inverse_transpose3(const Transform& m) {
  Transform r = identity_transform();
  const double a = m[0], b = m[4], c = m[8], d = m[1], e = m[5], f = m[9], g = m[2], h = m[6], i = m[10];
  const double sign = determinant3(m) < 0 ? -1.0 : 1.0;
  const double cof[9] = {e * i - f * h, -(d * i - f * g), d * h - e * g, -(b * i - c * h), a * i - c * g,
                         -(a * h - b * g), b * f - c * e, -(a * f - c * d), a * e - b * d};
  // cof[row*3+col] is the cofactor C(row, col); (M^-1)^T = C / det.
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) r[col * 4 + row] = sign * cof[row * 3 + col];
  return r;
}

inline Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3d normalize(const Vec3d& v) {
  const double len = std::sqrt(dot(v, v));
  if (!(len > 0) || !std::isfinite(len)) return {0, 0, 0};
  return {v[0] / len, v[1] / len, v[2] / len};
}

}  // namespace probeforge::bake
