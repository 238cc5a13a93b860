#include "probeforge/runtime/irradiance_sampler.h"

#include <cmath>

#include "irradiance_sampler_x86.h"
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
  const std::span<const fmt::ProbeShBand4> band4_rows =
      settings.sh_band4 ? world.chunk_band4(w.chunk) : std::span<const fmt::ProbeShBand4>{};
  if (band4_rows.size() == view.probes.size() && !band4_rows.empty()) {
    float band4[kShBand4Coefficients] = {};
    for (int i = 0; i < w.count; ++i) {
      const ProbeTap& tap = w.taps[std::size_t(i)];
      const float* c = band4_rows[tap.probe].luminance_coeff;
      for (int j = 0; j < kShBand4Coefficients; ++j) band4[j] += tap.weight * c[j];
    }
    out.rgb = sh_irradiance_band4(blended, band4, unit_or_up(normal));
    return out;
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

SampleFunction function_of(SamplerPath path) {
#if PROBEFORGE_SAMPLER_X86
  if (path == SamplerPath::avx512) return &sample_irradiance_avx512;
  if (path == SamplerPath::avx2) return &sample_irradiance_avx2;
#endif
  (void)path;
  return &sample_portable;
}

// What this processor has, asked once (irradiance_sampler_x86.cpp says what the fused paths
// do and how they agree with the portable one).
SamplerPath fastest_path() {
#if PROBEFORGE_SAMPLER_X86
  static const SamplerPath fastest = sampler_avx512_available() ? SamplerPath::avx512
                                     : sampler_avx2_available() ? SamplerPath::avx2
                                                                : SamplerPath::portable;
  return fastest;
#else
  return SamplerPath::portable;
#endif
}

SampleFunction sample_function(const ProbeWeightSettings& settings) { return function_of(sampler_path_used(settings)); }

}  // namespace

IrradianceSample sample_irradiance(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  sample_function(settings)(world, &position, &normal, 1, &out, settings);
  return out;
}

SamplerPath sampler_path_used(const ProbeWeightSettings& settings) {
  if (settings.irradiance_map) return SamplerPath::portable;  // the fused paths blend SH only
  const SamplerPath fastest = fastest_path();
  if (settings.path == SamplerPath::fastest) return fastest;
  // The one asked for if the processor has it, else the next slower one it has (the
  // enumerators after `portable` run in that order).
  return std::uint8_t(settings.path) <= std::uint8_t(fastest) ? settings.path : fastest;
}

const char* sampler_path_name(SamplerPath path) {
  switch (path) {
    case SamplerPath::portable: return "portable";
    case SamplerPath::avx2: return "avx2";
    case SamplerPath::avx512: return "avx512";
    case SamplerPath::fastest: break;
  }
  return "fastest";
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
