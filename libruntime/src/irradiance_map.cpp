#include "probeforge/runtime/irradiance_map.h"

#include <cmath>
#include <vector>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

namespace probeforge::runtime {
namespace {

constexpr int kTexels = kIrradianceMapSide * kIrradianceMapSide;

// kernel[j * 256 + i] = max(0, n_j . d_i) * Omega_i, built once.
const std::vector<float>& convolution_kernel() {
  static const std::vector<float> kernel = [] {
    const OctahedralProjection& proj = octahedral_projection(kIrradianceMapSide);
    std::vector<std::array<float, 3>> dir(kTexels);
    for (int t = 0; t < kTexels; ++t)
      dir[std::size_t(t)] = formats::octahedral_decode(formats::octahedral_coord(
          float(t % kIrradianceMapSide) + 0.5f, float(t / kIrradianceMapSide) + 0.5f, kIrradianceMapSide));
    std::vector<float> k(std::size_t(kTexels) * kTexels);
    for (int j = 0; j < kTexels; ++j)
      for (int i = 0; i < kTexels; ++i) {
        const auto& a = dir[std::size_t(j)];
        const auto& b = dir[std::size_t(i)];
        const double c = double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2];
        k[std::size_t(j) * kTexels + std::size_t(i)] = c > 0 ? float(c * proj.solid_angle[std::size_t(i)]) : 0.0f;
      }
    return k;
  }();
  return kernel;
}

}  // namespace

void irradiance_map_from_radiance(const float* radiance_rgb, float* irradiance_rgb) {
  const std::vector<float>& kernel = convolution_kernel();
  for (int j = 0; j < kTexels; ++j) {
    const float* row = kernel.data() + std::size_t(j) * kTexels;
    float e[3] = {0, 0, 0};
    for (int i = 0; i < kTexels; ++i)
      for (int k = 0; k < 3; ++k) e[k] += row[i] * radiance_rgb[i * 3 + k];
    for (int k = 0; k < 3; ++k) irradiance_rgb[j * 3 + k] = e[k];
  }
}

std::array<float, 3> irradiance_map_lookup(const formats::ProbeIrradiance& map, const std::array<float, 3>& n) {
  const formats::OctCoord c = formats::octahedral_encode(n);
  const float fx = (c[0] * 0.5f + 0.5f) * float(kIrradianceMapSide) - 0.5f;
  const float fy = (c[1] * 0.5f + 0.5f) * float(kIrradianceMapSide) - 0.5f;
  const int i0 = int(std::floor(fx)), j0 = int(std::floor(fy));
  const float ax = fx - float(i0), ay = fy - float(j0);
  std::array<float, 3> e{0, 0, 0};
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const auto t = formats::octahedral_wrap(i0 + dx, j0 + dy, kIrradianceMapSide);
      const float w = (dx ? ax : 1.0f - ax) * (dy ? ay : 1.0f - ay);
      const std::uint16_t* texel = map.rgb_half + (t[1] * kIrradianceMapSide + t[0]) * 3;
      for (int k = 0; k < 3; ++k) e[std::size_t(k)] += w * formats::half_to_float(texel[k]);
    }
  for (float& v : e) v = v > 0 ? v : 0.0f;
  return e;
}

}  // namespace probeforge::runtime
