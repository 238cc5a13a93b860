// Probes at leaf corners: one probe per distinct corner, shared by every leaf and every
// chunk that touches it. Corners are deduplicated on the integer lattice (never on float
// positions), so a corner is one probe whatever cell or chunk reaches it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/bake/octree.h"

namespace probeforge::bake {

struct ProbeLattice {
  std::vector<LatticeCoord> keys;  // distinct corners, sorted by (z, y, x)
  std::vector<std::array<std::uint32_t, 8>> leaf_corners;  // per leaf: corner x + 2y + 4z -> key index
  std::vector<std::uint8_t> finest_adjacent_level;  // per probe: the deepest leaf touching it
};

ProbeLattice build_probe_lattice(const Octree& octree);

// World position of a lattice corner, metres (exact: a multiple of a power of two).
Vec3d lattice_position(const LatticeCoord& key, std::uint32_t depth);

}  // namespace probeforge::bake
