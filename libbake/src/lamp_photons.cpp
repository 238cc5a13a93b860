#include "probeforge/bake/lamp_photons.h"

#include <algorithm>
#include <limits>

#include "splitmix64.h"

namespace probeforge::bake {
namespace {

using Rng = detail::SplitMix64;

void grow(Vec3d& lo, Vec3d& hi, const Vec3d& p) {
  for (int a = 0; a < 3; ++a) {
    lo[std::size_t(a)] = std::min(lo[std::size_t(a)], p[std::size_t(a)]);
    hi[std::size_t(a)] = std::max(hi[std::size_t(a)], p[std::size_t(a)]);
  }
}

}  // namespace

LampPhotons trace_lamp_photons(const RayScene& rays, const Scene& scene, const std::vector<runtime::LocalLight>& lamps,
                               int per_lamp) {
  LampPhotons out;
  out.per_lamp.assign(lamps.size(), 0);
  if (per_lamp <= 0 || lamps.empty()) return out;
  const double inf = std::numeric_limits<double>::infinity();
  out.reach_min.assign(lamps.size(), Vec3d{inf, inf, inf});
  out.reach_max.assign(lamps.size(), Vec3d{-inf, -inf, -inf});
  const double pi = 3.14159265358979323846;
  for (std::uint32_t li = 0; li < lamps.size(); ++li) {
    const runtime::LocalLight& l = lamps[li];
    out.per_lamp[li] = std::uint32_t(per_lamp);
    Rng rng{0x6C616D70ull * (li + 1) + 0x70686F74ull};  // "lamp", "phot"
    Vec3d& lo = out.reach_min[li];
    Vec3d& hi = out.reach_max[li];
    grow(lo, hi, l.position);
    for (int k = 0; k < per_lamp; ++k) {
      // Stratified in z (equal-area bands of the sphere), random in azimuth.
      const double z = 1 - 2 * (k + rng.uniform()) / per_lamp, phi = 2 * pi * rng.uniform();
      const double s = std::sqrt(std::max(0.0, 1 - z * z));
      const Vec3f w{float(s * std::cos(phi)), float(z), float(s * std::sin(phi))};
      const RayScene::Hit h = rays.intersect(l.position, w);
      if (!h.hit) {  // to where it leaves the scene's bounds
        double exit = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 3; ++a) {
          if (w[a] > 0) exit = std::min(exit, (scene.bounds_max[a] - l.position[std::size_t(a)]) / w[a]);
          else if (w[a] < 0) exit = std::min(exit, (scene.bounds_min[a] - l.position[std::size_t(a)]) / w[a]);
        }
        if (exit < std::numeric_limits<double>::infinity())
          grow(lo, hi, {l.position[0] + w[0] * std::max(0.0, exit), l.position[1] + w[1] * std::max(0.0, exit),
                     l.position[2] + w[2] * std::max(0.0, exit)});
        continue;
      }
      const Vec3d y{l.position[0] + w[0] * double(h.t), l.position[1] + w[1] * double(h.t), l.position[2] + w[2] * double(h.t)};
      grow(lo, hi, y);
      Vec3f n = rays.normal(h.triangle);
      if (n[0] * w[0] + n[1] * w[1] + n[2] * w[2] > 0) {
        if (!rays.double_sided(h.triangle)) continue;  // the back of a one-sided surface: inside geometry
        n = {-n[0], -n[1], -n[2]};
      }
      const float f = runtime::local_light_factor(l, y, n);
      const double density = lamp_photon_density(l, y, n, out.per_lamp[li]);
      if (!(f > 0) || !(density > 0)) continue;
      const Vec3f a = rays.albedo(h.triangle, h.u, h.v);
      LampPhoton p;
      p.position = y;
      p.normal = n;
      p.albedo_luminance = 0.2126f * a[0] + 0.7152f * a[1] + 0.0722f * a[2];
      p.lamp = li;
      p.flux = float(double(f) / density);
      p.density = float(density);
      if (p.albedo_luminance > 0) out.photons.push_back(p);
    }
  }
  return out;
}

}  // namespace probeforge::bake
