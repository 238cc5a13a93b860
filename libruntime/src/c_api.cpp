// The C interface (probeforge_runtime.h) over ProbeWorld and the sampler.
#include <cmath>
#include <mutex>
#include <new>
#include <string>

#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_relighter.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/probeforge_runtime.h"

struct pf_world {
  probeforge::runtime::ProbeWorld world;
  mutable std::mutex error_mutex;
  mutable std::string last_error;
};

struct pf_relighter {
  explicit pf_relighter(pf_world* w, const probeforge::runtime::RelighterSettings& s) : world(w), relighter(w->world, s) {}
  pf_world* world;
  probeforge::runtime::ProbeRelighter relighter;
};

namespace {

using probeforge::formats::ErrorCode;

bool finite3(const float* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
using probeforge::formats::Status;

int code_of(const Status& s) {
  switch (s.code) {
    case ErrorCode::ok: return PF_OK;
    case ErrorCode::io_error: return PF_ERROR_IO;
    case ErrorCode::missing_section: return PF_ERROR_NOT_FOUND;
    default: return PF_ERROR_INVALID_DATA;
  }
}

int fail(const pf_world* w, int code, const std::string& message) {
  if (w) {
    std::lock_guard<std::mutex> lock(w->error_mutex);
    w->last_error = message;
  }
  return code;
}

int result(const pf_world* w, const Status& s) { return s.ok() ? PF_OK : fail(w, code_of(s), s.message); }

}  // namespace

extern "C" {

int pf_world_open(const char* folder, pf_world** out_world) {
  if (!folder || !out_world) return PF_ERROR_INVALID_ARGUMENT;
  *out_world = nullptr;
  pf_world* w = new (std::nothrow) pf_world;
  if (!w) return PF_ERROR_OUT_OF_MEMORY;
  const Status s = w->world.open(folder);
  if (!s.ok()) {
    const int code = code_of(s);
    delete w;
    return code;
  }
  *out_world = w;
  return PF_OK;
}

void pf_world_close(pf_world* world) { delete world; }

int pf_world_load(pf_world* world, int32_t x, int32_t y, int32_t z) {
  if (!world) return PF_ERROR_INVALID_ARGUMENT;
  return result(world, world->world.load({x, y, z}));
}

int pf_world_unload(pf_world* world, int32_t x, int32_t y, int32_t z) {
  if (!world) return PF_ERROR_INVALID_ARGUMENT;
  world->world.unload({x, y, z});
  return PF_OK;
}

int pf_world_stream_around(pf_world* world, const double position[3], double radius_m, pf_stream_result* out) {
  if (!world || !position || !std::isfinite(radius_m) || !std::isfinite(position[0]) || !std::isfinite(position[1]) ||
      !std::isfinite(position[2]))
    return fail(world, PF_ERROR_INVALID_ARGUMENT, "position and radius must be finite");
  const probeforge::runtime::StreamResult r = world->world.stream_around({position[0], position[1], position[2]}, radius_m);
  if (out) *out = {std::uint32_t(r.loaded), std::uint32_t(r.unloaded), std::uint32_t(r.failed), std::uint32_t(r.resident)};
  return r.failed ? result(world, r.first_error) : PF_OK;
}

uint32_t pf_world_resident_chunks(const pf_world* world) {
  return world ? std::uint32_t(world->world.snapshot()->chunks.size()) : 0;
}

int pf_sample_irradiance_batch(const pf_world* world, const double* positions, const float* normals, size_t count,
                               float* irradiance_rgb, uint8_t* status) {
  if (!world || (count && (!positions || !normals || !irradiance_rgb))) return PF_ERROR_INVALID_ARGUMENT;
  const auto snapshot = world->world.snapshot();
  for (std::size_t i = 0; i < count; ++i) {
    const probeforge::runtime::IrradianceSample s = probeforge::runtime::sample_irradiance(
        *snapshot, {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]},
        {normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]});
    for (int k = 0; k < 3; ++k) irradiance_rgb[3 * i + std::size_t(k)] = s.rgb[std::size_t(k)];
    if (status) status[i] = std::uint8_t(s.status);
  }
  return PF_OK;
}

int pf_relighter_create(pf_world* world, uint32_t probes_per_update, float blend_seconds, int bounces,
                        pf_relighter** out) {
  if (!out) return PF_ERROR_INVALID_ARGUMENT;
  *out = nullptr;
  if (!world || !std::isfinite(blend_seconds) || blend_seconds < 0 || bounces < 0 || bounces > 16 ||
      probes_per_update > (1u << 24))
    return fail(world, PF_ERROR_INVALID_ARGUMENT, "relighter: blend_seconds >= 0, bounces 0 .. 16, probes_per_update <= 2^24");
  probeforge::runtime::RelighterSettings s;
  if (probes_per_update) s.probes_per_update = int(probes_per_update);
  s.blend_seconds = blend_seconds;
  s.bounces = bounces;
  pf_relighter* r = new (std::nothrow) pf_relighter(world, s);
  if (!r) return PF_ERROR_OUT_OF_MEMORY;
  *out = r;
  return PF_OK;
}

void pf_relighter_destroy(pf_relighter* relighter) { delete relighter; }

int pf_relighter_set_lights(pf_relighter* r, const pf_lights* in) {
  if (!r || !in) return PF_ERROR_INVALID_ARGUMENT;
  if (!finite3(in->sky_rgb) || !finite3(in->to_sun) || !finite3(in->sun_irradiance_rgb) ||
      (in->point_light_count && !in->point_lights))
    return fail(r->world, PF_ERROR_INVALID_ARGUMENT, "relighter: lights must be finite");
  probeforge::runtime::LightSet l;
  if (in->sky_rgb[0] > 0 || in->sky_rgb[1] > 0 || in->sky_rgb[2] > 0) {
    l.sky.kind = probeforge::runtime::SkyLight::Kind::constant;
    l.sky.zenith = {in->sky_rgb[0], in->sky_rgb[1], in->sky_rgb[2]};
  }
  if (in->has_sun) {
    l.sun.enabled = true;
    l.sun.to_sun = {in->to_sun[0], in->to_sun[1], in->to_sun[2]};
    l.sun.irradiance = {in->sun_irradiance_rgb[0], in->sun_irradiance_rgb[1], in->sun_irradiance_rgb[2]};
  }
  for (std::size_t i = 0; i < in->point_light_count; ++i) {
    const pf_point_light& p = in->point_lights[i];
    if (!finite3(p.intensity_rgb) || !std::isfinite(p.range_m) || p.range_m < 0 || !std::isfinite(p.position[0]) ||
        !std::isfinite(p.position[1]) || !std::isfinite(p.position[2]))
      return fail(r->world, PF_ERROR_INVALID_ARGUMENT, "relighter: point light " + std::to_string(i) + " is not finite");
    probeforge::runtime::LocalLight ll;
    ll.position = {p.position[0], p.position[1], p.position[2]};
    ll.intensity = {p.intensity_rgb[0], p.intensity_rgb[1], p.intensity_rgb[2]};
    ll.range_m = p.range_m;
    l.locals.push_back(ll);
  }
  r->relighter.set_lights(l);
  return PF_OK;
}

int pf_relighter_set_camera(pf_relighter* r, const double position[3], double radius_m, float age_per_second) {
  if (!r || !position || !std::isfinite(position[0]) || !std::isfinite(position[1]) || !std::isfinite(position[2]) ||
      !std::isfinite(radius_m) || !std::isfinite(age_per_second))
    return PF_ERROR_INVALID_ARGUMENT;
  using probeforge::runtime::AreaOfInterest;
  r->relighter.set_areas_of_interest({{AreaOfInterest::Kind::camera, {position[0], position[1], position[2]}, radius_m, age_per_second},
                                      {AreaOfInterest::Kind::background, {0, 0, 0}, 0, 1.0f}});
  return PF_OK;
}

int pf_relighter_update(pf_relighter* r, double dt_seconds, uint32_t* out_relit) {
  if (!r || !std::isfinite(dt_seconds) || dt_seconds < 0) return PF_ERROR_INVALID_ARGUMENT;
  const probeforge::runtime::RelightUpdate u = r->relighter.update(dt_seconds);
  if (out_relit) *out_relit = std::uint32_t(u.relit);
  return PF_OK;
}

const char* pf_world_last_error(const pf_world* world) {
  if (!world) return "";
  std::lock_guard<std::mutex> lock(world->error_mutex);
  return world->last_error.c_str();
}

const char* pf_error_string(int code) {
  switch (code) {
    case PF_OK: return "ok";
    case PF_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case PF_ERROR_IO: return "i/o error";
    case PF_ERROR_INVALID_DATA: return "invalid data";
    case PF_ERROR_NOT_FOUND: return "not found";
    case PF_ERROR_OUT_OF_MEMORY: return "out of memory";
  }
  return "unknown error";
}

}  // extern "C"
