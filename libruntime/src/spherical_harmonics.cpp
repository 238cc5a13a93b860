#include "probeforge/runtime/spherical_harmonics.h"

#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {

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
