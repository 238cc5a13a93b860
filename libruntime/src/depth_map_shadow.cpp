#include "probeforge/runtime/depth_map_shadow.h"

#include <cmath>
#include <limits>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

constexpr float kNoHitDepth = 65000.0f;  // G-buffer depth of a texel whose rays all escaped

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

ProbeDepthField make_depth_field(const fmt::ProbeGBuffer& g, const std::array<double, 3>& probe) {
  ProbeDepthField f;
  f.probe = probe;
  for (int t = 0; t < fmt::kGBufferSide * fmt::kGBufferSide; ++t) {
    const float d = fmt::half_to_float(g.texel[t].depth_half);
    const bool open = g.texel[t].sky_visibility > 127 || !(d < kNoHitDepth);
    f.depth[std::size_t(t)] = open ? std::numeric_limits<float>::infinity() : d;
  }
  return f;
}

bool point_hidden(const ProbeDepthField& f, const std::array<double, 3>& p) {
  const double r = distance(p, f.probe);
  if (!(r > 1e-6)) return false;
  const fmt::OctDirection w{float((p[0] - f.probe[0]) / r), float((p[1] - f.probe[1]) / r),
                            float((p[2] - f.probe[2]) / r)};
  const std::array<int, 2> t = fmt::octahedral_texel(w, fmt::kGBufferSide);
  const float d = f.depth[std::size_t(t[1] * fmt::kGBufferSide + t[0])];
  return r > double(d) * (1.0 + double(kRelativeMargin)) + double(kAbsoluteMarginM);
}

bool light_reaches(const ProbeDepthField& f, const std::array<double, 3>& x, const std::array<double, 3>& light) {
  const double len = distance(x, light);
  const double skip = double(kStartSkipM) + double(kStartSkipRelative) * distance(x, f.probe);
  for (int k = 1; k <= kSegmentSteps; ++k) {
    const double s = double(k) / kSegmentSteps;
    if (s * len < skip) continue;
    const std::array<double, 3> p{x[0] + s * (light[0] - x[0]), x[1] + s * (light[1] - x[1]),
                                  x[2] + s * (light[2] - x[2])};
    if (point_hidden(f, p)) return false;
  }
  return true;
}

}  // namespace probeforge::runtime
