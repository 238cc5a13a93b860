#include "probeforge/runtime/environment_sky.h"

#include <algorithm>
#include <cmath>

#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {
namespace {

constexpr double kPiD = 3.14159265358979323846;

}  // namespace

bool make_environment_map(int width, int height, std::vector<float> rgb, EnvironmentMap& out) {
  out = EnvironmentMap{};
  if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16)) return false;
  if (rgb.size() != std::size_t(width) * std::size_t(height) * 3) return false;
  for (float v : rgb)
    if (!std::isfinite(v) || v < 0) return false;
  const int k = std::max(1, (512 + width - 1) / width);
  const int n = formats::kGBufferSide;
  std::array<std::array<double, 3>, 256> sum{};
  std::array<double, 256> area{};
  const double dphi = 2 * kPiD / (double(width) * k);
  for (int j = 0; j < height * k; ++j) {
    const double theta0 = kPiD * j / (double(height) * k), theta1 = kPiD * (j + 1) / (double(height) * k);
    const double solid_angle = dphi * (std::cos(theta0) - std::cos(theta1));
    const double theta = 0.5 * (theta0 + theta1);
    const double st = std::sin(theta), ct = std::cos(theta);
    const float* row = rgb.data() + std::size_t(j / k) * std::size_t(width) * 3;
    for (int i = 0; i < width * k; ++i) {
      const double phi = (i + 0.5) * dphi - kPiD;
      const formats::OctDirection w{float(st * std::sin(phi)), float(ct), float(-st * std::cos(phi))};
      const std::array<int, 2> t = formats::octahedral_texel(w, n);
      const std::size_t ti = std::size_t(t[1] * n + t[0]);
      const float* px = row + std::size_t(i / k) * 3;
      for (int c = 0; c < 3; ++c) sum[ti][std::size_t(c)] += solid_angle * px[c];
      area[ti] += solid_angle;
    }
  }
  for (std::size_t t = 0; t < 256; ++t)
    for (int c = 0; c < 3; ++c) out.texel_mean[t][std::size_t(c)] = area[t] > 0 ? float(sum[t][std::size_t(c)] / area[t]) : 0.0f;
  out.width = width;
  out.height = height;
  out.rgb = std::move(rgb);
  return true;
}

std::array<float, 3> environment_radiance(const EnvironmentMap& map, const std::array<float, 3>& w) {
  if (map.width <= 0 || map.height <= 0) return {0, 0, 0};
  const double phi = std::atan2(double(w[0]), -double(w[2]));
  const double theta = std::acos(std::clamp(double(w[1]), -1.0, 1.0));
  if (!std::isfinite(phi) || !std::isfinite(theta)) return {0, 0, 0};
  // Pixel centres at (i + 0.5, j + 0.5).
  const double x = (phi + kPiD) / (2 * kPiD) * map.width - 0.5, y = theta / kPiD * map.height - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = std::clamp(y - fy, 0.0, 1.0);
  std::array<float, 3> out{0, 0, 0};
  for (int dj = 0; dj < 2; ++dj) {
    const int j = std::clamp(int(fy) + dj, 0, map.height - 1);
    for (int di = 0; di < 2; ++di) {
      const int i = ((int(fx) + di) % map.width + map.width) % map.width;
      const double wgt = (di ? ax : 1 - ax) * (dj ? ay : 1 - ay);
      const float* px = map.rgb.data() + (std::size_t(j) * std::size_t(map.width) + std::size_t(i)) * 3;
      for (int c = 0; c < 3; ++c) out[std::size_t(c)] += float(wgt * px[c]);
    }
  }
  return out;
}

}  // namespace probeforge::runtime
