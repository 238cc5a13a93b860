#include "probeforge/bake/capture_benchmark.h"

#include <tbb/info.h>

#include <chrono>

#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_placement.h"

namespace probeforge::bake {

nlohmann::json benchmark_capture(const Scene& scene, const std::string& name, const BakeSettings& settings,
                                 int repetitions) {
  using Clock = std::chrono::steady_clock;
  const ProbePlacement placed = place_probes(scene, settings);
  const RayScene rays(scene);
  CaptureOptions options;
  options.quality = capture_quality(settings);
  options.backface_threshold = settings.probes.backface_threshold;
  std::vector<CapturedProbe> out(placed.to_capture.size());
  double best_capture = 1e300, best_bare = 1e300;
  std::uint64_t capture_rays = 0, bare_rays = 0;
  for (int r = 0; r < std::max(1, repetitions); ++r) {
    // Alternate the two, so drift in machine speed hits both alike.
    CaptureStats stats;
    auto t = Clock::now();
    capture_probes(rays, scene, placed.to_capture, options, out, stats);
    best_capture = std::min(best_capture, std::chrono::duration<double>(Clock::now() - t).count());
    capture_rays = stats.total();
    t = Clock::now();
    bare_rays = cast_capture_rays_bare(rays, placed.to_capture, options.quality);
    best_bare = std::min(best_bare, std::chrono::duration<double>(Clock::now() - t).count());
  }
  const double cores = double(tbb::info::default_concurrency());
  const double capture_rate = double(capture_rays) / best_capture, bare_rate = double(bare_rays) / best_bare;
  auto row = [&](const char* variant, std::uint64_t rays_cast, double seconds, double rate) {
    return nlohmann::json{{"suite", "capture"},
                          {"scene", name},
                          {"triangles", scene.triangles.size()},
                          {"variant", variant},
                          {"quality", quality_name(settings.quality)},
                          {"probes", placed.to_capture.size()},
                          {"rays", rays_cast},
                          {"wall_seconds", seconds},
                          {"rays_per_s", rate},
                          {"rays_per_s_per_core", rate / cores}};
  };
  nlohmann::json rows = nlohmann::json::array();
  rows.push_back(row("capture", capture_rays, best_capture, capture_rate));
  rows.back()["ratio_to_bare_loop"] = capture_rate / bare_rate;
  rows.push_back(row("embree_bare_loop", bare_rays, best_bare, bare_rate));
  return rows;
}

}  // namespace probeforge::bake
