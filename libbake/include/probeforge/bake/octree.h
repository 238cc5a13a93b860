// The sparse probe octree, built by mark and sweep (the talk's "Probe Placement").
//
// Each 64 m chunk is an octree root (level 0). Repeat until nothing is marked: walk the
// leaves; mark a leaf that (inside the bake bounds) overlaps static geometry or lies within
// geometry_margin_m of it (its box grown by the margin on every side), lies within one
// cell edge of a point or spot light (refine_near_lights), or is coarser than the filler
// level; mark a leaf more than one level coarser than a face neighbour (2:1 balance, across
// chunk borders too); split every marked leaf into 8. No leaf is finer than level D, the
// lattice depth (finest edge 64 m / 2^D, never below min_spacing).
//
// Deterministic: the leaves come out sorted, whatever the thread count.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/scene.h"

namespace probeforge::bake {

// World lattice coordinate: chunk * 2^D + chunk-local lattice coordinate.
using LatticeCoord = std::array<std::int64_t, 3>;

struct OctreeLeaf {
  LatticeCoord min;    // world lattice coordinate of the min corner
  std::uint8_t level;  // 0 = a whole chunk
};

// About one probe per leaf, and a probe costs some 10 KB at the bake's peak (bake_memory.h):
// 4M leaves is ~40 GB, past what one machine should be asked for. A sweep that would exceed
// it stops the bake with an error that says what to change, before it allocates; below it,
// the memory estimate checks the bake against max_memory_gib before capture.
inline constexpr std::size_t kMaxOctreeLeaves = std::size_t(1) << 22;

struct OctreeInput {
  const Scene* scene = nullptr;      // triangles to refine around (water included)
  std::vector<ChunkCoord> chunks;    // the roots (chunks_overlapping the bounds)
  Vec3d bounds_min{0, 0, 0}, bounds_max{0, 0, 0};
  std::uint32_t depth = 6;           // D
  int filler_level = -1;             // split leaves coarser than this level; -1: off
  double geometry_margin_m = 0;      // split leaves this close to geometry, as if they overlapped it
  std::vector<Vec3d> refine_points;  // local light positions to refine around
  std::size_t max_leaves = kMaxOctreeLeaves;  // a sweep that would pass it is an error
};

struct Octree {
  std::uint32_t depth = 0;
  std::vector<OctreeLeaf> leaves;  // sorted by (chunk z, y, x), then min (z, y, x)
  std::vector<std::size_t> leaves_per_level;  // D + 1 entries
  std::size_t sweeps = 0;
};

// Edge of a leaf of `level`, in lattice steps.
inline std::int64_t leaf_edge(std::uint32_t depth, std::uint32_t level) {
  return std::int64_t(1) << (depth - level);
}

// The chunk a leaf belongs to.
ChunkCoord chunk_of_leaf(const OctreeLeaf& leaf, std::uint32_t depth);

Octree build_octree(const OctreeInput& input);

// Finds, for every leaf, whether 2:1 balance holds against all six face neighbours; returns
// the number of violating leaf pairs (0 for a balanced tree). For tests and validation.
std::size_t count_balance_violations(const Octree& octree);

}  // namespace probeforge::bake
