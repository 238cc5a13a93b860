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

/* The message of the world's last failed call ("" if none), valid until the next call. */
const char* pf_world_last_error(const pf_world* world);
/* A fixed name for an error code, e.g. "invalid data". */
const char* pf_error_string(int code);

#ifdef __cplusplus
}
#endif

#endif /* PROBEFORGE_RUNTIME_H */
