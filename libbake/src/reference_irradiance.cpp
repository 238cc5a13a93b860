#include "probeforge/bake/reference_irradiance.h"

#include <cmath>

namespace probeforge::bake {
namespace {

struct Rng {
  std::uint64_t state;
  double uniform() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return double((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
  }
};

Vec3f cosine_direction(const Vec3f& n, Rng& rng) {
  const double r1 = rng.uniform(), r2 = rng.uniform();
  const double phi = 2 * 3.14159265358979323846 * r1, s = std::sqrt(r2);
  const double lx = s * std::cos(phi), ly = s * std::sin(phi), lz = std::sqrt(std::max(0.0, 1 - r2));
  // An orthonormal basis around n (Duff et al. 2017).
  const double sign = n[2] >= 0 ? 1.0 : -1.0;
  const double a = -1.0 / (sign + n[2]), b = n[0] * n[1] * a;
  const double t[3] = {1 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]};
  const double bt[3] = {b, sign + n[1] * n[1] * a, -n[1]};
  Vec3f d;
  for (int k = 0; k < 3; ++k) d[k] = float(lx * t[k] + ly * bt[k] + lz * n[k]);
  return d;
}

runtime::Rgb direct(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& y, const Vec3f& n) {
  runtime::Rgb e{0, 0, 0};
  const Vec3d off{y[0] + n[0] * 1e-3, y[1] + n[1] * 1e-3, y[2] + n[2] * 1e-3};
  if (lights.sun.enabled) {
    const float c = n[0] * lights.sun.to_sun[0] + n[1] * lights.sun.to_sun[1] + n[2] * lights.sun.to_sun[2];
    if (c > 0 && !rays.occluded(off, {lights.sun.to_sun[0], lights.sun.to_sun[1], lights.sun.to_sun[2]},
                                std::numeric_limits<float>::infinity()))
      for (int k = 0; k < 3; ++k) e[std::size_t(k)] += lights.sun.irradiance[std::size_t(k)] * c;
  }
  for (std::uint32_t i = 0; i < lights.locals.size(); ++i) {
    const runtime::LocalLight& l = lights.locals[i];
    // Out of range, out of the cone or facing away: no light, and no shadow ray to cast.
    const float f = runtime::local_light_factor(l, off, n);
    if (!(f > 0)) continue;
    const Vec3d d{l.position[0] - off[0], l.position[1] - off[1], l.position[2] - off[2]};
    const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(r > 1e-4)) continue;
    if (rays.occluded(off, {float(d[0] / r), float(d[1] / r), float(d[2] / r)}, float(r))) continue;
    for (int k = 0; k < 3; ++k) e[std::size_t(k)] += l.intensity[std::size_t(k)] * f;
  }
  for (const runtime::BoxLight& b : lights.boxes) {
    const runtime::Rgb eb = runtime::box_light_irradiance(b, off, n);
    if (!(eb[0] > 0 || eb[1] > 0 || eb[2] > 0)) continue;
    const float exit = float(runtime::box_light_exit_distance(b, off));
    if (exit > 0 && rays.occluded(off, {b.to_light[0], b.to_light[1], b.to_light[2]}, exit)) continue;
    for (int k = 0; k < 3; ++k) e[std::size_t(k)] += eb[std::size_t(k)];
  }
  return e;
}

// The nearest GI-only area light a ray meets from its lit side before distance t_max.
const runtime::AreaLight* area_light_hit(const runtime::LightSet& lights, const Vec3d& x, const Vec3f& w, double t_max) {
  const runtime::AreaLight* best = nullptr;
  for (const runtime::AreaLight& a : lights.areas) {
    const double facing = -(w[0] * a.emit[0] + w[1] * a.emit[1] + w[2] * a.emit[2]);
    if (!(facing > 1e-9)) continue;
    const double t = ((x[0] - a.center[0]) * a.emit[0] + (x[1] - a.center[1]) * a.emit[1] + (x[2] - a.center[2]) * a.emit[2]) / facing;
    if (!(t > 0 && t < t_max)) continue;
    const double p[3] = {x[0] + w[0] * t - a.center[0], x[1] + w[1] * t - a.center[1], x[2] + w[2] * t - a.center[2]};
    if (std::fabs(p[0] * a.axis_u[0] + p[1] * a.axis_u[1] + p[2] * a.axis_u[2]) > a.half_size_m[0]) continue;
    if (std::fabs(p[0] * a.axis_v[0] + p[1] * a.axis_v[1] + p[2] * a.axis_v[2]) > a.half_size_m[1]) continue;
    best = &a;
    t_max = t;
  }
  return best;
}

runtime::Rgb incoming(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x, const Vec3f& w, int left,
                      Rng& rng) {
  const RayScene::Hit h = rays.intersect(x, w);
  if (const runtime::AreaLight* a = area_light_hit(lights, x, w, h.hit ? double(h.t) : 1e300)) return a->radiance;
  if (!h.hit) return runtime::sky_radiance(lights.sky, w);
  if (left == 0) return {0, 0, 0};
  Vec3f n = rays.normal(h.triangle);
  if (n[0] * w[0] + n[1] * w[1] + n[2] * w[2] > 0) {
    if (!rays.double_sided(h.triangle)) return {0, 0, 0};  // inside geometry
    n = {-n[0], -n[1], -n[2]};
  }
  const Vec3d y{x[0] + w[0] * double(h.t), x[1] + w[1] * double(h.t), x[2] + w[2] * double(h.t)};
  const Vec3f a = rays.albedo(h.triangle, h.u, h.v);
  const runtime::Rgb e = direct(rays, lights, y, n);
  const Vec3d off{y[0] + n[0] * 1e-3, y[1] + n[1] * 1e-3, y[2] + n[2] * 1e-3};
  // The continuation may still see the sky with no reflection left: sky -> y -> x is one.
  const runtime::Rgb more = incoming(rays, lights, off, cosine_direction(n, rng), left - 1, rng);
  runtime::Rgb out;
  for (int k = 0; k < 3; ++k)
    out[std::size_t(k)] = a[std::size_t(k)] / 3.14159265f * e[std::size_t(k)] + a[std::size_t(k)] * more[std::size_t(k)];
  return out;
}

}  // namespace

runtime::Rgb reference_irradiance(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x,
                                  const Vec3f& normal, const ReferenceOptions& options) {
  Rng rng{options.seed * 0x2545F4914F6CDD1Dull + 1};
  double acc[3] = {0, 0, 0};
  for (int p = 0; p < options.paths; ++p) {
    const runtime::Rgb l = incoming(rays, lights, x, cosine_direction(normal, rng), options.bounces, rng);
    for (int k = 0; k < 3; ++k) acc[k] += l[std::size_t(k)];
  }
  runtime::Rgb e;
  for (int k = 0; k < 3; ++k) e[std::size_t(k)] = float(3.14159265358979323846 * acc[k] / options.paths);
  return e;
}

}  // namespace probeforge::bake
