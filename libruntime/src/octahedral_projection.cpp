#include "probeforge/runtime/octahedral_projection.h"

#include <cmath>
#include <map>
#include <memory>
#include <mutex>

namespace probeforge::runtime {
namespace {

using Vec = std::array<double, 3>;

// The octahedral decode in double (formats/octahedral.h has the float one).
Vec decode(double u, double v) {
  double x = u, z = v;
  const double y = 1.0 - std::fabs(u) - std::fabs(v);
  if (y < 0) {
    x = (1.0 - std::fabs(v)) * (u >= 0 ? 1.0 : -1.0);
    z = (1.0 - std::fabs(u)) * (v >= 0 ? 1.0 : -1.0);
  }
  const double l = std::sqrt(x * x + y * y + z * z);
  return {x / l, y / l, z / l};
}

// Splits [u0,u1] x [v0,v1] (inside one quadrant) into two triangles along the diagonal on
// which |u| + |v| is constant, so neither triangle crosses the fold |u| + |v| = 1.
template <class F>
void for_each_triangle(double u0, double u1, double v0, double v1, F&& f) {
  const bool same_sign = (u0 + u1) * (v0 + v1) > 0;  // quadrants ++ and --: fold runs u + v = c
  const std::array<double, 2> p00{u0, v0}, p10{u1, v0}, p01{u0, v1}, p11{u1, v1};
  if (same_sign) {
    f(p10, p01, p00);
    f(p10, p11, p01);
  } else {
    f(p00, p11, p01);
    f(p00, p10, p11);
  }
}

}  // namespace

double spherical_triangle_area(const Vec& a, const Vec& b, const Vec& c) {
  const Vec bc{b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]};
  const double triple = a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2];
  const double ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const double bcd = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
  const double ca = c[0] * a[0] + c[1] * a[1] + c[2] * a[2];
  return 2.0 * std::atan2(std::fabs(triple), 1.0 + ab + bcd + ca);
}

double octahedral_rect_solid_angle(double u0, double u1, double v0, double v1) {
  double total = 0;
  for_each_triangle(u0, u1, v0, v1, [&](const auto& a, const auto& b, const auto& c) {
    total += spherical_triangle_area(decode(a[0], a[1]), decode(b[0], b[1]), decode(c[0], c[1]));
  });
  return total;
}

const OctahedralProjection& octahedral_projection(int side) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<OctahedralProjection>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[side];
  if (slot) return *slot;
  auto t = std::make_unique<OctahedralProjection>();
  t->side = side;
  t->solid_angle.resize(std::size_t(side) * std::size_t(side));
  t->basis_integral.resize(t->solid_angle.size());
  t->band4_integral.resize(t->solid_angle.size());
  constexpr int kSub = 8;
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      const std::size_t texel = std::size_t(j) * std::size_t(side) + std::size_t(i);
      const double u0 = -1.0 + 2.0 * i / side, v0 = -1.0 + 2.0 * j / side, du = 2.0 / side / kSub;
      t->solid_angle[texel] = octahedral_rect_solid_angle(u0, u0 + 2.0 / side, v0, v0 + 2.0 / side);
      std::array<double, kShCoefficients> integral{};
      std::array<double, kShBand4Coefficients> integral4{};
      for (int sj = 0; sj < kSub; ++sj)
        for (int si = 0; si < kSub; ++si) {
          const double a0 = u0 + si * du, b0 = v0 + sj * du;
          for_each_triangle(a0, a0 + du, b0, b0 + du, [&](const auto& a, const auto& b, const auto& c) {
            const Vec da = decode(a[0], a[1]), db = decode(b[0], b[1]), dc = decode(c[0], c[1]);
            const double w = spherical_triangle_area(da, db, dc);
            Vec m{da[0] + db[0] + dc[0], da[1] + db[1] + dc[1], da[2] + db[2] + dc[2]};
            const double l = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
            const double x = m[0] / l, y = m[1] / l, z = m[2] / l;
            const double basis[kShCoefficients] = {0.28209479177387814,
                                                   0.4886025119029199 * y,
                                                   0.4886025119029199 * z,
                                                   0.4886025119029199 * x,
                                                   1.0925484305920792 * x * y,
                                                   1.0925484305920792 * y * z,
                                                   0.31539156525252005 * (3 * z * z - 1),
                                                   1.0925484305920792 * x * z,
                                                   0.5462742152960396 * (x * x - y * y)};
            for (int k = 0; k < kShCoefficients; ++k) integral[std::size_t(k)] += w * basis[k];
            const double x2 = x * x, y2 = y * y, z2 = z * z;
            const double band4[kShBand4Coefficients] = {2.5033429417967046 * x * y * (x2 - y2),
                                                        1.7701307697799304 * y * z * (3 * x2 - y2),
                                                        0.9461746957575601 * x * y * (7 * z2 - 1),
                                                        0.6690465435572892 * y * z * (7 * z2 - 3),
                                                        0.10578554691520431 * (35 * z2 * z2 - 30 * z2 + 3),
                                                        0.6690465435572892 * x * z * (7 * z2 - 3),
                                                        0.47308734787878004 * (x2 - y2) * (7 * z2 - 1),
                                                        1.7701307697799304 * x * z * (x2 - 3 * y2),
                                                        0.6258357354491761 * (x2 * (x2 - 3 * y2) - y2 * (3 * x2 - y2))};
            for (int k = 0; k < kShBand4Coefficients; ++k) integral4[std::size_t(k)] += w * band4[k];
          });
        }
      // The constant band integrates exactly: rescale so it matches the exact solid angle.
      t->basis_integral[texel] = integral;
      t->band4_integral[texel] = integral4;
      t->basis_integral[texel][0] = 0.28209479177387814 * t->solid_angle[texel];
    }
  // Band 4 integrates to zero over the sphere; what the pieces' midpoint rule leaves (3e-4
  // of a texel's) is given back in proportion to solid angle, so a constant radiance has no
  // band 4, as it has no band 1 or 2.
  std::array<double, kShBand4Coefficients> residual{};
  for (const auto& integral : t->band4_integral)
    for (int k = 0; k < kShBand4Coefficients; ++k) residual[std::size_t(k)] += integral[std::size_t(k)];
  for (std::size_t texel = 0; texel < t->band4_integral.size(); ++texel)
    for (int k = 0; k < kShBand4Coefficients; ++k)
      t->band4_integral[texel][std::size_t(k)] -=
          residual[std::size_t(k)] * t->solid_angle[texel] / (4 * 3.14159265358979323846);
  slot = std::move(t);
  return *slot;
}

Sh9Rgb project_texels(const OctahedralProjection& table, const float* radiance_rgb) {
  double acc[kShCoefficients][3] = {};
  const std::size_t n = table.solid_angle.size();
  for (std::size_t t = 0; t < n; ++t)
    for (int i = 0; i < kShCoefficients; ++i)
      for (int k = 0; k < 3; ++k) acc[i][k] += double(radiance_rgb[t * 3 + std::size_t(k)]) * table.basis_integral[t][std::size_t(i)];
  Sh9Rgb sh;
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) sh.c[std::size_t(i)][std::size_t(k)] = float(acc[i][k]);
  return sh;
}

void project_texels_band4(const OctahedralProjection& table, const float* radiance_rgb,
                          float band4[kShBand4Coefficients]) {
  double acc[kShBand4Coefficients] = {};
  const std::size_t n = table.solid_angle.size();
  for (std::size_t t = 0; t < n; ++t) {
    const double lum = 0.2126 * double(radiance_rgb[t * 3]) + 0.7152 * double(radiance_rgb[t * 3 + 1]) +
                       0.0722 * double(radiance_rgb[t * 3 + 2]);
    for (int i = 0; i < kShBand4Coefficients; ++i) acc[i] += lum * table.band4_integral[t][std::size_t(i)];
  }
  for (int i = 0; i < kShBand4Coefficients; ++i) band4[i] = float(acc[i]);
}

}  // namespace probeforge::runtime
