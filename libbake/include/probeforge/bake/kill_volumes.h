// Kill volumes: hand-placed boxes inside which no probe is kept (the talk's "Hand placed
// kill volumes"). From settings (`kill_volumes`) and from glTF nodes whose extras say
// {"kill_volume": true}: such a node's box is its world transform applied to the cube
// [-1, 1]^3 (Blender's cube empty), and its mesh, if any, is not baked as geometry.
#pragma once

#include <array>
#include <vector>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {

struct KillBox {
  Vec3d center{0, 0, 0};
  std::array<Vec3d, 3> axis{};  // unit axes
  Vec3d half_extents_m{0, 0, 0};
};

std::vector<KillBox> collect_kill_volumes(const Scene& scene, const BakeSettings& settings);

// Closed box: a point on a face is inside.
bool inside_kill_box(const KillBox& box, const Vec3d& p);

}  // namespace probeforge::bake
