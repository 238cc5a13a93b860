// Scenes built directly in memory (no file), for the octree and capture tests.
#pragma once

#include "probeforge/bake/scene.h"

namespace probeforge::testing {

// Adds one triangle with its own three vertices to `s` (one primitive, one material).
inline void add_triangle(bake::Scene& s, const bake::Vec3d& a, const bake::Vec3d& b, const bake::Vec3d& c) {
  if (s.materials.empty()) {
    s.materials.push_back(bake::Material{});
    s.primitives.push_back(bake::Primitive{});
  }
  const std::uint32_t base = std::uint32_t(s.positions.size());
  for (const bake::Vec3d& p : {a, b, c}) {
    s.positions.push_back(p);
    s.normals.push_back({0, 1, 0});
    s.uvs.push_back({0, 0});
  }
  s.triangles.push_back({base, base + 1, base + 2});
  s.triangle_primitive.push_back(0);
  s.primitives[0].vertex_count += 3;
  s.primitives[0].triangle_count += 1;
  bake::update_bounds(s);
}

// A square 2 half_m on a side at y = 0, front face +Y (two triangles).
inline void add_ground_square(bake::Scene& s, double half_m) {
  add_triangle(s, {-half_m, 0, -half_m}, {half_m, 0, half_m}, {half_m, 0, -half_m});
  add_triangle(s, {-half_m, 0, -half_m}, {-half_m, 0, half_m}, {half_m, 0, half_m});
}

// A closed box with outward faces.
inline void add_box(bake::Scene& s, const bake::Vec3d& lo, const bake::Vec3d& hi) {
  auto corner = [&](int i) {
    return bake::Vec3d{(i & 1) ? hi[0] : lo[0], (i & 2) ? hi[1] : lo[1], (i & 4) ? hi[2] : lo[2]};
  };
  static const int faces[12][3] = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
                                   {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
  for (const auto& f : faces) add_triangle(s, corner(f[0]), corner(f[1]), corner(f[2]));
}

}  // namespace probeforge::testing
