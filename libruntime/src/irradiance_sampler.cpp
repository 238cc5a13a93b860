#include "probeforge/runtime/irradiance_sampler.h"

#include <cmath>

#include "irradiance_sampler_avx2.h"
#include "probeforge/runtime/irradiance_map.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

std::array<float, 3> unit_or_up(const std::array<float, 3>& normal) {
  const float len = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  return len > 0 ? std::array<float, 3>{normal[0] / len, normal[1] / len, normal[2] / len}
                 : std::array<float, 3>{0, 1, 0};
}

// The portable path: probe_weights(), then the blend.
IrradianceSample sample_from_weights(const WorldSnapshot& world, const std::array<double, 3>& position,
                                     const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  const ProbeWeights w = probe_weights(world, position, normal, settings);
  out.status = w.status;
  if (w.count == 0) return out;
  const fmt::ChunkView& view = w.chunk->view;
  if (settings.irradiance_map && view.irradiance.size() == view.probes.size() && !world.relit_sh.count(w.chunk)) {
    // Maps are stale once a relighter publishes SH for the chunk: then the SH.
    const std::array<float, 3> n = unit_or_up(normal);
    for (int i = 0; i < w.count; ++i) {
      const ProbeTap& tap = w.taps[std::size_t(i)];
      const std::array<float, 3> e = irradiance_map_lookup(view.irradiance[tap.probe], n);
      for (int k = 0; k < 3; ++k) out.rgb[std::size_t(k)] += tap.weight * e[std::size_t(k)];
    }
    return out;
  }
  const std::span<const fmt::ProbeSh> sh = world.chunk_sh(w.chunk);
  if (sh.size() != view.probes.size()) return out;  // a chunk without PROBE_SH: unlit
  // Irradiance is linear in the SH: blend the taps' coefficients, then evaluate once.
  Sh9Rgb blended;
  for (int i = 0; i < w.count; ++i) {
    const ProbeTap& tap = w.taps[std::size_t(i)];
    const float* c = sh[tap.probe].coeff;
    for (int j = 0; j < kShCoefficients; ++j)
      for (int k = 0; k < 3; ++k) blended.c[std::size_t(j)][std::size_t(k)] += tap.weight * c[j * 3 + k];
  }
  out.rgb = sh_irradiance(blended, unit_or_up(normal));
  return out;
}

using SampleFunction = void (*)(const WorldSnapshot&, const std::array<double, 3>*, const std::array<float, 3>*,
                                std::size_t, IrradianceSample*, const ProbeWeightSettings&);

void sample_portable(const WorldSnapshot& world, const std::array<double, 3>* positions,
                     const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                     const ProbeWeightSettings& settings) {
  for (std::size_t i = 0; i < count; ++i) out[i] = sample_from_weights(world, positions[i], normals[i], settings);
}

// Chosen once, by what this processor runs (irradiance_sampler_avx2.cpp says what the fast
// path does and how it agrees with this one).
SampleFunction sample_function(const ProbeWeightSettings& settings) {
  if (settings.irradiance_map) return &sample_portable;  // the fast path blends SH only
#if PROBEFORGE_SAMPLER_AVX2
  static const SampleFunction chosen = sampler_avx2_available() ? &sample_irradiance_avx2 : &sample_portable;
  return chosen;
#else
  return &sample_portable;
#endif
}

}  // namespace

IrradianceSample sample_irradiance(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  sample_function(settings)(world, &position, &normal, 1, &out, settings);
  return out;
}

IrradianceSample sample_irradiance_portable(const WorldSnapshot& world, const std::array<double, 3>& position,
                                            const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  return sample_from_weights(world, position, normal, settings);
}

void sample_irradiance_batch(const WorldSnapshot& world, const std::array<double, 3>* positions,
                             const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                             const ProbeWeightSettings& settings) {
  sample_function(settings)(world, positions, normals, count, out, settings);
}

}  // namespace probeforge::runtime
