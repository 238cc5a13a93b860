// Relighting a probe from its stored G-buffer (the talk's "Probe Relighting"): done once per
// bounce at bake time, and again at run time when lights change. Plain inputs, plain output.
//
// For G-buffer texel t (direction w, mean hit distance d, albedo a, normal n, sky fraction s,
// sun visibility v: FORMAT.md), the hit point is x = probe + w d and the texel's radiance is
//   L_t = (1 - s) a / pi (E_direct(x, n) + E_gi(x, n)) + s L_sky(w)
// with E_direct = sun v max(0, n . l_sun) + sum over the point/spot lights that reach x of
//   I / r^2 * range_window(r) * spot_cone * max(0, n . l)
// where "reach" is the probe-depth shadow test of depth_map_shadow.h (LightSet::
// local_light_shadows; off, local lights are unshadowed as in the talk), and
// range_window = clamp(1 - (r / range)^4, 0, 1)^2 (KHR_lights_punctual's recommendation,
// 1 for range 0 = infinite) and spot_cone = smoothstep from cos(outer) to cos(inner), as
// KHR_lights_punctual: clamp((cos - cos_outer) / (cos_inner - cos_outer), 0, 1)^2.
// With shadows on, a point or spot light the bake traced (BakedLightFactors) and that is
// unchanged but for its colour and intensity instead adds intensity x the texel's baked
// factor: its mean over the texel's hits, shadowed by rays (FORMAT.md, "Local light factors").
// E_gi is the caller's: the probes' irradiance at x after the previous bounce (0 on the
// first). The texel radiances are projected on L2 SH by exact texel solid angles, then
// de-ringed (spherical_harmonics.h).
//
// A local light is culled for a probe when its range does not reach the box of the probe's
// hit points; lights with range 0 are never culled.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/environment_sky.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

using Rgb = std::array<float, 3>;
using Vec3 = std::array<double, 3>;

struct SkyLight {
  enum class Kind : std::uint8_t { none, constant, gradient, environment };
  Kind kind = Kind::none;
  Rgb zenith{0, 0, 0};   // constant: the radiance everywhere
  Rgb horizon{0, 0, 0};  // gradient: horizon + (zenith - horizon) * max(0, w.y)
  // environment: an equirectangular map; G-buffer texels take its mean over their solid
  // angle (environment_sky.h), single directions a bilinear lookup.
  std::shared_ptr<const EnvironmentMap> environment;
};

struct SunLight {
  bool enabled = false;
  std::array<float, 3> to_sun{0, 1, 0};  // unit, from the scene toward the sun
  Rgb irradiance{0, 0, 0};               // on a surface facing the sun, colour included
};

struct LocalLight {
  Vec3 position{0, 0, 0};
  std::array<float, 3> direction{0, 0, -1};  // spot: the way it shines
  Rgb intensity{0, 0, 0};                    // radiant intensity, colour included (W/sr)
  float range_m = 0;                         // 0: infinite
  bool spot = false;
  float cos_inner = 1, cos_outer = 0;
};

// A box light: a directional light confined to an oriented box (a shaft of light through a
// window, a stage light). A point x inside the box (faces included) with normal n receives
// irradiance * max(0, n . to_light), shadowed like a local light (depth_map_shadow.h) along
// the segment from x to where the ray x + t to_light leaves the box.
struct BoxLight {
  Vec3 center{0, 0, 0};
  std::array<std::array<float, 3>, 3> axis{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};  // unit, orthogonal
  std::array<float, 3> half_extents_m{0, 0, 0};
  std::array<float, 3> to_light{0, 1, 0};  // unit: against the way the light travels
  Rgb irradiance{0, 0, 0};                 // on a surface facing the light, colour included
};

// A GI-only area light: a one-sided rectangle of constant radiance, added to the probes' SH
// by area_light_sh.h and never to a G-buffer texel (surfaces are not lit by it directly).
struct AreaLight {
  Vec3 center{0, 0, 0};
  std::array<float, 3> axis_u{1, 0, 0}, axis_v{0, 1, 0};  // unit, orthogonal: the rectangle's sides
  std::array<float, 2> half_size_m{0.5f, 0.5f};
  std::array<float, 3> emit{0, 0, -1};  // unit normal of the lit side
  Rgb radiance{0, 0, 0};
};

struct LightSet {
  SkyLight sky;
  SunLight sun;
  std::vector<LocalLight> locals;
  std::vector<BoxLight> boxes;
  std::vector<AreaLight> areas;
  bool local_light_shadows = true;  // shadow local lights by the probe's depths (depth_map_shadow.h)
};

Rgb sky_radiance(const SkyLight& sky, const std::array<float, 3>& direction);

// A local light's unshadowed irradiance at x with normal n per unit intensity:
// range_window(r) x spot_cone x max(0, n . l) / r^2 (0 when the light is within 0.1 mm).
// Inline: the capture calls it for every front hit of every texel and light.
inline float local_light_factor(const LocalLight& l, const Vec3& x, const std::array<float, 3>& n) {
  const double dx = l.position[0] - x[0], dy = l.position[1] - x[1], dz = l.position[2] - x[2];
  const double r2 = dx * dx + dy * dy + dz * dz;
  if (!(r2 > 1e-8)) return 0;  // a light on the surface: no defined direction
  // A surface facing clearly away from the light gets nothing, known without the root and the
  // division (the capture calls this for every G-buffer hit and lamp, and about half of them
  // face away). "Clearly": cos <= -1e-5, where the float cosine below cannot round to a
  // positive value either, so the result is the same to the bit.
  const double facing = double(n[0]) * dx + double(n[1]) * dy + double(n[2]) * dz;
  if (facing < 0 && facing * facing >= 1e-10 * r2) return 0;
  const double r = std::sqrt(r2), inv_r = 1.0 / r;  // one division
  const std::array<float, 3> to_light{float(dx * inv_r), float(dy * inv_r), float(dz * inv_r)};
  const float c = n[0] * to_light[0] + n[1] * to_light[1] + n[2] * to_light[2];
  if (c <= 0) return 0;
  float window = 1;
  if (l.range_m > 0) {
    const double q = r / l.range_m;
    const double w = std::clamp(1.0 - q * q * q * q, 0.0, 1.0);
    window = float(w * w);
    if (window <= 0) return 0;
  }
  float cone = 1;
  if (l.spot) {
    const float cd = -(to_light[0] * l.direction[0] + to_light[1] * l.direction[1] + to_light[2] * l.direction[2]);
    const float denom = std::fmax(1e-3f, l.cos_inner - l.cos_outer);
    const float s = std::clamp((cd - l.cos_outer) / denom, 0.0f, 1.0f);
    cone = s * s;
    if (cone <= 0) return 0;
  }
  return float(window * cone * c * (inv_r * inv_r));
}

// Irradiance at a point with normal n from the sun (times sun_visibility) and local lights.
Rgb direct_irradiance(const LightSet& lights, const Vec3& x, const std::array<float, 3>& n, float sun_visibility,
                      const std::vector<std::uint32_t>& local_indices);

// A box light at x with normal n, unshadowed (0 outside the box).
Rgb box_light_irradiance(const BoxLight& box, const Vec3& x, const std::array<float, 3>& n);
// How far x + t to_light stays in the box (0 when x is outside it).
double box_light_exit_distance(const BoxLight& box, const Vec3& x);

struct RelightStats {
  std::uint64_t texels_lit_by_locals = 0;  // texel x light pairs that were evaluated
  std::uint64_t lights_culled = 0;         // probe x light pairs culled by range
  std::uint64_t texels_shadowed = 0;       // texel x light pairs the depth test rejected or no factor lit
  std::uint64_t lights_by_factors = 0;     // probe x light pairs lit by baked factors
};

// E_gi(x, n) for one texel's hit point; may be empty (no bounce light).
using GiIrradiance = std::function<Rgb(const Vec3& x, const std::array<float, 3>& n)>;

// A probe's baked local light factors (FORMAT.md, "Local light factors"); empty when its
// chunk has none. LightSet::locals[i] is lit by the factors of light i while it is within
// 1 mm of lights[i]'s position and keeps its range, kind and cone.
struct BakedLightFactors {
  std::span<const formats::BakedLocalLight> lights;    // the chunk's LOCAL_LIGHTS
  std::span<const formats::ProbeLightFactors> factors;  // this probe's run
  Vec3 chunk_origin{0, 0, 0};                           // world position of the chunk's corner
};

// The probe's view of its chunk's light factors (empty spans without those sections).
BakedLightFactors baked_light_factors(const formats::ChunkView& chunk, std::uint32_t probe);

// Whether `light` is still the bake's light `index` (position, range, kind, cone).
bool is_baked_light(const BakedLightFactors& baked, const LocalLight& light, std::uint32_t index);

// `texel_radiance` (optional) receives the 16 x 16 RGB radiances. `bounce_scale` (optional,
// PROBE_BOUNCE_SCALE) multiplies each texel's gi() by its factor. `sun_light` (optional,
// PROBE_SUN_LIGHT) lights each texel by sun x its fraction instead of the G-buffer's
// sun_visibility x max(0, n_mean . to_sun); both are for the baked sun's direction.
Sh9Rgb relight_probe(const formats::ProbeGBuffer& gbuffer, const Vec3& probe_position, const LightSet& lights,
                     const GiIrradiance& gi, RelightStats& stats, std::vector<float>* texel_radiance = nullptr,
                     const BakedLightFactors& baked = {}, const formats::ProbeBounceScale* bounce_scale = nullptr,
                     const formats::ProbeSunLight* sun_light = nullptr);

// Stored SH (PROBE_SH): 27 float coefficients, coefficient-major then RGB.
formats::ProbeSh encode_sh(const Sh9Rgb& sh);
Sh9Rgb decode_sh(const formats::ProbeSh& stored);

}  // namespace probeforge::runtime
