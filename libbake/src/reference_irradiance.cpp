#include "probeforge/bake/reference_irradiance.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "probeforge/bake/lamp_photons.h"
#include "splitmix64.h"

namespace probeforge::bake {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSurfaceOffsetM = 1e-3;  // shadow and continuation rays leave this far off a surface

using Rng = detail::SplitMix64;

Vec3f cosine_direction(const Vec3f& n, Rng& rng) {
  const double r1 = rng.uniform(), r2 = rng.uniform();
  const double phi = 2 * kPi * r1, s = std::sqrt(r2);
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

Vec3f sphere_direction(Rng& rng) {
  const double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {float(s * std::cos(phi)), float(z), float(s * std::sin(phi))};
}

double luminance(const double* c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

Vec3d along(const Vec3d& x, const Vec3f& w, double t) { return {x[0] + w[0] * t, x[1] + w[1] * t, x[2] + w[2] * t}; }

// The normal at a ray's hit turned toward where the ray came from; false when the ray met
// the back of a one-sided surface (inside geometry), which ends a path.
bool facing_normal(const RayScene& rays, const RayScene::Hit& h, const Vec3f& w, Vec3f& n) {
  n = rays.normal(h.triangle);
  if (n[0] * w[0] + n[1] * w[1] + n[2] * w[2] <= 0) return true;
  if (!rays.double_sided(h.triangle)) return false;
  n = {-n[0], -n[1], -n[2]};
  return true;
}

// Sun and box lights, each with a shadow ray: their paths have one sampling strategy only.
runtime::Rgb sun_and_box_irradiance(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& y, const Vec3f& n) {
  runtime::Rgb e{0, 0, 0};
  const Vec3d off = along(y, n, kSurfaceOffsetM);
  if (lights.sun.enabled) {
    const float c = n[0] * lights.sun.to_sun[0] + n[1] * lights.sun.to_sun[1] + n[2] * lights.sun.to_sun[2];
    if (c > 0 && !rays.occluded(off, {lights.sun.to_sun[0], lights.sun.to_sun[1], lights.sun.to_sun[2]},
                                std::numeric_limits<float>::infinity()))
      for (int k = 0; k < 3; ++k) e[std::size_t(k)] += lights.sun.irradiance[std::size_t(k)] * c;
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

// The two densities, in surface area measure, of the two ways a path x <- y1 <- ... <- yk <-
// lamp is sampled. The cosine-sampled segments between the y's have the same density either
// way (cos * cos / (pi d^2) is symmetric), so these are all the balance heuristic needs:
// the eye path's first vertex, cosine-distributed about x's normal ...
double first_vertex_density(const Vec3d& x, const Vec3f& nx, const Vec3d& y, const Vec3f& ny) {
  const double d[3] = {y[0] - x[0], y[1] - x[1], y[2] - x[2]};
  const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  if (!(d2 > 0)) return 0;
  const double cx = nx[0] * d[0] + nx[1] * d[1] + nx[2] * d[2], cy = -(ny[0] * d[0] + ny[1] * d[1] + ny[2] * d[2]);
  if (!(cx > 0 && cy > 0)) return 0;
  return cx * cy / (kPi * d2 * d2);
}

// ... and the light path's first vertex, from a lamp emitting uniformly over the sphere:
// lamp_photon_density() for one photon.
double emission_density(const runtime::LocalLight& l, const Vec3d& y, const Vec3f& ny) { return lamp_photon_density(l, y, ny, 1); }

// Light paths per eye path, for each lamp: n_light / n_eye of the balance heuristic; 0 for a
// lamp with no light paths (its eye-path terms then count whole).
using LampRatios = std::vector<double>;

double eye_weight(const LampRatios& ratio, std::size_t lamp, double first_density, double emit_density) {
  if (ratio.empty() || !(ratio[lamp] > 0)) return 1;
  const double denom = first_density + ratio[lamp] * emit_density;
  return denom > 0 ? first_density / denom : 1;
}

// One eye path from x: its estimate of E(x, n), pi times the radiance it carries back (the
// cosine density cancels). Lamp terms are weighted against the light paths; `per_lamp`, when
// given, adds each lamp's unweighted share (a pilot for the light path budget).
void eye_path(const RayScene& rays, const runtime::LightSet& lights, const LampRatios& ratio, const Vec3d& x,
              const Vec3f& nx, int bounces, Rng& rng, double out[3], double* per_lamp) {
  double throughput[3] = {1, 1, 1};
  Vec3d origin = x;
  Vec3f w = cosine_direction(nx, rng);
  double first_density = 0;
  for (int vertex = 1;; ++vertex) {
    const RayScene::Hit h = rays.intersect(origin, w);
    if (const runtime::AreaLight* a = area_light_hit(lights, origin, w, h.hit ? double(h.t) : 1e300)) {
      for (int k = 0; k < 3; ++k) out[k] += kPi * throughput[k] * a->radiance[std::size_t(k)];
      return;
    }
    if (!h.hit) {
      const runtime::Rgb sky = runtime::sky_radiance(lights.sky, w);
      for (int k = 0; k < 3; ++k) out[k] += kPi * throughput[k] * sky[std::size_t(k)];
      return;
    }
    // The continuation may still see the sky with no reflection left: sky -> y -> x is one.
    if (vertex > bounces) return;
    Vec3f n;
    if (!facing_normal(rays, h, w, n)) return;
    const Vec3d y = along(origin, w, double(h.t));
    if (vertex == 1) first_density = first_vertex_density(x, nx, y, n);
    const Vec3f albedo = rays.albedo(h.triangle, h.u, h.v);
    const runtime::Rgb e = sun_and_box_irradiance(rays, lights, y, n);
    double reflected[3];  // E at y times albedo: pi times the radiance y sends back
    for (int k = 0; k < 3; ++k) reflected[k] = double(albedo[k]) * e[std::size_t(k)];
    const Vec3d off = along(y, n, kSurfaceOffsetM);
    for (std::size_t j = 0; j < lights.locals.size(); ++j) {
      const runtime::LocalLight& l = lights.locals[j];
      // Out of range, out of the cone or facing away: no light, and no shadow ray to cast.
      const float f = runtime::local_light_factor(l, y, n);
      if (!(f > 0)) continue;
      const Vec3d d{l.position[0] - off[0], l.position[1] - off[1], l.position[2] - off[2]};
      const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(r > 1e-4)) continue;
      if (rays.occluded(off, {float(d[0] / r), float(d[1] / r), float(d[2] / r)}, float(r))) continue;
      const double weight = eye_weight(ratio, j, first_density, emission_density(l, y, n));
      double term[3];
      for (int k = 0; k < 3; ++k) term[k] = throughput[k] * double(albedo[k]) * l.intensity[std::size_t(k)] * f;
      if (per_lamp) per_lamp[j] += luminance(term);
      for (int k = 0; k < 3; ++k) reflected[k] += weight * double(albedo[k]) * l.intensity[std::size_t(k)] * f;
    }
    for (int k = 0; k < 3; ++k) out[k] += throughput[k] * reflected[k];
    for (int k = 0; k < 3; ++k) throughput[k] *= albedo[k];
    origin = off;
    w = cosine_direction(n, rng);
  }
}

// One light path from lamp j: it leaves the lamp in a uniformly random direction, reflects
// off up to `bounces` surfaces (cosine-sampled), and connects each vertex to x with a shadow
// ray. Adds its estimate of E(x, n), weighted against the eye paths unless ratio < 0.
void light_path(const RayScene& rays, const runtime::LightSet& lights, std::size_t j, double ratio, const Vec3d& x,
                const Vec3f& nx, int bounces, Rng& rng, double out[3]) {
  const runtime::LocalLight& l = lights.locals[j];
  const Vec3d lamp{l.position[0], l.position[1], l.position[2]};
  Vec3f w = sphere_direction(rng);
  RayScene::Hit h = rays.intersect(lamp, w);
  if (!h.hit) return;
  Vec3f n;
  if (!facing_normal(rays, h, w, n)) return;
  Vec3d y = along(lamp, w, double(h.t));
  const float f = runtime::local_light_factor(l, y, n);
  const double emit_density = emission_density(l, y, n);
  if (!(f > 0) || !(emit_density > 0)) return;
  double throughput[3];  // the flux the path carries, per unit of sample count
  for (int k = 0; k < 3; ++k) throughput[k] = l.intensity[std::size_t(k)] * double(f) / emit_density;
  for (int vertex = 1;; ++vertex) {
    const Vec3f albedo = rays.albedo(h.triangle, h.u, h.v);
    const Vec3d off = along(y, n, kSurfaceOffsetM);
    const double d[3] = {x[0] - y[0], x[1] - y[1], x[2] - y[2]};
    const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const double dist = std::sqrt(d2);
    const double cy = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / dist, cx = -(nx[0] * d[0] + nx[1] * d[1] + nx[2] * d[2]) / dist;
    if (dist > 0 && cy > 0 && cx > 0) {
      const Vec3d to{x[0] - off[0], x[1] - off[1], x[2] - off[2]};
      const double len = std::sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
      const Vec3f dir{float(to[0] / len), float(to[1] / len), float(to[2] / len)};
      if (len > 0 && !rays.occluded(off, dir, float(len)) && !area_light_hit(lights, off, dir, len)) {
        double weight = 1;
        if (ratio >= 0) {
          const double denom = first_vertex_density(x, nx, y, n) + ratio * emit_density;
          weight = denom > 0 ? ratio * emit_density / denom : 0;
        }
        const double g = weight * cx * cy / (kPi * d2);
        for (int k = 0; k < 3; ++k) out[k] += throughput[k] * albedo[k] * g;
      }
    }
    if (vertex == bounces) return;
    for (int k = 0; k < 3; ++k) throughput[k] *= albedo[k];
    w = cosine_direction(n, rng);
    h = rays.intersect(off, w);
    if (area_light_hit(lights, off, w, h.hit ? double(h.t) : 1e300) || !h.hit) return;
    if (!facing_normal(rays, h, w, n)) return;
    y = along(off, w, double(h.t));
  }
}

}  // namespace

runtime::Rgb reference_irradiance(const RayScene& rays, const runtime::LightSet& lights, const Vec3d& x,
                                  const Vec3f& normal, const ReferenceOptions& options) {
  const std::size_t lamps = lights.locals.size();
  const int paths = std::max(1, options.paths);
  // The light path budget, shared among the lamps by a pilot: each lamp's share of E from a
  // few unweighted eye paths and light paths of their own seeds, half in proportion to it and
  // half evenly over the lamps that reached x at all. Any split keeps the estimate unbiased;
  // this one spends the light paths where a lamp's light comes from.
  std::vector<int> light_paths(lamps, 0);
  LampRatios ratio(lamps, 0.0);
  const double budget = options.light_paths_per_path * paths;
  if (lamps > 0 && options.bounces > 0 && budget >= 1) {
    std::vector<double> eye_share(lamps, 0.0), light_share(lamps, 0.0);
    const int pilot_eye = std::max(16, paths / 16), pilot_light = 32;
    Rng pilot{options.seed * 0x9E3779B97F4A7C15ull + 7};
    runtime::LightSet unlit;  // the pilot wants only the lamps' shares
    unlit.locals = lights.locals;
    unlit.areas = lights.areas;
    for (int p = 0; p < pilot_eye; ++p) {
      double ignored[3] = {0, 0, 0};
      eye_path(rays, unlit, {}, x, normal, options.bounces, pilot, ignored, eye_share.data());
    }
    double total = 0;
    int reaching = 0;
    for (std::size_t j = 0; j < lamps; ++j) {
      double e[3] = {0, 0, 0};
      for (int p = 0; p < pilot_light; ++p) light_path(rays, lights, j, -1.0, x, normal, options.bounces, pilot, e);
      light_share[j] = luminance(e) / pilot_light;
      eye_share[j] /= pilot_eye;
      const double s = 0.5 * (eye_share[j] + light_share[j]);
      eye_share[j] = s;
      total += s;
      reaching += s > 0;
    }
    for (std::size_t j = 0; j < lamps && total > 0; ++j) {
      if (!(eye_share[j] > 0)) continue;
      light_paths[j] = int(std::lround(budget * (0.5 * eye_share[j] / total + 0.5 / reaching)));
      ratio[j] = double(light_paths[j]) / paths;
    }
  }

  Rng rng{options.seed * 0x2545F4914F6CDD1Dull + 1};
  double eye[3] = {0, 0, 0};
  for (int p = 0; p < paths; ++p) eye_path(rays, lights, ratio, x, normal, options.bounces, rng, eye, nullptr);
  double acc[3];
  for (int k = 0; k < 3; ++k) acc[k] = eye[k] / paths;
  for (std::size_t j = 0; j < lamps; ++j) {
    if (light_paths[j] <= 0) continue;
    Rng lamp_rng{(options.seed + 0x51ED27ull * (j + 1)) * 0xD1342543DE82EF95ull + 3};
    double e[3] = {0, 0, 0};
    for (int p = 0; p < light_paths[j]; ++p) light_path(rays, lights, j, ratio[j], x, normal, options.bounces, lamp_rng, e);
    for (int k = 0; k < 3; ++k) acc[k] += e[k] / light_paths[j];
  }
  runtime::Rgb out;
  for (int k = 0; k < 3; ++k) out[std::size_t(k)] = float(acc[k]);
  return out;
}

}  // namespace probeforge::bake
