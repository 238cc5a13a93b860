// Generated scenes for benchmarks and tests that need more than a handful of triangles.
#pragma once

#include <cstddef>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

// A rolling heightfield terrain of about `triangles` triangles over a square of side
// `size_m` (centred on x = z = size_m / 2), with a few box "buildings" on it: geometry with
// both open sky and occluders. Deterministic.
Scene make_terrain_scene(std::size_t triangles, double size_m);

}  // namespace probeforge::bake
