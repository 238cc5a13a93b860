// The tessellation benchmark (`probeforge bench --suite tessellate`): libruntime's CPU
// reference tessellator next to two peers, in one run, on the same generated terrain:
//   - OpenMesh's uniform 1-to-4 split, OpenMesh::Subdivider::Uniform::LoopT with
//     update_points = false (new edge points and topology, old points kept);
//   - OpenSubdiv's Bfr::Tessellation pattern for triangles at the same uniform rate (the
//     coordinates and facets of every base face written out).
// At uniform LOD 1 and 2 all three make the same output triangles from the same base mesh
// (4x and 16x). Then the talk's two scenarios, view-dependent: a camera over the terrain with
// the edge-size target bisected until about 600K and 1.3M triangles come out, all five
// passes timed, pool bytes against the talk's 144 MiB for 1.3M triangles. Everything on one
// thread, and the undisplaced tessellator again with tessellate and morph on every thread
// TBB may use (split_tessellation's parts; in the views cull and tally too, in runs of
// triangles; allocate and setup stay on one). The machine's
// memory write bandwidth is measured in the same run, by memset on one thread and on every
// thread, at the start and again between each row's repetitions, and the bytes the
// tessellator writes are set against the row's own: one thread's rows against one thread's
// memset, the threaded rows against the better of the two.
#pragma once

#include <cstddef>

#include <nlohmann/json.hpp>

namespace probeforge::bake {

struct TessellationBenchmarkOptions {
  std::size_t base_triangles = 100000;
  int repetitions = 3;  // best of
};

// One JSON object per measured row: {"suite": "tessellate", "scenario", "variant", ...}.
nlohmann::json benchmark_tessellation(const TessellationBenchmarkOptions& options);

}  // namespace probeforge::bake
