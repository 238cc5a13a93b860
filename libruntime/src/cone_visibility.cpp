#include "probeforge/runtime/cone_visibility.h"

#include <algorithm>
#include <cmath>

namespace probeforge::runtime {
namespace {

constexpr double kPiD = 3.14159265358979323846;

double dot3(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2];
}

double cap_solid_angle(double cos_half) { return 2 * kPiD * (1 - std::clamp(cos_half, -1.0, 1.0)); }

}  // namespace

float cone_visibility(const std::array<float, 3>& cone_dir, float cone_cos, const std::array<float, 3>& test_dir,
                      float falloff_range) {
  const double relative = dot3(cone_dir, test_dir);
  if (!(falloff_range > 0)) return relative >= double(cone_cos) ? 1.0f : 0.0f;
  const double occlusion = (double(cone_cos) - relative) / double(falloff_range);
  const double v = 1 - std::clamp(occlusion, 0.0, 1.0);
  return std::isfinite(v) ? float(v) : 0.0f;
}

std::array<float, 3> sh_irradiance_in_cone(const Sh9Rgb& sh, const std::array<float, 3>& d, float cone_cos) {
  const double c = std::clamp(double(cone_cos), 0.0, 1.0), c2 = c * c;
  const double a[3] = {kPiD * (1 - c2), 2 * kPiD * (1 - c2 * c) / 3, kPiD * (1 + 2 * c2 - 3 * c2 * c2) / 4};
  float y[kShCoefficients];
  sh_basis(d, y);
  std::array<float, 3> e{0, 0, 0};
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) e[std::size_t(k)] += float(a[kShBandOf[i]] * sh.c[std::size_t(i)][std::size_t(k)] * y[i]);
  for (float& v : e) v = std::fmax(0.0f, v);
  return e;
}

double cone_overlap_solid_angle(const std::array<float, 3>& dir_a, float cos_a, const std::array<float, 3>& dir_b,
                                float cos_b) {
  const double ta = std::acos(std::clamp(double(cos_a), -1.0, 1.0)), tb = std::acos(std::clamp(double(cos_b), -1.0, 1.0));
  const double g = std::acos(std::clamp(dot3(dir_a, dir_b), -1.0, 1.0));
  if (g >= ta + tb) return 0;                                                  // apart
  if (g <= std::fabs(ta - tb)) return cap_solid_angle(std::cos(std::min(ta, tb)));  // one inside the other
  if (ta + tb >= 2 * kPiD - g) {
    // Both caps together wrap round past the far side: overlap = sum - whole sphere.
    return cap_solid_angle(std::cos(ta)) + cap_solid_angle(std::cos(tb)) - 4 * kPiD;
  }
  // Two intersecting caps (Tovchigrechko and Vakser 2001; Mazonka 2012, eq. 48).
  const double ca = std::cos(ta), sa = std::sin(ta), cb = std::cos(tb), sb = std::sin(tb), cg = std::cos(g), sg = std::sin(g);
  auto acos_c = [](double x) { return std::acos(std::clamp(x, -1.0, 1.0)); };
  const double omega = 2 * (kPiD - acos_c((cg - ca * cb) / (sa * sb)) - acos_c((cb - cg * ca) / (sg * sa)) * ca -
                            acos_c((ca - cg * cb) / (sg * sb)) * cb);
  return std::clamp(omega, 0.0, cap_solid_angle(std::cos(std::min(ta, tb))));
}

float specular_occlusion(const std::array<float, 3>& cone_dir, float cone_cos, const std::array<float, 3>& reflect_dir,
                         float specular_cos) {
  const double lobe = cap_solid_angle(specular_cos);
  if (!(lobe > 0)) return cone_visibility(cone_dir, cone_cos, reflect_dir, 0.0f);  // a mirror: a single direction
  const double v = cone_overlap_solid_angle(cone_dir, cone_cos, reflect_dir, specular_cos) / lobe;
  return std::isfinite(v) ? float(std::clamp(v, 0.0, 1.0)) : 0.0f;
}

}  // namespace probeforge::runtime
