// Internal: the sampler's AVX2 path (irradiance_sampler_avx2.cpp), which
// irradiance_sampler.cpp chooses at run time where the processor has AVX2 and FMA.
#pragma once

#include <array>
#include <cstddef>

#include "probeforge/runtime/irradiance_sampler.h"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define PROBEFORGE_SAMPLER_AVX2 1

namespace probeforge::runtime {

bool sampler_avx2_available();
void sample_irradiance_avx2(const WorldSnapshot& world, const std::array<double, 3>* positions,
                            const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                            const ProbeWeightSettings& settings);

}  // namespace probeforge::runtime
#endif
