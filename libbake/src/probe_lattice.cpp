#include "probeforge/bake/probe_lattice.h"

#include <algorithm>
#include <tuple>

namespace probeforge::bake {
namespace {

bool zyx_less(const LatticeCoord& a, const LatticeCoord& b) {
  return std::tie(a[2], a[1], a[0]) < std::tie(b[2], b[1], b[0]);
}

}  // namespace

Vec3d lattice_position(const LatticeCoord& key, std::uint32_t depth) {
  const double cell_m = 64.0 / double(std::int64_t(1) << depth);
  return {double(key[0]) * cell_m, double(key[1]) * cell_m, double(key[2]) * cell_m};
}

ProbeLattice build_probe_lattice(const Octree& octree) {
  ProbeLattice out;
  const std::uint32_t D = octree.depth;
  std::vector<LatticeCoord> all;
  all.reserve(octree.leaves.size() * 8);
  for (const OctreeLeaf& leaf : octree.leaves) {
    const std::int64_t e = leaf_edge(D, leaf.level);
    for (int k = 0; k < 8; ++k)
      all.push_back({leaf.min[0] + (k & 1) * e, leaf.min[1] + ((k >> 1) & 1) * e, leaf.min[2] + ((k >> 2) & 1) * e});
  }
  out.keys = all;
  std::sort(out.keys.begin(), out.keys.end(), zyx_less);
  out.keys.erase(std::unique(out.keys.begin(), out.keys.end()), out.keys.end());
  out.leaf_corners.resize(octree.leaves.size());
  out.finest_adjacent_level.assign(out.keys.size(), 0);
  for (std::size_t i = 0; i < octree.leaves.size(); ++i)
    for (int k = 0; k < 8; ++k) {
      const LatticeCoord& c = all[i * 8 + std::size_t(k)];
      const auto it = std::lower_bound(out.keys.begin(), out.keys.end(), c, zyx_less);
      const std::uint32_t index = std::uint32_t(it - out.keys.begin());
      out.leaf_corners[i][std::size_t(k)] = index;
      out.finest_adjacent_level[index] = std::max(out.finest_adjacent_level[index], octree.leaves[i].level);
    }
  return out;
}

}  // namespace probeforge::bake
