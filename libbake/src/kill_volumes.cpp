#include "probeforge/bake/kill_volumes.h"

#include <cmath>

#include "transform.h"

namespace probeforge::bake {

std::vector<KillBox> collect_kill_volumes(const Scene& scene, const BakeSettings& settings) {
  std::vector<KillBox> out;
  for (const OrientedBox& b : settings.kill_volumes) {
    KillBox k;
    k.center = b.center;
    k.half_extents_m = b.half_extents_m;
    const Transform r = trs_transform({0, 0, 0}, b.rotation, {1, 1, 1});
    for (int a = 0; a < 3; ++a) k.axis[a] = {r[a * 4 + 0], r[a * 4 + 1], r[a * 4 + 2]};
    out.push_back(k);
  }
  for (const NodeInfo& n : scene.nodes) {
    if (!n.extras.is_object() || !n.extras.contains("kill_volume") || n.extras["kill_volume"] != true) continue;
    KillBox k;
    const Transform& m = n.world_from_node;
    k.center = {m[12], m[13], m[14]};
    for (int a = 0; a < 3; ++a) {
      const Vec3d col{m[a * 4 + 0], m[a * 4 + 1], m[a * 4 + 2]};
      k.half_extents_m[a] = std::sqrt(dot(col, col));
      k.axis[a] = normalize(col);
    }
    out.push_back(k);
  }
  return out;
}

bool inside_kill_box(const KillBox& box, const Vec3d& p) {
  const Vec3d d = sub(p, box.center);
  for (int a = 0; a < 3; ++a)
    if (std::fabs(dot(d, box.axis[a])) > box.half_extents_m[a] * (1 + 1e-12)) return false;
  return true;
}

}  // namespace probeforge::bake
