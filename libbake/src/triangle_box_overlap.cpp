#include "probeforge/bake/triangle_box_overlap.h"

#include <algorithm>
#include <cmath>

namespace probeforge::bake {
namespace {

// Projects the three vertices and the box on `axis`; true if the intervals are disjoint.
bool separated(const Vec3d& axis, const Vec3d v[3], const Vec3d& h) {
  const double p0 = axis[0] * v[0][0] + axis[1] * v[0][1] + axis[2] * v[0][2];
  const double p1 = axis[0] * v[1][0] + axis[1] * v[1][1] + axis[2] * v[1][2];
  const double p2 = axis[0] * v[2][0] + axis[1] * v[2][1] + axis[2] * v[2][2];
  const double r = h[0] * std::fabs(axis[0]) + h[1] * std::fabs(axis[1]) + h[2] * std::fabs(axis[2]);
  return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
}

}  // namespace

bool triangle_overlaps_box(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& box_min,
                           const Vec3d& box_max) {
  Vec3d centre, h;
  double size = 0;
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (box_min[k] + box_max[k]);
    h[k] = 0.5 * (box_max[k] - box_min[k]);
    size = std::max(size, h[k]);
  }
  for (int k = 0; k < 3; ++k) h[k] += 1e-9 * size;
  const Vec3d v[3] = {{a[0] - centre[0], a[1] - centre[1], a[2] - centre[2]},
                      {b[0] - centre[0], b[1] - centre[1], b[2] - centre[2]},
                      {c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]}};
  // Box face normals: the triangle's bounding box against the box.
  for (int k = 0; k < 3; ++k) {
    if (std::min({v[0][k], v[1][k], v[2][k]}) > h[k] || std::max({v[0][k], v[1][k], v[2][k]}) < -h[k]) return false;
  }
  const Vec3d e[3] = {{v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]},
                      {v[2][0] - v[1][0], v[2][1] - v[1][1], v[2][2] - v[1][2]},
                      {v[0][0] - v[2][0], v[0][1] - v[2][1], v[0][2] - v[2][2]}};
  // Triangle normal (zero for a degenerate triangle: then the edge axes decide).
  const Vec3d n{e[0][1] * e[1][2] - e[0][2] * e[1][1], e[0][2] * e[1][0] - e[0][0] * e[1][2],
                e[0][0] * e[1][1] - e[0][1] * e[1][0]};
  if (separated(n, v, h)) return false;
  // The nine cross products of box axes and triangle edges.
  for (const Vec3d& edge : e) {
    const Vec3d axes[3] = {{0, -edge[2], edge[1]}, {edge[2], 0, -edge[0]}, {-edge[1], edge[0], 0}};
    for (const Vec3d& axis : axes)
      if (separated(axis, v, h)) return false;
  }
  return true;
}

}  // namespace probeforge::bake
