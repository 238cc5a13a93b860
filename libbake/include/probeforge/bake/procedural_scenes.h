// Generated scenes for benchmarks and tests that need more than a handful of triangles.
#pragma once

#include <cstddef>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/sliver_fix.h"

namespace probeforge::bake {

// A rolling heightfield terrain of about `triangles` triangles over a square of side
// `size_m` (centred on x = z = size_m / 2), with a few box "buildings" on it: geometry with
// both open sky and occluders. Deterministic.
Scene make_terrain_scene(std::size_t triangles, double size_m);

// A gently rolling grid of about `triangles` triangles (1 m cells) in which a fraction of
// the interior vertices, chosen by a fixed seed, is pulled to 1 mm from a neighbour, so that
// about `sliver_fraction` of the triangles are needles or caps: the sliver benchmark's mesh.
SliverMesh make_sliver_benchmark_mesh(std::size_t triangles, double sliver_fraction);

}  // namespace probeforge::bake
