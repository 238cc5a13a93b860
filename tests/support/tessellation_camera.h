// A camera for tessellator tests: at a position, 1000 pixels per radian.
#pragma once

#include "probeforge/runtime/tessellation_lod.h"

namespace probeforge::testing {

inline runtime::TessellationCamera camera_at(double x, double y, double z) {
  runtime::TessellationCamera c;
  c.position = {x, y, z};
  c.pixels_per_radian = 1000;
  return c;
}

}  // namespace probeforge::testing
