// Real L2 spherical harmonics (9 coefficients per colour channel) for probe lighting: the
// basis, projection of radiance, cosine-convolved irradiance, and de-ringing.
//
// Basis (unit direction d = (x, y, z), +Y up; the usual real SH with the constants of
// Ramamoorthi and Hanrahan 2001, "An Efficient Representation for Irradiance Environment
// Maps"):
//   Y0 = 0.282095                       Y4 = 1.092548 x y
//   Y1 = 0.488603 y                     Y5 = 1.092548 y z
//   Y2 = 0.488603 z                     Y6 = 0.315392 (3 z^2 - 1)
//   Y3 = 0.488603 x                     Y7 = 1.092548 x z
//                                       Y8 = 0.546274 (x^2 - y^2)
// Irradiance from radiance coefficients L_lm: E(n) = sum_l A_l sum_m L_lm Y_lm(n) with
// A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4 (the clamped-cosine kernel's bands).
//
// L2 truncation: the exact kernel has more bands, so a single direction (a delta light, or
// a very bright texel) of irradiance E comes out as E (1/4 + c/2 + 5/32 (3 c^2 - 1)) with
// c = n . d instead of E max(0, c): at most 0.09375 E too high (at c = 0), 0.0625 E at c = 1
// and c = -1 (tested). Smooth light (skies, bounce light) is far more accurate.
#pragma once

#include <array>
#include <cmath>

namespace probeforge::runtime {

inline constexpr int kShCoefficients = 9;

struct Sh9Rgb {
  std::array<std::array<float, 3>, kShCoefficients> c{};  // c[i][channel]
};

inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float kShBandKernel[3] = {kPi, 2.0f * kPi / 3.0f, kPi / 4.0f};
inline constexpr int kShBandOf[kShCoefficients] = {0, 1, 1, 1, 2, 2, 2, 2, 2};

inline void sh_basis(const std::array<float, 3>& d, float out[kShCoefficients]) {
  const float x = d[0], y = d[1], z = d[2];
  out[0] = 0.282094792f;
  out[1] = 0.488602512f * y;
  out[2] = 0.488602512f * z;
  out[3] = 0.488602512f * x;
  out[4] = 1.092548431f * x * y;
  out[5] = 1.092548431f * y * z;
  out[6] = 0.315391565f * (3.0f * z * z - 1.0f);
  out[7] = 1.092548431f * x * z;
  out[8] = 0.546274215f * (x * x - y * y);
}

// Irradiance for surface normal n (unit) from radiance coefficients; not clamped.
inline std::array<float, 3> sh_irradiance_unclamped(const Sh9Rgb& sh, const std::array<float, 3>& n) {
  float y[kShCoefficients];
  sh_basis(n, y);
  std::array<float, 3> e{0, 0, 0};
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) e[k] += kShBandKernel[kShBandOf[i]] * sh.c[i][k] * y[i];
  return e;
}

// Irradiance for surface normal n, never negative: what samplers return.
inline std::array<float, 3> sh_irradiance(const Sh9Rgb& sh, const std::array<float, 3>& n) {
  std::array<float, 3> e = sh_irradiance_unclamped(sh, n);
  for (float& v : e) v = std::fmax(v, 0.0f);
  return e;
}

// Adds a directional source of irradiance `e` (on a surface facing it) from unit direction
// d: its radiance coefficients are e * Y_lm(d).
inline void sh_add_directional(Sh9Rgb& sh, const std::array<float, 3>& d, const std::array<float, 3>& e) {
  float y[kShCoefficients];
  sh_basis(d, y);
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) sh.c[i][k] += e[k] * y[i];
}

// The dominant light of a probe (FORMAT.md, PROBE_DOMINANT_LIGHT): the luminance-weighted
// L1 direction, and the least-squares colour of a directional source along it.
void sh_dominant_light(const Sh9Rgb& sh, std::array<float, 3>& direction, std::array<float, 3>& rgb);

// De-ringing: scales bands 1 and 2 of each channel by (1 - t) and (1 - t)^2 with the
// smallest t in {0, 1/16, ..., 1} that leaves the irradiance non-negative in every direction
// of a 32 x 32 octahedral grid (t = 1 leaves the constant band, which is never negative for
// non-negative light). Returns the t used for the worst channel.
float sh_dering(Sh9Rgb& sh);

}  // namespace probeforge::runtime
