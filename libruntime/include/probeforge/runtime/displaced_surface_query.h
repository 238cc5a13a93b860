// The displaced surface for collision and gameplay queries: a ray cast against the base mesh
// (the physics mesh, or any BVH over it) gives a base triangle and barycentrics; this returns
// the point the tessellator would put there, displaced as its material says
// (tessellation_chunks.h, material_displacement), and the displaced surface's normal.
//
// The normal is the cross product of the displaced surface's derivatives along the
// triangle's two barycentric directions (central differences, step 2^-10), turned to the base
// triangle's front; where they vanish it falls back to the interpolated vertex normal.
#pragma once

#include <array>
#include <cstdint>

#include "probeforge/runtime/tessellation_chunks.h"

namespace probeforge::runtime {

struct DisplacedSurfacePoint {
  bool ok = false;  // false: no such triangle, or u, v not finite
  std::array<float, 3> position{};  // frame metres, like the mesh
  std::array<float, 3> normal{};    // unit
};

// (u, v) are the weights of the triangle's vertices 0 and 1 (vertex 2: 1 - u - v), as the
// SubD vertex stores them; points slightly outside the triangle (a ray cast's rounding) are
// clamped onto it.
DisplacedSurfacePoint displaced_surface_point(const TessellationBaseMesh& mesh, std::uint32_t triangle, float u,
                                              float v);

}  // namespace probeforge::runtime
