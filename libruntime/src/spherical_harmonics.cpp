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

float sh_dering(Sh9Rgb& sh) {
  constexpr int kGrid = 32;
  float worst_t = 0;
  for (int k = 0; k < 3; ++k) {
    float chosen = 1.0f;
    for (int step = 0; step <= 16; ++step) {
      const float t = float(step) / 16.0f, s1 = 1.0f - t, s2 = s1 * s1;
      bool ok = true;
      for (int j = 0; j < kGrid && ok; ++j)
        for (int i = 0; i < kGrid && ok; ++i) {
          const auto d = formats::octahedral_decode(formats::octahedral_coord(i + 0.5f, j + 0.5f, kGrid));
          float y[kShCoefficients];
          sh_basis(d, y);
          float e = 0;
          for (int c = 0; c < kShCoefficients; ++c) {
            const int band = kShBandOf[c];
            e += kShBandKernel[band] * sh.c[c][k] * y[c] * (band == 0 ? 1.0f : band == 1 ? s1 : s2);
          }
          ok = e >= 0.0f;
        }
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
