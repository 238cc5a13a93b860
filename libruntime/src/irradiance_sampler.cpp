#include "probeforge/runtime/irradiance_sampler.h"

#include <cmath>

#include "probeforge/runtime/probe_relight.h"

namespace probeforge::runtime {

IrradianceSample sample_irradiance(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  const ProbeWeights w = probe_weights(world, position, normal, settings);
  out.status = w.status;
  if (w.count == 0) return out;
  const float len = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  const std::array<float, 3> n = len > 0 ? std::array<float, 3>{normal[0] / len, normal[1] / len, normal[2] / len}
                                         : std::array<float, 3>{0, 1, 0};
  // Irradiance is linear in the SH: blend the taps' coefficients, then evaluate once.
  Sh9Rgb blended;
  bool any = false;
  for (int i = 0; i < w.count; ++i) {
    const ProbeTap& tap = w.taps[std::size_t(i)];
    const formats::ProbeSh* sh = world.probe_sh(tap.chunk, tap.probe);
    if (!sh) continue;
    any = true;
    for (int c = 0; c < kShCoefficients; ++c)
      for (int k = 0; k < 3; ++k) blended.c[std::size_t(c)][std::size_t(k)] += tap.weight * sh->coeff[c * 3 + k];
  }
  if (any) out.rgb = sh_irradiance(blended, n);
  return out;
}

void sample_irradiance_batch(const WorldSnapshot& world, const std::array<double, 3>* positions,
                             const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                             const ProbeWeightSettings& settings) {
  for (std::size_t i = 0; i < count; ++i) out[i] = sample_irradiance(world, positions[i], normals[i], settings);
}

}  // namespace probeforge::runtime
