// Triangle / axis-aligned box overlap by the separating axis theorem (Akenine-Moller,
// "Fast 3D Triangle-Box Overlap Testing", 2001): 3 box axes, the triangle normal and the 9
// edge cross products. Boxes are closed: a triangle that only touches a face, an edge or a
// corner overlaps, so a triangle lying exactly on a face between two cells marks both, and
// always both. Computed in double relative to the box centre, with the box grown by a
// relative 1e-9 of its size so touching contacts survive rounding for geometry 10 km out.
#pragma once

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

bool triangle_overlaps_box(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& box_min,
                           const Vec3d& box_max);

}  // namespace probeforge::bake
