/* probeforge_runtime.h: the C interface of libruntime, for engines and bindings (C, C#,
 * Rust, scripting layers) that do not use C++. C99; it wraps ProbeWorld (streaming) and the
 * irradiance sampler. Every call returns PF_OK or an error code; nothing throws, nothing
 * aborts. Threading as ProbeWorld: any number of threads may sample while one thread
 * streams (pf_world_load / unload / stream_around are serialised internally).
 */
#ifndef PROBEFORGE_RUNTIME_H
#define PROBEFORGE_RUNTIME_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pf_world pf_world;

enum {
  PF_OK = 0,
  PF_ERROR_INVALID_ARGUMENT = 1, /* a null pointer or a non-finite number */
  PF_ERROR_IO = 2,               /* a file could not be read */
  PF_ERROR_INVALID_DATA = 3,     /* a file is not a valid probeforge file of this version */
  PF_ERROR_NOT_FOUND = 4,        /* no such chunk in the manifest */
  PF_ERROR_OUT_OF_MEMORY = 5
};

/* Sample status, one byte per point. */
enum { PF_SAMPLE_OK = 0, PF_SAMPLE_VISIBILITY_FALLBACK = 1, PF_SAMPLE_OUTSIDE = 2 };

typedef struct pf_stream_result {
  uint32_t loaded, unloaded, failed, resident;
} pf_stream_result;

/* Opens a baked folder (its manifest.pfm); no chunk is loaded yet. */
int pf_world_open(const char* folder, pf_world** out_world);
void pf_world_close(pf_world* world);

int pf_world_load(pf_world* world, int32_t x, int32_t y, int32_t z);
int pf_world_unload(pf_world* world, int32_t x, int32_t y, int32_t z);
/* Keeps resident the chunks within radius_m of position (world metres). */
int pf_world_stream_around(pf_world* world, const double position[3], double radius_m, pf_stream_result* out);
uint32_t pf_world_resident_chunks(const pf_world* world);

/* count points: positions (x, y, z doubles), normals (x, y, z floats; zeros for none) in;
 * irradiance (r, g, b floats) and status (one byte each, may be null) out. */
int pf_sample_irradiance_batch(const pf_world* world, const double* positions, const float* normals, size_t count,
                               float* irradiance_rgb, uint8_t* status);

/* Relighting (probe_relighter.h): relights the resident probes of a world from their
 * G-buffers when lights change, the oldest first, and blends the result in. The world must
 * outlive the relighter; update from one thread, sample from any. Lights are radiometric:
 * sky radiance, sun irradiance (facing it), point-light radiant intensity (W/sr). */
typedef struct pf_relighter pf_relighter;

typedef struct pf_point_light {
  double position[3];
  float intensity_rgb[3];
  float range_m; /* 0: infinite */
} pf_point_light;

typedef struct pf_lights {
  float sky_rgb[3]; /* constant sky radiance; all zero for none */
  int has_sun;
  float to_sun[3];  /* unit, from the scene toward the sun (must be the baked direction) */
  float sun_irradiance_rgb[3];
  const pf_point_light* point_lights;
  size_t point_light_count;
} pf_lights;

/* probes_per_update 0 means the default (256); bounces as baked (the bake's "bounces"). */
int pf_relighter_create(pf_world* world, uint32_t probes_per_update, float blend_seconds, int bounces,
                        pf_relighter** out_relighter);
void pf_relighter_destroy(pf_relighter* relighter);
int pf_relighter_set_lights(pf_relighter* relighter, const pf_lights* lights);
/* A camera area of interest (plus a background ageing everything at 1 per second). */
int pf_relighter_set_camera(pf_relighter* relighter, const double position[3], double radius_m, float age_per_second);
/* Ages, relights and blends; out_relit (may be null) gets how many probes were relit. */
int pf_relighter_update(pf_relighter* relighter, double dt_seconds, uint32_t* out_relit);

/* The message of the world's last failed call ("" if none), valid until the next call. */
const char* pf_world_last_error(const pf_world* world);
/* A fixed name for an error code, e.g. "invalid data". */
const char* pf_error_string(int code);

#ifdef __cplusplus
}
#endif

#endif /* PROBEFORGE_RUNTIME_H */
