#include "probeforge/bake/probe_placement.h"

#include <chrono>
#include <cmath>

#include "probeforge/bake/error.h"
#include "probeforge/bake/kill_volumes.h"

namespace probeforge::bake {

ProbePlacement place_probes(const Scene& scene, const BakeSettings& settings) {
  using Clock = std::chrono::steady_clock;
  ProbePlacement out;
  out.depth = lattice_depth(settings.probes);
  out.bounds_min = scene.bounds_min;
  out.bounds_max = scene.bounds_max;
  if (settings.bounds) {
    out.bounds_min = (*settings.bounds)[0];
    out.bounds_max = (*settings.bounds)[1];
  }
  try {
    out.chunks = chunks_overlapping(out.bounds_min, out.bounds_max);
  } catch (const Error& e) {
    throw Error((settings.bounds ? std::string("settings: bounds: ") : scene.source + ": scene bounds: ") + e.what());
  }

  auto t = Clock::now();
  OctreeInput in;
  in.scene = &scene;
  in.chunks = out.chunks;
  in.bounds_min = out.bounds_min;
  in.bounds_max = out.bounds_max;
  in.depth = out.depth;
  in.geometry_margin_m = settings.probes.geometry_margin_m;
  if (settings.probes.filler_spacing_m > 0)
    in.filler_level = int(std::min<double>(out.depth, std::ceil(std::log2(64.0 / settings.probes.filler_spacing_m))));
  if (settings.probes.refine_near_lights)
    for (const Light& l : scene.lights)
      if (l.type != LightType::directional && l.intensity > 0) in.refine_points.push_back(l.position);
  out.octree = build_octree(in);
  out.octree_seconds = std::chrono::duration<double>(Clock::now() - t).count();

  t = Clock::now();
  out.lattice = build_probe_lattice(out.octree);
  const std::vector<KillBox> kill_boxes = collect_kill_volumes(scene, settings);
  const double cell_m = 64.0 / double(1u << out.depth);
  for (std::size_t p = 0; p < out.lattice.keys.size(); ++p) {
    const Vec3d pos = lattice_position(out.lattice.keys[p], out.depth);
    bool kill = false;
    for (const KillBox& k : kill_boxes) kill = kill || inside_kill_box(k, pos);
    if (kill) {
      ++out.killed;
      continue;
    }
    const double edge_m = cell_m * double(leaf_edge(out.depth, out.lattice.finest_adjacent_level[p]));
    out.to_capture.push_back({pos, out.lattice.keys[p], 0.45 * edge_m});
    out.capture_index.push_back(p);
  }
  out.probes_seconds = std::chrono::duration<double>(Clock::now() - t).count();
  return out;
}

}  // namespace probeforge::bake
