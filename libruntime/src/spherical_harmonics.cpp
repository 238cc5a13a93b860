#include "probeforge/runtime/spherical_harmonics.h"

#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {

void sh_dominant_light(const Sh9Rgb& sh, std::array<float, 3>& direction, std::array<float, 3>& rgb) {
  auto lum = [&](int i) { return 0.2126f * sh.c[i][0] + 0.7152f * sh.c[i][1] + 0.0722f * sh.c[i][2]; };
  std::array<float, 3> d{lum(3), lum(1), lum(2)};  // Y3 ~ x, Y1 ~ y, Y2 ~ z
  const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  direction = len > 0 ? std::array<float, 3>{d[0] / len, d[1] / len, d[2] / len} : std::array<float, 3>{0, 1, 0};
  float y[kShCoefficients];
  sh_basis(direction, y);
  float yy = 0;
  for (float v : y) yy += v * v;
  for (int k = 0; k < 3; ++k) {
    float dot = 0;
    for (int i = 0; i < kShCoefficients; ++i) dot += sh.c[i][k] * y[i];
    rgb[k] = dot / yy;
  }
}

namespace {

constexpr int kDeringGrid = 32;
constexpr int kDeringDirections = kDeringGrid * kDeringGrid;

// An irradiance basis (each band's cosine kernel times its Y_lm) at each direction of the
// 32 x 32 octahedral grid, coefficient-major, worked out once: evaluating it per call was
// most of the de-ringing's time, and the de-ringing is in every relit probe (the bake lights
// each probe six times or more; 5% of oa_bases3's whole bake).
template <int N>
struct GridBasis {
  float w[N][kDeringDirections];
};

// `eval(d, y)` writes the N kernel-scaled basis values at direction d.
template <int N, typename Eval>
GridBasis<N> grid_basis(Eval eval) {
  GridBasis<N> b{};
  for (int j = 0; j < kDeringGrid; ++j)
    for (int i = 0; i < kDeringGrid; ++i) {
      const auto d = formats::octahedral_decode(formats::octahedral_coord(float(i) + 0.5f, float(j) + 0.5f, kDeringGrid));
      float y[N];
      eval(d, y);
      for (int c = 0; c < N; ++c) b.w[c][j * kDeringGrid + i] = y[c];
    }
  return b;
}

using DeringBasis = GridBasis<kShCoefficients>;
using Band4Basis = GridBasis<kShBand4Coefficients>;

const DeringBasis& dering_basis() {
  static const DeringBasis basis = grid_basis<kShCoefficients>([](const std::array<float, 3>& d, float* y) {
    sh_basis(d, y);
    for (int c = 0; c < kShCoefficients; ++c) y[c] *= kShBandKernel[kShBandOf[c]];
  });
  return basis;
}

const Band4Basis& band4_basis() {
  static const Band4Basis basis = grid_basis<kShBand4Coefficients>([](const std::array<float, 3>& d, float* y) {
    sh_band4_basis(d, y);
    for (int c = 0; c < kShBand4Coefficients; ++c) y[c] *= kShBand4Kernel;
  });
  return basis;
}

}  // namespace

float sh_band4_window(const Sh9Rgb& sh, float band4[kShBand4Coefficients]) {
  const DeringBasis& low = dering_basis();
  const Band4Basis& high = band4_basis();
  float l2[kDeringDirections], b4[kDeringDirections];
  float lum[kShCoefficients];
  for (int c = 0; c < kShCoefficients; ++c) lum[c] = 0.2126f * sh.c[c][0] + 0.7152f * sh.c[c][1] + 0.0722f * sh.c[c][2];
  for (int d = 0; d < kDeringDirections; ++d) {
    float e = 0, f = 0;
    for (int c = 0; c < kShCoefficients; ++c) e += low.w[c][d] * lum[c];
    for (int c = 0; c < kShBand4Coefficients; ++c) f += high.w[c][d] * band4[c];
    l2[d] = e;
    b4[d] = f;
  }
  float chosen = 0.0f;
  for (int step = 16; step > 0; --step) {
    const float s = float(step) / 16.0f;
    bool ok = true;  // a NaN fails, as a negative does
    // Where L2 alone reads below zero by rounding (its de-ringing is per channel), band 4
    // must not take it lower.
    for (int d = 0; d < kDeringDirections; ++d) ok &= l2[d] + s * b4[d] >= std::fmin(l2[d], 0.0f);
    if (ok) {
      chosen = s;
      break;
    }
  }
  for (int c = 0; c < kShBand4Coefficients; ++c) band4[c] *= chosen;
  return chosen;
}

float sh_dering(Sh9Rgb& sh) {
  const DeringBasis& basis = dering_basis();
  float worst_t = 0;
  for (int k = 0; k < 3; ++k) {
    // Each direction's irradiance by band: e(t) = band0 + (1 - t) band1 + (1 - t)^2 band2.
    // (Multiplying every coefficient by a power of two scales every sum exactly, so the
    // chosen t, and linearity in the light, are kept.)
    float band0[kDeringDirections], band1[kDeringDirections], band2[kDeringDirections];
    for (int d = 0; d < kDeringDirections; ++d) {
      band0[d] = basis.w[0][d] * sh.c[0][k];
      band1[d] = basis.w[1][d] * sh.c[1][k] + basis.w[2][d] * sh.c[2][k] + basis.w[3][d] * sh.c[3][k];
      band2[d] = basis.w[4][d] * sh.c[4][k] + basis.w[5][d] * sh.c[5][k] + basis.w[6][d] * sh.c[6][k] +
                 basis.w[7][d] * sh.c[7][k] + basis.w[8][d] * sh.c[8][k];
    }
    float chosen = 1.0f;
    for (int step = 0; step <= 16; ++step) {
      const float t = float(step) / 16.0f, s1 = 1.0f - t, s2 = s1 * s1;
      bool ok = true;  // a NaN fails, as a negative does
      for (int d = 0; d < kDeringDirections; ++d) ok &= band0[d] + s1 * band1[d] + s2 * band2[d] >= 0.0f;
      if (ok) {
        chosen = t;
        break;
      }
    }
    const float s1 = 1.0f - chosen, s2 = s1 * s1;
    for (int c = 1; c < kShCoefficients; ++c) sh.c[c][k] *= kShBandOf[c] == 1 ? s1 : s2;
    worst_t = std::fmax(worst_t, chosen);
  }
  return worst_t;
}

}  // namespace probeforge::runtime
