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

// Band l = 4 (PROBE_SH_BAND4, luminance only), for the irradiance beyond L2: the cosine
// kernel's l = 3 term is zero, so l = 4 is the next one, A_4 = -pi / 24. Basis with z as the
// polar axis as above, m = -4 .. 4 (the usual real SH; orthonormality and the kernel are
// tested numerically):
//   Y(-4) = 2.503343 x y (x^2 - y^2)        Y(0) = 0.105786 (35 z^4 - 30 z^2 + 3)
//   Y(-3) = 1.770131 y z (3 x^2 - y^2)      Y(1) = 0.669046 x z (7 z^2 - 3)
//   Y(-2) = 0.946175 x y (7 z^2 - 1)        Y(2) = 0.473087 (x^2 - y^2) (7 z^2 - 1)
//   Y(-1) = 0.669046 y z (7 z^2 - 3)        Y(3) = 1.770131 x z (x^2 - 3 y^2)
//                                           Y(4) = 0.625836 (x^2 (x^2 - 3 y^2) - y^2 (3 x^2 - y^2))
// With it a single direction of irradiance E reads E (1/4 + c/2 + 5/32 (3 c^2 - 1) - 3/256
// (35 c^4 - 30 c^2 + 3)): at most 0.0586 E too high (at c = 0; L2: 0.0938) and 0.0313 E too
// low (at c = -1, where it goes negative and sh_band4_window() steps in; L2: 0.0396 at c =
// -0.53) (tested).
inline constexpr int kShBand4Coefficients = 9;
inline constexpr float kShBand4Kernel = -kPi / 24.0f;

inline void sh_band4_basis(const std::array<float, 3>& d, float out[kShBand4Coefficients]) {
  const float x = d[0], y = d[1], z = d[2], x2 = x * x, y2 = y * y, z2 = z * z;
  out[0] = 2.503342942f * x * y * (x2 - y2);
  out[1] = 1.770130769f * y * z * (3.0f * x2 - y2);
  out[2] = 0.946174696f * x * y * (7.0f * z2 - 1.0f);
  out[3] = 0.669046544f * y * z * (7.0f * z2 - 3.0f);
  out[4] = 0.105785547f * (35.0f * z2 * z2 - 30.0f * z2 + 3.0f);
  out[5] = 0.669046544f * x * z * (7.0f * z2 - 3.0f);
  out[6] = 0.473087348f * (x2 - y2) * (7.0f * z2 - 1.0f);
  out[7] = 1.770130769f * x * z * (x2 - 3.0f * y2);
  out[8] = 0.625835735f * (x2 * (x2 - 3.0f * y2) - y2 * (3.0f * x2 - y2));
}

// Irradiance for normal n (unit) with the luminance band 4 added: the band's luminance
// irradiance, coloured as the constant band is, on top of the L2 irradiance; not negative.
inline std::array<float, 3> sh_irradiance_band4(const Sh9Rgb& sh, const float band4[kShBand4Coefficients],
                                                const std::array<float, 3>& n) {
  std::array<float, 3> e = sh_irradiance_unclamped(sh, n);
  float y[kShBand4Coefficients];
  sh_band4_basis(n, y);
  float extra = 0;
  for (int i = 0; i < kShBand4Coefficients; ++i) extra += band4[i] * y[i];
  extra *= kShBand4Kernel;
  const float l0 = 0.2126f * sh.c[0][0] + 0.7152f * sh.c[0][1] + 0.0722f * sh.c[0][2];
  if (l0 > 0)
    for (int k = 0; k < 3; ++k) e[k] += extra * (sh.c[0][k] / l0);
  for (float& v : e) v = std::fmax(v, 0.0f);
  return e;
}

// Windows band 4 against the (de-rung) L2 SH: scales it by the largest s in {1, 15/16, ...,
// 0} for which the luminance irradiance with it is non-negative on the de-ringing's 32 x 32
// grid, as sh_dering() does for L2. Returns s. (Scaling the light by a power of two scales
// every sum exactly: s, and linearity in the light, are kept.)
float sh_band4_window(const Sh9Rgb& sh, float band4[kShBand4Coefficients]);

// The dominant light of a probe (FORMAT.md, PROBE_DOMINANT_LIGHT): the luminance-weighted
// L1 direction, and the least-squares colour of a directional source along it.
void sh_dominant_light(const Sh9Rgb& sh, std::array<float, 3>& direction, std::array<float, 3>& rgb);

// De-ringing: scales bands 1 and 2 of each channel by (1 - t) and (1 - t)^2 with the
// smallest t in {0, 1/16, ..., 1} that leaves the irradiance non-negative in every direction
// of a 32 x 32 octahedral grid (t = 1 leaves the constant band, which is never negative for
// non-negative light). Returns the t used for the worst channel.
float sh_dering(Sh9Rgb& sh);

}  // namespace probeforge::runtime
