// Probe placement for a scene and its settings: the chunks of the bake region, the octree,
// the lattice probes at leaf corners and the kill volumes, ready for capture. Shared by the
// bake and the capture benchmark, so both place probes the same way.
#pragma once

#include <vector>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/octree.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_lattice.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {

struct ProbePlacement {
  std::uint32_t depth = 0;
  Vec3d bounds_min{0, 0, 0}, bounds_max{0, 0, 0};
  std::vector<ChunkCoord> chunks;
  Octree octree;
  ProbeLattice lattice;
  std::vector<ProbeToCapture> to_capture;  // every probe outside the kill volumes
  std::vector<std::size_t> capture_index;  // to_capture[i] is lattice probe capture_index[i]
  std::size_t killed = 0;                  // probes inside kill volumes
  double octree_seconds = 0, probes_seconds = 0;
};

// Throws bake::Error for bounds that are not a finite box or span too many chunks.
ProbePlacement place_probes(const Scene& scene, const BakeSettings& settings);

}  // namespace probeforge::bake
