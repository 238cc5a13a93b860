// Internal: the sampler's fused x86-64 paths (irradiance_sampler_x86.cpp), AVX2 + FMA and
// AVX-512, which irradiance_sampler.cpp chooses at run time by what the processor has.
#pragma once

#include <array>
#include <cstddef>

#include "probeforge/runtime/irradiance_sampler.h"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define PROBEFORGE_SAMPLER_X86 1

namespace probeforge::runtime {

bool sampler_avx2_available();    // AVX2 and FMA
bool sampler_avx512_available();  // AVX-512 F, VL, DQ and BW, with AVX2 and FMA
void sample_irradiance_avx2(const WorldSnapshot& world, const std::array<double, 3>* positions,
                            const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                            const ProbeWeightSettings& settings);
void sample_irradiance_avx512(const WorldSnapshot& world, const std::array<double, 3>* positions,
                              const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                              const ProbeWeightSettings& settings);

}  // namespace probeforge::runtime
#endif
