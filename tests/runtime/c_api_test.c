/* The C interface, compiled as C99 and run on a baked folder given on the command line:
 * open, stream, sample a batch, and the error paths. Exit status 0 on success. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "probeforge/runtime/probeforge_runtime.h"

#define CHECK(cond)                                                   \
  do {                                                                \
    if (!(cond)) {                                                    \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      return 1;                                                       \
    }                                                                 \
  } while (0)

int main(int argc, char** argv) {
  pf_world* world = NULL;
  pf_stream_result stream;
  const double centre[3] = {64.0, 2.0, 6.0};
  double positions[3 * 3] = {61.0, 1.5, 6.0, 68.0, 1.5, 6.0, 5000.0, 0.0, 0.0};
  float normals[3 * 3] = {0.0f, 1.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.0f, 0.0f};
  float rgb[3 * 3];
  uint8_t status[3];
  pf_relighter* relighter = NULL;
  pf_lights lights;
  pf_point_light lamp;
  uint32_t relit = 0;
  int i;
  CHECK(argc == 2);
  CHECK(pf_world_open("/nonexistent/folder", &world) == PF_ERROR_IO);
  CHECK(world == NULL);
  CHECK(pf_world_open(NULL, &world) == PF_ERROR_INVALID_ARGUMENT);
  CHECK(pf_world_open(argv[1], &world) == PF_OK);
  CHECK(pf_world_resident_chunks(world) == 0);
  CHECK(pf_world_stream_around(world, centre, 100.0, &stream) == PF_OK);
  CHECK(stream.resident == 2 && stream.loaded == 2 && stream.failed == 0);
  CHECK(pf_sample_irradiance_batch(world, positions, normals, 3, rgb, status) == PF_OK);
  CHECK(status[0] == PF_SAMPLE_OK && status[1] == PF_SAMPLE_OK && status[2] == PF_SAMPLE_OUTSIDE);
  for (i = 0; i < 6; ++i) CHECK(rgb[i] >= 0.0f && isfinite(rgb[i]));
  CHECK(rgb[0] > rgb[3]); /* the lit room is brighter than the dark room */
  CHECK(rgb[6] == 0.0f && rgb[7] == 0.0f && rgb[8] == 0.0f);
  CHECK(pf_world_load(world, 99, 0, 0) == PF_ERROR_NOT_FOUND);
  CHECK(strlen(pf_world_last_error(world)) > 0);
  CHECK(strcmp(pf_error_string(PF_ERROR_NOT_FOUND), "not found") == 0);
  CHECK(pf_world_unload(world, 0, 0, 0) == PF_OK);
  CHECK(pf_world_resident_chunks(world) == 1);
  CHECK(pf_sample_irradiance_batch(NULL, positions, normals, 1, rgb, status) == PF_ERROR_INVALID_ARGUMENT);

  /* Relight with every light off: the lit room goes dark. */
  CHECK(pf_world_load(world, 0, 0, 0) == PF_OK);
  CHECK(pf_relighter_create(world, 0, -1.0f, 2, &relighter) == PF_ERROR_INVALID_ARGUMENT);
  CHECK(relighter == NULL);
  CHECK(pf_relighter_create(world, 100000, 0.0f, 1, &relighter) == PF_OK);
  memset(&lights, 0, sizeof lights);
  CHECK(pf_relighter_set_lights(relighter, &lights) == PF_OK);
  CHECK(pf_relighter_set_camera(relighter, centre, 10.0, 5.0f) == PF_OK);
  for (i = 0; i < 3; ++i) CHECK(pf_relighter_update(relighter, 0.1, &relit) == PF_OK && relit > 0);
  CHECK(pf_sample_irradiance_batch(world, positions, normals, 1, rgb, status) == PF_OK);
  CHECK(status[0] == PF_SAMPLE_OK && rgb[0] == 0.0f && rgb[1] == 0.0f && rgb[2] == 0.0f);
  /* One point light back on in the lit room: light again. */
  lamp.position[0] = 61.0; lamp.position[1] = 3.0; lamp.position[2] = 6.0;
  lamp.intensity_rgb[0] = lamp.intensity_rgb[1] = lamp.intensity_rgb[2] = 40.0f;
  lamp.range_m = 0.0f;
  lights.point_lights = &lamp;
  lights.point_light_count = 1;
  CHECK(pf_relighter_set_lights(relighter, &lights) == PF_OK);
  for (i = 0; i < 3; ++i) CHECK(pf_relighter_update(relighter, 0.1, &relit) == PF_OK);
  CHECK(pf_sample_irradiance_batch(world, positions, normals, 1, rgb, status) == PF_OK);
  CHECK(rgb[0] > 0.01f && isfinite(rgb[0]));
  lights.point_light_count = 1;
  lights.point_lights = NULL;
  CHECK(pf_relighter_set_lights(relighter, &lights) == PF_ERROR_INVALID_ARGUMENT);
  CHECK(pf_relighter_update(relighter, -1.0, NULL) == PF_ERROR_INVALID_ARGUMENT);
  pf_relighter_destroy(relighter);
  pf_world_close(world);
  printf("c api: ok\n");
  return 0;
}
