// Sampling irradiance: the probe weights of a position (probe_weights.h) applied to the
// probes' stored SH, evaluated for the surface normal and clamped at zero.
#pragma once

#include <array>
#include <cstddef>

#include "probeforge/runtime/probe_weights.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

struct IrradianceSample {
  std::array<float, 3> rgb{0, 0, 0};
  SampleStatus status = SampleStatus::outside;
};

// Chunks without PROBE_SH count as unlit (zero).
IrradianceSample sample_irradiance(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const std::array<float, 3>& normal, const ProbeWeightSettings& settings = {});

// The same computed through probe_weights() in plain C++: what sample_irradiance runs on a
// processor without AVX2 and FMA (or with settings.path = portable). Where it has them,
// sample_irradiance runs a fused path (the eight corners of a cell in one vector, points in
// blocks of 32; with AVX-512, two points a vector) that agrees with this one to float
// rounding and in every status (tested).
IrradianceSample sample_irradiance_portable(const WorldSnapshot& world, const std::array<double, 3>& position,
                                            const std::array<float, 3>& normal,
                                            const ProbeWeightSettings& settings = {});

// The path calls with these settings run on this processor (never `fastest`). Irradiance
// maps are read by the portable path only (band 4 by every path).
SamplerPath sampler_path_used(const ProbeWeightSettings& settings);
const char* sampler_path_name(SamplerPath path);  // "portable", "avx2", "avx512", "fastest"

// Arrays in, irradiance out; bit-identical to calling sample_irradiance once per point.
void sample_irradiance_batch(const WorldSnapshot& world, const std::array<double, 3>* positions,
                             const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                             const ProbeWeightSettings& settings = {});

}  // namespace probeforge::runtime
