#include "probeforge/bake/scene.h"

#include <algorithm>
#include <limits>

#include "transform.h"

namespace probeforge::bake {

bool is_degenerate_triangle(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  // Edges are differences of nearby points, so they stay exact far from the origin; the
  // area test is relative to the longest edge, so it does not depend on the scene's scale.
  const Vec3d e0 = sub(b, a), e1 = sub(c, a), e2 = sub(c, b);
  const double longest2 = std::max({dot(e0, e0), dot(e1, e1), dot(e2, e2)});
  if (!(longest2 > 0)) return true;  // all three points coincide
  const Vec3d n = cross(e0, e1);
  // |n| = 2 * area; a triangle whose area is below 1e-12 of its longest edge squared has a
  // height under about 2e-12 of its length: collinear to double precision.
  return dot(n, n) <= 1e-24 * longest2 * longest2 || a == b || b == c || a == c;
}

void update_bounds(Scene& scene) {
  const double inf = std::numeric_limits<double>::infinity();
  Vec3d lo{inf, inf, inf}, hi{-inf, -inf, -inf};
  for (const auto& tri : scene.triangles)
    for (std::uint32_t v : tri)
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], scene.positions[v][c]);
        hi[c] = std::max(hi[c], scene.positions[v][c]);
      }
  scene.bounds_min = lo;
  scene.bounds_max = hi;
}

}  // namespace probeforge::bake
