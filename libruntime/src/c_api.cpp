// The C interface (probeforge_runtime.h) over ProbeWorld and the sampler.
#include <cmath>
#include <mutex>
#include <new>
#include <string>

#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/probeforge_runtime.h"

struct pf_world {
  probeforge::runtime::ProbeWorld world;
  mutable std::mutex error_mutex;
  mutable std::string last_error;
};

namespace {

using probeforge::formats::ErrorCode;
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
