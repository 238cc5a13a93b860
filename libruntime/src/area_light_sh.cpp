#include "probeforge/runtime/area_light_sh.h"

#include <algorithm>
#include <cmath>

namespace probeforge::runtime {

int add_area_light(Sh9Rgb& sh, const AreaLight& a, const Vec3& probe, const ProbeDepthField* visibility) {
  const double hu = a.half_size_m[0], hv = a.half_size_m[1];
  if (!(hu > 0 && hv > 0)) return 0;
  // Distance from the probe to the rectangle (closest point), for the patch count.
  const double d[3] = {probe[0] - a.center[0], probe[1] - a.center[1], probe[2] - a.center[2]};
  const double su = std::clamp(d[0] * a.axis_u[0] + d[1] * a.axis_u[1] + d[2] * a.axis_u[2], -hu, hu);
  const double sv = std::clamp(d[0] * a.axis_v[0] + d[1] * a.axis_v[1] + d[2] * a.axis_v[2], -hv, hv);
  double gap2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double g = d[k] - su * a.axis_u[std::size_t(k)] - sv * a.axis_v[std::size_t(k)];
    gap2 += g * g;
  }
  const double gap = std::sqrt(gap2), side = 2 * std::max(hu, hv);
  const int s = int(std::clamp(std::ceil(8.0 * side / std::max(gap, 1e-6)), 8.0, 64.0));
  const double patch_area = (2 * hu / s) * (2 * hv / s);
  for (int j = 0; j < s; ++j)
    for (int i = 0; i < s; ++i) {
      const double pu = -hu + (i + 0.5) * 2 * hu / s, pv = -hv + (j + 0.5) * 2 * hv / s;
      Vec3 c;
      for (int k = 0; k < 3; ++k) c[std::size_t(k)] = a.center[std::size_t(k)] + pu * a.axis_u[std::size_t(k)] + pv * a.axis_v[std::size_t(k)];
      const double w[3] = {c[0] - probe[0], c[1] - probe[1], c[2] - probe[2]};
      const double r2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
      if (!(r2 > 1e-12)) continue;
      const double r = std::sqrt(r2);
      const double facing = -(w[0] * a.emit[0] + w[1] * a.emit[1] + w[2] * a.emit[2]) / r;
      if (!(facing > 0)) continue;
      if (visibility && point_hidden(*visibility, c)) continue;
      const double omega = patch_area * facing / r2;
      sh_add_directional(sh, {float(w[0] / r), float(w[1] / r), float(w[2] / r)},
                         {float(a.radiance[0] * omega), float(a.radiance[1] * omega), float(a.radiance[2] * omega)});
    }
  return s * s;
}

}  // namespace probeforge::runtime
