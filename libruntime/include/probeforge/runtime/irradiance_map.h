// A probe's irradiance map (PROBE_IRRADIANCE): a 16 x 16 octahedral map of the irradiance
// E(n) a surface with normal n would receive at the probe, computed from the probe's texel
// radiances by direct cosine convolution,
//   E(n_j) = sum_i L_i * max(0, n_j . d_i) * Omega_i
// (d_i, Omega_i: texel i's centre direction and exact solid angle; n_j: map texel j's centre),
// so it has none of L2 SH's truncation: a single bright direction no longer rings into the
// opposite hemisphere. The sampler reads it bilinearly, wrapping across the octahedral
// square's edges, when asked to (ProbeWeightSettings::irradiance_map) and the chunk has it.
#pragma once

#include <array>

#include "probeforge/formats/chunk.h"

namespace probeforge::runtime {

inline constexpr int kIrradianceMapSide = 16;

// 256 RGB radiances in, 256 RGB irradiances out (row by row, as the G-buffer's texels).
void irradiance_map_from_radiance(const float* radiance_rgb, float* irradiance_rgb);

// The map's bilinear irradiance for unit normal n (never negative).
std::array<float, 3> irradiance_map_lookup(const formats::ProbeIrradiance& map, const std::array<float, 3>& n);

}  // namespace probeforge::runtime
