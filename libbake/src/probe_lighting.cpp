#include "probeforge/bake/probe_lighting.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <unordered_map>

#include "parallel_for.h"
#include "probeforge/bake/bounce_gather.h"
#include "probeforge/bake/environment_import.h"
#include "probeforge/bake/error.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/irradiance_map.h"
#include "probeforge/runtime/octahedral_projection.h"
#include "probeforge/runtime/probe_slots.h"
#include "probeforge/runtime/probe_weights.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::bake {

runtime::LightSet collect_lights(const Scene& scene, const BakeSettings& settings) {
  runtime::LightSet out;
  switch (settings.sky.kind) {
    case SkySettings::Kind::none: break;
    case SkySettings::Kind::constant:
      out.sky.kind = runtime::SkyLight::Kind::constant;
      out.sky.zenith = settings.sky.color;
      break;
    case SkySettings::Kind::gradient:
      out.sky.kind = runtime::SkyLight::Kind::gradient;
      out.sky.zenith = settings.sky.zenith;
      out.sky.horizon = settings.sky.horizon;
      break;
    case SkySettings::Kind::exr:
      out.sky.kind = runtime::SkyLight::Kind::environment;
      out.sky.environment = std::make_shared<const runtime::EnvironmentMap>(load_environment_exr(settings.sky.exr));
      break;
  }
  if (settings.sun) {
    out.sun.enabled = true;
    for (int a = 0; a < 3; ++a) {
      out.sun.to_sun[std::size_t(a)] = float(settings.sun->direction[std::size_t(a)]);
      out.sun.irradiance[std::size_t(a)] = float(settings.sun->color[std::size_t(a)] * settings.sun->illuminance);
    }
  } else {
    for (const Light& l : scene.lights)
      if (l.type == LightType::directional) {
        out.sun.enabled = true;
        for (int a = 0; a < 3; ++a) {
          out.sun.to_sun[std::size_t(a)] = float(-l.direction[std::size_t(a)]);
          out.sun.irradiance[std::size_t(a)] = l.color[std::size_t(a)] * l.intensity;
        }
        break;
      }
  }
  for (const Light& l : scene.lights) {
    if (l.type == LightType::directional) continue;
    runtime::LocalLight ll;
    ll.position = l.position;
    for (int a = 0; a < 3; ++a) {
      ll.direction[std::size_t(a)] = float(l.direction[std::size_t(a)]);
      ll.intensity[std::size_t(a)] = l.color[std::size_t(a)] * l.intensity;
    }
    ll.range_m = l.range_m;
    ll.spot = l.type == LightType::spot;
    ll.cos_inner = std::cos(l.inner_cone_rad);
    ll.cos_outer = std::cos(l.outer_cone_rad);
    out.locals.push_back(ll);
  }
  // Box lights: nodes whose extras hold {"box_light": {"color": [r, g, b], "irradiance": E}};
  // the box is the node's world transform applied to [-1, 1]^3, the light travels along
  // the node's -Z, as glTF lights do.
  for (const NodeInfo& n : scene.nodes) {
    if (!n.extras.is_object() || !n.extras.contains("box_light")) continue;
    const std::string at = scene.source + ": node " + std::to_string(n.index) + (n.name.empty() ? "" : " '" + n.name + "'") +
                           ": extras.box_light";
    const nlohmann::json& b = n.extras["box_light"];
    if (!b.is_object() || !b.contains("irradiance") || !b["irradiance"].is_number())
      throw Error(at + ": needs a number \"irradiance\" (and optional \"color\": [r, g, b])");
    const double e = b["irradiance"].get<double>();
    if (!std::isfinite(e) || e < 0 || e > 1e9) throw Error(at + ": irradiance must be a number from 0 to 1e9");
    std::array<double, 3> color{1, 1, 1};
    if (b.contains("color")) {
      const nlohmann::json& c = b["color"];
      if (!c.is_array() || c.size() != 3) throw Error(at + ": color must be an array of 3 non-negative numbers");
      for (int k = 0; k < 3; ++k) {
        if (!c[std::size_t(k)].is_number() || !std::isfinite(c[std::size_t(k)].get<double>()) || c[std::size_t(k)].get<double>() < 0)
          throw Error(at + ": color must be an array of 3 non-negative numbers");
        color[std::size_t(k)] = c[std::size_t(k)].get<double>();
      }
    }
    runtime::BoxLight box;
    const std::array<double, 16>& m = n.world_from_node;
    box.center = {m[12], m[13], m[14]};
    for (int a = 0; a < 3; ++a) {
      const double len = std::sqrt(m[a * 4] * m[a * 4] + m[a * 4 + 1] * m[a * 4 + 1] + m[a * 4 + 2] * m[a * 4 + 2]);
      if (!(len > 1e-9) || !std::isfinite(len)) throw Error(at + ": the node's transform flattens the box");
      box.half_extents_m[std::size_t(a)] = float(len);
      for (int k = 0; k < 3; ++k) box.axis[std::size_t(a)][std::size_t(k)] = float(m[a * 4 + k] / len);
    }
    box.to_light = box.axis[2];
    for (int k = 0; k < 3; ++k) box.irradiance[std::size_t(k)] = float(color[std::size_t(k)] * e);
    out.boxes.push_back(box);
  }
  for (const AreaLightSettings& a : settings.area_lights) {
    runtime::AreaLight l;
    l.center = a.center;
    const double* q = a.rotation.data();
    // Columns of the rotation matrix of unit quaternion (x, y, z, w).
    const double x = q[0], y = q[1], z = q[2], w = q[3];
    const std::array<double, 3> cx{1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)};
    const std::array<double, 3> cy{2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)};
    const std::array<double, 3> cz{2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)};
    for (int k = 0; k < 3; ++k) {
      l.axis_u[std::size_t(k)] = float(cx[std::size_t(k)]);
      l.axis_v[std::size_t(k)] = float(cy[std::size_t(k)]);
      l.emit[std::size_t(k)] = float(-cz[std::size_t(k)]);
    }
    l.half_size_m = {float(a.size_m[0] / 2), float(a.size_m[1] / 2)};
    l.radiance = a.radiance;
    out.areas.push_back(l);
  }
  out.local_light_shadows = settings.local_light_shadows != BakeSettings::LocalShadows::none;
  return out;
}

bool has_any_light(const runtime::LightSet& lights) {
  return lights.sky.kind != runtime::SkyLight::Kind::none || lights.sun.enabled || !lights.locals.empty() ||
         !lights.boxes.empty() || !lights.areas.empty();
}

void light_chunks(std::vector<formats::ChunkData>& chunks, const runtime::LightSet& lights, int bounces,
                  const LightingSections& sections, LightingStats& stats, const BounceGather& gather) {
  const bool irradiance_map = sections.irradiance_map, dominant_light = sections.dominant_light;
  // The runtime's view of these chunks, for sampling bounce light with the runtime weights.
  runtime::WorldSnapshot world;
  std::vector<const runtime::LoadedChunk*> loaded;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    auto lc = std::make_shared<runtime::LoadedChunk>();
    lc->bytes = formats::encode_chunk(chunks[c]);
    if (formats::Status s = formats::read_chunk(lc->bytes, {false}, lc->view); !s)
      throw Error("internal: a chunk the bake assembled does not parse: " + s.message);
    world.lattice_depth = chunks[c].info.lattice_depth;
    loaded.push_back(lc.get());
    world.chunks[{chunks[c].info.coord[0], chunks[c].info.coord[1], chunks[c].info.coord[2]}] = std::move(lc);
  }
  // The same slots, hanging probes and bounce sampling the runtime relighter uses.
  runtime::ProbeSlots slots = runtime::build_probe_slots(world);
  stats.hanging_probes = slots.hanging.size();
  const runtime::LightSet first_pass = runtime::seen_directly(lights);
  std::vector<runtime::Sh9Rgb> previous(slots.slots.size()), current(slots.slots.size());
  std::atomic<std::uint64_t> lit{0}, culled{0}, shadowed{0}, by_factors{0}, gi_samples{0}, gather_rays{0};
  const int gather_k = gather.rays ? int(std::lround(std::sqrt(double(std::max(0, gather.rays_per_texel))))) : 0;
  // Irradiance maps come from the last pass's texel radiances (irradiance_map.h).
  std::vector<std::array<float, 768>> maps(irradiance_map ? slots.slots.size() : 0);
  // So does band 4 (PROBE_SH_BAND4).
  std::vector<std::array<float, 9>> band4(sections.sh_band4 ? slots.slots.size() : 0);
  const auto bounce_lookup = [&](const runtime::Vec3& x, const std::array<float, 3>& n) {
    gi_samples.fetch_add(1, std::memory_order_relaxed);
    return runtime::slot_irradiance(world, slots, previous, x, n);
  };
  // Passes 0 .. bounces, each probe lit by the one before (bounce factors as the slots hold
  // them); `previous` ends with the last. Irradiance maps only from the run whose SH is kept.
  const bool measure_factors = gather_k > 0 && bounces > 0;
  const auto light_passes = [&](bool kept) {
    const bool make_maps = irradiance_map && kept, make_band4 = sections.sh_band4 && kept;
    for (int pass = 0; pass <= bounces; ++pass) {
      const runtime::LightSet& pass_lights = pass == 0 ? first_pass : lights;
      const runtime::GiIrradiance gi = pass > 0 ? runtime::GiIrradiance(bounce_lookup) : runtime::GiIrradiance{};
      const bool maps_now = make_maps && pass == bounces, band4_now = make_band4 && pass == bounces;
      detail::parallel_for_each_index(slots.slots.size(), [&](std::size_t s) {
        runtime::RelightStats rs;
        std::vector<float> radiance;
        const runtime::ProbeSlot& slot = slots.slots[s];
        current[s] = runtime::relight_probe(*slot.gbuffer, slot.position, pass_lights, gi, rs,
                                            maps_now || band4_now ? &radiance : nullptr, slot.baked_lights,
                                            slot.bounce_scale, slot.sun_light);
        if (maps_now) runtime::irradiance_map_from_radiance(radiance.data(), maps[s].data());
        if (band4_now) {
          runtime::project_texels_band4(runtime::octahedral_projection(formats::kGBufferSide), radiance.data(),
                                        band4[s].data());
          runtime::sh_band4_window(current[s], band4[s].data());
        }
        lit.fetch_add(rs.texels_lit_by_locals, std::memory_order_relaxed);
        culled.fetch_add(rs.lights_culled, std::memory_order_relaxed);
        shadowed.fetch_add(rs.texels_shadowed, std::memory_order_relaxed);
        by_factors.fetch_add(rs.lights_by_factors, std::memory_order_relaxed);
      });
      runtime::apply_hanging_probes(slots, current);
      if (maps_now) runtime::apply_hanging_probes(slots, maps);  // as the SH
      if (band4_now) runtime::apply_hanging_probes(slots, band4);
      std::swap(previous, current);
      stats.passes += 1;
    }
  };
  light_passes(!measure_factors);
  // Bounce factors (PROBE_BOUNCE_SCALE): with the probes lit at mean hits, each texel's
  // gathered bounce light over its mean hit's, from the same lookups; then every pass again
  // with them, as the relighter computes it.
  std::vector<formats::ProbeBounceScale> scales;
  if (measure_factors) {
    scales.resize(slots.slots.size());
    const auto luminance = [](const runtime::Rgb& e) {
      return 0.2126 * double(e[0]) + 0.7152 * double(e[1]) + 0.0722 * double(e[2]);
    };
    detail::parallel_for_each_index(slots.slots.size(), [&](std::size_t s) {
      const runtime::ProbeSlot& slot = slots.slots[s];
      formats::ProbeBounceScale& scale = scales[s];
      std::fill(std::begin(scale.code), std::end(scale.code), formats::kBounceScaleOne);
      const runtime::GiIrradiance measure = [&](const runtime::Vec3& x, const std::array<float, 3>& n) {
        // x is the probe plus the texel's centre direction times its depth.
        const runtime::Rgb at_mean = bounce_lookup(x, n);
        const Vec3d& probe = slot.position;
        const std::array<float, 3> w{float(x[0] - probe[0]), float(x[1] - probe[1]), float(x[2] - probe[2])};
        const std::array<int, 2> t = formats::octahedral_texel(w, formats::kGBufferSide);
        gather_rays.fetch_add(std::uint64_t(gather_k * gather_k), std::memory_order_relaxed);
        runtime::Rgb gathered;
        const double mean_luminance = luminance(at_mean);
        if (mean_luminance > 0 && gather_bounce_irradiance(*gather.rays, probe, t[1] * formats::kGBufferSide + t[0],
                                                           formats::kGBufferSide, gather_k, bounce_lookup, gathered))
          scale.code[t[1] * formats::kGBufferSide + t[0]] =
              formats::bounce_scale_code(luminance(gathered) / mean_luminance);
        return at_mean;
      };
      // Only the texels' bounce lookups are wanted: no lights to evaluate.
      runtime::RelightStats rs;
      (void)runtime::relight_probe(*slot.gbuffer, slot.position, runtime::LightSet{}, measure, rs);
    });
    for (std::size_t s = 0; s < slots.slots.size(); ++s) slots.slots[s].bounce_scale = &scales[s];
    light_passes(true);
  }
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    const std::size_t n = chunks[c].probes.size();
    chunks[c].sh.resize(n);
    if (irradiance_map) chunks[c].irradiance.resize(n);
    if (dominant_light) chunks[c].dominant_light.resize(n);
    if (!scales.empty()) chunks[c].bounce_scale.resize(n);
    if (sections.sh_band4) chunks[c].sh_band4.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t slot = slots.slot_of_probe.at(loaded[c])[i];
      const runtime::Sh9Rgb& sh = previous[slot];
      chunks[c].sh[i] = runtime::encode_sh(sh);
      if (!scales.empty()) chunks[c].bounce_scale[i] = scales[slot];
      if (sections.sh_band4) std::copy(band4[slot].begin(), band4[slot].end(), chunks[c].sh_band4[i].luminance_coeff);
      if (irradiance_map)
        for (int t = 0; t < 768; ++t)
          chunks[c].irradiance[i].rgb_half[t] =
              formats::float_to_half(std::min(65504.0f, std::max(0.0f, maps[slot][std::size_t(t)])));  // finite halves
      if (dominant_light) {
        std::array<float, 3> dir, rgb;
        runtime::sh_dominant_light(sh, dir, rgb);
        for (int k = 0; k < 3; ++k) {
          chunks[c].dominant_light[i].direction[k] = dir[std::size_t(k)];
          chunks[c].dominant_light[i].rgb[k] = rgb[std::size_t(k)];
        }
      }
    }
  }
  stats.texels_lit_by_locals = lit;
  stats.lights_culled = culled;
  stats.texels_shadowed = shadowed;
  stats.lights_by_factors = by_factors;
  stats.gi_samples = gi_samples;
  stats.gather_rays = gather_rays;
}

}  // namespace probeforge::bake
