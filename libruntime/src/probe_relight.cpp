#include "probeforge/runtime/probe_relight.h"

#include <algorithm>
#include <cmath>

#include "probeforge/formats/half.h"
#include "probeforge/runtime/area_light_sh.h"
#include "probeforge/runtime/depth_map_shadow.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

constexpr float kNoHitDepth = 65000.0f;  // G-buffer depth of a texel whose rays all escaped

Rgb albedo_of(const fmt::GBufferTexel& t) {
  return {float((t.albedo_rgb565 >> 11) & 31) / 31.0f, float((t.albedo_rgb565 >> 5) & 63) / 63.0f,
          float(t.albedo_rgb565 & 31) / 31.0f};
}

}  // namespace

Rgb sky_radiance(const SkyLight& sky, const std::array<float, 3>& w) {
  switch (sky.kind) {
    case SkyLight::Kind::none: return {0, 0, 0};
    case SkyLight::Kind::constant: return sky.zenith;
    case SkyLight::Kind::environment: return sky.environment ? environment_radiance(*sky.environment, w) : Rgb{0, 0, 0};
    case SkyLight::Kind::gradient: {
      const float t = std::fmin(1.0f, std::fmax(0.0f, w[1]));
      return {sky.horizon[0] + (sky.zenith[0] - sky.horizon[0]) * t, sky.horizon[1] + (sky.zenith[1] - sky.horizon[1]) * t,
              sky.horizon[2] + (sky.zenith[2] - sky.horizon[2]) * t};
    }
  }
  return {0, 0, 0};
}

Rgb direct_irradiance(const LightSet& lights, const Vec3& x, const std::array<float, 3>& n, float sun_visibility,
                      const std::vector<std::uint32_t>& local_indices) {
  Rgb e{0, 0, 0};
  if (lights.sun.enabled && sun_visibility > 0) {
    const float c = n[0] * lights.sun.to_sun[0] + n[1] * lights.sun.to_sun[1] + n[2] * lights.sun.to_sun[2];
    if (c > 0)
      for (int k = 0; k < 3; ++k) e[std::size_t(k)] += lights.sun.irradiance[std::size_t(k)] * sun_visibility * c;
  }
  for (std::uint32_t li : local_indices) {
    const LocalLight& l = lights.locals[li];
    const float f = local_light_factor(l, x, n);
    if (f > 0)
      for (int k = 0; k < 3; ++k) e[std::size_t(k)] += l.intensity[std::size_t(k)] * f;
  }
  return e;
}

namespace {

double box_coordinate(const BoxLight& b, const Vec3& x, int a) {
  return (x[0] - b.center[0]) * b.axis[std::size_t(a)][0] + (x[1] - b.center[1]) * b.axis[std::size_t(a)][1] +
         (x[2] - b.center[2]) * b.axis[std::size_t(a)][2];
}

bool inside_box(const BoxLight& b, const Vec3& x) {
  for (int a = 0; a < 3; ++a)
    if (!(std::fabs(box_coordinate(b, x, a)) <= double(b.half_extents_m[std::size_t(a)]) * (1 + 1e-9))) return false;
  return true;
}

}  // namespace

Rgb box_light_irradiance(const BoxLight& b, const Vec3& x, const std::array<float, 3>& n) {
  if (!inside_box(b, x)) return {0, 0, 0};
  const float c = n[0] * b.to_light[0] + n[1] * b.to_light[1] + n[2] * b.to_light[2];
  if (!(c > 0)) return {0, 0, 0};
  return {b.irradiance[0] * c, b.irradiance[1] * c, b.irradiance[2] * c};
}

double box_light_exit_distance(const BoxLight& b, const Vec3& x) {
  if (!inside_box(b, x)) return 0;
  double t = 1e300;
  for (int a = 0; a < 3; ++a) {
    const double along = double(b.to_light[0]) * b.axis[std::size_t(a)][0] + double(b.to_light[1]) * b.axis[std::size_t(a)][1] +
                         double(b.to_light[2]) * b.axis[std::size_t(a)][2];
    if (std::fabs(along) < 1e-12) continue;
    const double s = box_coordinate(b, x, a), h = b.half_extents_m[std::size_t(a)];
    t = std::min(t, std::max(0.0, ((along > 0 ? h : -h) - s) / along));
  }
  return t < 1e300 ? t : 0;
}

BakedLightFactors baked_light_factors(const fmt::ChunkView& chunk, std::uint32_t probe) {
  BakedLightFactors v;
  if (chunk.probe_light_lists.empty() || probe >= chunk.probe_light_lists.size()) return v;
  const fmt::ProbeLightList& run = chunk.probe_light_lists[probe];
  v.lights = chunk.local_lights;
  v.factors = chunk.probe_light_factors.subspan(run.first, run.count);
  for (int a = 0; a < 3; ++a) v.chunk_origin[std::size_t(a)] = double(chunk.info.coord[a]) * double(fmt::kChunkSizeM);
  return v;
}

bool is_baked_light(const BakedLightFactors& v, const LocalLight& l, std::uint32_t li) {
  if (li >= v.lights.size()) return false;
  const fmt::BakedLocalLight& b = v.lights[li];
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const double d = v.chunk_origin[std::size_t(a)] + double(b.position_m[a]) - l.position[std::size_t(a)];
    d2 += d * d;
  }
  if (!(d2 <= 1e-6) || b.range_m != l.range_m || (b.spot != 0) != l.spot) return false;
  if (!l.spot) return true;
  return b.cos_inner == l.cos_inner && b.cos_outer == l.cos_outer && b.direction[0] == l.direction[0] &&
         b.direction[1] == l.direction[1] && b.direction[2] == l.direction[2];
}

Sh9Rgb relight_probe(const fmt::ProbeGBuffer& g, const Vec3& probe, const LightSet& lights, const GiIrradiance& gi,
                     RelightStats& stats, std::vector<float>* texel_radiance, const BakedLightFactors& baked,
                     const fmt::ProbeBounceScale* bounce_scale, const fmt::ProbeSunLight* sun_light) {
  const int n = fmt::kGBufferSide;
  // Cull local lights by the box of this probe's hit points grown by each light's range.
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  std::array<Vec3, 256> hit{};
  std::array<std::array<float, 3>, 256> dirs{};
  for (int t = 0; t < n * n; ++t) {
    dirs[std::size_t(t)] = fmt::octahedral_decode(fmt::octahedral_coord(float(t % n) + 0.5f, float(t / n) + 0.5f, n));
    const float d = fmt::half_to_float(g.texel[t].depth_half);
    if (!(d < kNoHitDepth)) continue;
    for (int a = 0; a < 3; ++a) {
      hit[std::size_t(t)][std::size_t(a)] = probe[std::size_t(a)] + double(dirs[std::size_t(t)][std::size_t(a)]) * d;
      lo[std::size_t(a)] = std::min(lo[std::size_t(a)], hit[std::size_t(t)][std::size_t(a)]);
      hi[std::size_t(a)] = std::max(hi[std::size_t(a)], hit[std::size_t(t)][std::size_t(a)]);
    }
  }
  std::vector<std::uint32_t> active;
  for (std::uint32_t i = 0; i < lights.locals.size(); ++i) {
    const LocalLight& l = lights.locals[i];
    bool reaches = lo[0] <= hi[0];  // any hit at all
    if (reaches && l.range_m > 0) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double p = l.position[std::size_t(a)];
        const double d = p < lo[std::size_t(a)] ? lo[std::size_t(a)] - p : (p > hi[std::size_t(a)] ? p - hi[std::size_t(a)] : 0.0);
        d2 += d * d;
      }
      reaches = d2 < double(l.range_m) * double(l.range_m);
    }
    if (reaches) active.push_back(i);
    else stats.lights_culled += 1;
  }
  std::vector<std::uint32_t> active_boxes;
  for (std::uint32_t i = 0; i < lights.boxes.size(); ++i) {
    const BoxLight& b = lights.boxes[i];
    bool overlaps = lo[0] <= hi[0];
    for (int a = 0; a < 3 && overlaps; ++a) {
      double reach = 0;  // the box's half extent along world axis a
      for (int k = 0; k < 3; ++k) reach += std::fabs(double(b.axis[std::size_t(k)][std::size_t(a)])) * b.half_extents_m[std::size_t(k)];
      overlaps = b.center[std::size_t(a)] + reach >= lo[std::size_t(a)] && b.center[std::size_t(a)] - reach <= hi[std::size_t(a)];
    }
    if (overlaps) active_boxes.push_back(i);
    else stats.lights_culled += 1;
  }
  std::vector<float> local(std::size_t(n * n) * 3);
  std::vector<float>& radiance = texel_radiance ? *texel_radiance : local;
  radiance.assign(std::size_t(n * n) * 3, 0.0f);
  const bool shadows = lights.local_light_shadows && (!active.empty() || !active_boxes.empty() || !lights.areas.empty());
  // Active lights the bake traced (lit by their factors) apart from the rest (lit at each
  // texel's mean hit point, shadowed by the depth test).
  std::vector<const fmt::ProbeLightFactors*> factored;
  std::vector<std::uint32_t> factored_light, pointwise;
  for (std::uint32_t li : active) {
    if (shadows && is_baked_light(baked, lights.locals[li], li)) {
      const fmt::ProbeLightFactors* f = nullptr;
      for (const fmt::ProbeLightFactors& x : baked.factors)
        if (x.light == li) f = &x;
      stats.lights_by_factors += 1;
      factored.push_back(f);  // null: the light reaches none of this probe's texels
      factored_light.push_back(li);
    } else {
      pointwise.push_back(li);
    }
  }
  const bool needs_depth = !pointwise.empty() || !active_boxes.empty() || !lights.areas.empty();
  const ProbeDepthField field = shadows && needs_depth ? make_depth_field(g, probe) : ProbeDepthField{};
  std::vector<std::uint32_t> reaching;
  reaching.reserve(active.size());
  for (int t = 0; t < n * n; ++t) {
    const fmt::GBufferTexel& tex = g.texel[t];
    const float sky = float(tex.sky_visibility) / 255.0f;
    const Rgb ls = lights.sky.kind == SkyLight::Kind::environment && lights.sky.environment
                       ? lights.sky.environment->texel_mean[std::size_t(t)]
                       : sky_radiance(lights.sky, dirs[std::size_t(t)]);
    Rgb l{sky * ls[0], sky * ls[1], sky * ls[2]};
    const float d = fmt::half_to_float(tex.depth_half);
    if (sky < 1.0f && d < kNoHitDepth) {
      const std::array<float, 3> nrm = fmt::gbuffer_texel_normal(tex);
      const std::vector<std::uint32_t>* lit_by = &pointwise;
      if (shadows) {
        reaching.clear();
        for (std::uint32_t li : pointwise)
          if (light_reaches(field, hit[std::size_t(t)], lights.locals[li].position)) reaching.push_back(li);
        stats.texels_shadowed += pointwise.size() - reaching.size();
        lit_by = &reaching;
      }
      // With PROBE_SUN_LIGHT the sun is the hits' own mean; direct_irradiance() gets none.
      Rgb e = direct_irradiance(lights, hit[std::size_t(t)], nrm, sun_light ? 0.0f : float(tex.sun_visibility) / 255.0f,
                                *lit_by);
      if (sun_light && lights.sun.enabled) {
        const float f = fmt::sun_light_fraction(sun_light->code[t]);
        for (int c = 0; c < 3; ++c) e[std::size_t(c)] += lights.sun.irradiance[std::size_t(c)] * f;
      }
      for (std::size_t k = 0; k < factored.size(); ++k) {
        const float f = factored[k] ? fmt::light_factor(*factored[k], t) : 0.0f;
        if (!(f > 0)) {
          stats.texels_shadowed += 1;
          continue;
        }
        const LocalLight& light = lights.locals[factored_light[k]];
        for (int c = 0; c < 3; ++c) e[std::size_t(c)] += light.intensity[std::size_t(c)] * f;
      }
      stats.texels_lit_by_locals += active.size() + active_boxes.size();
      for (std::uint32_t bi : active_boxes) {
        const BoxLight& b = lights.boxes[bi];
        const Rgb eb = box_light_irradiance(b, hit[std::size_t(t)], nrm);
        if (!(eb[0] > 0 || eb[1] > 0 || eb[2] > 0)) continue;
        if (shadows) {
          const double exit = box_light_exit_distance(b, hit[std::size_t(t)]);
          const Vec3& x = hit[std::size_t(t)];
          if (!light_reaches(field, x, {x[0] + b.to_light[0] * exit, x[1] + b.to_light[1] * exit, x[2] + b.to_light[2] * exit})) {
            stats.texels_shadowed += 1;
            continue;
          }
        }
        for (int k = 0; k < 3; ++k) e[std::size_t(k)] += eb[std::size_t(k)];
      }
      if (gi) {
        const Rgb b = gi(hit[std::size_t(t)], nrm);
        const float f = bounce_scale ? fmt::bounce_scale_factor(bounce_scale->code[t]) : 1.0f;
        for (int k = 0; k < 3; ++k) e[std::size_t(k)] += f * b[std::size_t(k)];
      }
      const Rgb a = albedo_of(tex);
      for (int k = 0; k < 3; ++k) l[std::size_t(k)] += (1.0f - sky) * a[std::size_t(k)] / kPi * e[std::size_t(k)];
    }
    for (int k = 0; k < 3; ++k) radiance[std::size_t(t * 3 + k)] = l[std::size_t(k)];
  }
  Sh9Rgb sh = project_texels(octahedral_projection(n), radiance.data());
  for (const AreaLight& a : lights.areas) add_area_light(sh, a, probe, shadows ? &field : nullptr);
  sh_dering(sh);
  return sh;
}

fmt::ProbeSh encode_sh(const Sh9Rgb& sh) {
  fmt::ProbeSh out{};
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) out.coeff[i * 3 + k] = sh.c[std::size_t(i)][std::size_t(k)];
  return out;
}

Sh9Rgb decode_sh(const fmt::ProbeSh& stored) {
  Sh9Rgb sh;
  for (int i = 0; i < kShCoefficients; ++i)
    for (int k = 0; k < 3; ++k) sh.c[std::size_t(i)][std::size_t(k)] = stored.coeff[i * 3 + k];
  return sh;
}

}  // namespace probeforge::runtime
