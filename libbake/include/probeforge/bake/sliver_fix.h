// Sliver fix-up with OpenMesh: remove the needles and caps sliver_metrics.h flags without
// moving what must not move, so the tessellator stops over-spending on them.
//
// Moves, repeated in passes until a pass changes nothing (or max_passes):
// - needle or degenerate triangle: collapse its shortest edge, removing the end that is not
//   locked into the other (OpenMesh's is_collapse_ok keeps the mesh manifold);
// - cap: flip the edge opposite its largest angle when the two triangles across it are
//   nearly coplanar and the flip passes the Delaunay test (opposite angles summing past 180
//   degrees); otherwise split that edge at the foot of the apex and collapse the apex onto the
//   foot (the apex moves by the cap's height), undoing the split if the collapse is refused.
// Each move is kept only if, over the triangles it touches, the number of slivers goes down,
// no triangle that was fine becomes a sliver, no triangle's normal turns by more than 60
// degrees, and the surface moves by at most the tolerance (the distance from each removed or
// flipped-away vertex to the new triangles, bounding the local Hausdorff distance).
//
// Locked (never moved, never removed, their edges never flipped): boundary vertices, both
// ends of a sharp crease (dihedral angle above crease_angle_deg), vertices where materials
// meet (groups), UV seam vertices (one position, several UVs), and vertices the caller locks (the
// talk's vertex-colour displacement locks). Corner UVs of kept vertices are never changed;
// a split interpolates the UVs of the edge it splits on each side.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/sliver_metrics.h"

namespace probeforge::bake {

struct SliverMesh {
  std::vector<Vec3d> positions;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::array<Vec2f, 3>> corner_uvs;  // per triangle corner
  std::vector<std::uint32_t> group;              // per triangle: where two groups meet is locked
  std::vector<std::uint8_t> locked;              // per vertex, 1: never move it; may be empty
};

// The scene's triangles with coincident vertices welded (exactly equal positions), so seams
// and material borders become shared vertices the fix can see, each corner keeping its UV;
// a triangle's group is its primitive (one material each, so material borders are locked).
// A vertex whose COLOR_0 red is below 1 (a displacement lock) is locked.
SliverMesh sliver_mesh_from_scene(const Scene& scene);

struct SliverFixSettings {
  SliverThresholds thresholds;
  double crease_angle_deg = 30;
  // How far the surface may move: this fraction of the fixed triangle's longest edge, and
  // never more than tolerance_max_m.
  double tolerance_relative = 0.05;
  double tolerance_max_m = 0.01;
  int max_passes = 8;
};

struct SliverFixReport {
  SliverSummary before, after;
  std::size_t collapses = 0, flips = 0, splits = 0, passes = 0;
  std::size_t locked_vertices = 0;
  std::size_t unfixable_triangles = 0;  // left as they were: not manifold where they sit
  double max_surface_distance_m = 0;    // the largest local distance a kept move caused
};

SliverSummary summarize_slivers(const SliverMesh& mesh, const SliverThresholds& t);

SliverFixReport fix_slivers(SliverMesh& mesh, const SliverFixSettings& settings);

// The fix on a scene in place (the bake's slivers.fix): welds, fixes, and writes back one
// vertex per position, UV and primitive, with the normal the input had there; primitives
// keep their triangles, in their order.
SliverFixReport fix_scene_slivers(Scene& scene, const SliverFixSettings& settings);

}  // namespace probeforge::bake
