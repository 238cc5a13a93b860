#include "probeforge/bake/bake.h"

#include <signal.h>
#include <sys/resource.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <set>

#include "probeforge/bake/bake_memory.h"
#include "probeforge/bake/bake_plan.h"
#include "probeforge/bake/chunk_assembly.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_lighting.h"
#include "probeforge/bake/probe_placement.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/sliver_fix.h"
#include "probeforge/bake/sliver_metrics.h"
#include "probeforge/bake/tessellation_base_mesh.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/version.h"

namespace probeforge::bake {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

nlohmann::json scene_summary(const Scene& scene) {
  std::size_t directional = 0, point = 0, spot = 0;
  for (const Light& l : scene.lights) {
    directional += l.type == LightType::directional;
    point += l.type == LightType::point;
    spot += l.type == LightType::spot;
  }
  return {{"source", scene.source},
          {"triangles", scene.triangles.size()},
          {"vertices", scene.positions.size()},
          {"primitives", scene.primitives.size()},
          {"materials", scene.materials.size()},
          {"textures", scene.textures.size()},
          {"lights", {{"directional", directional}, {"point", point}, {"spot", spot}}},
          {"degenerate_triangles", scene.stats.degenerate_triangles},
          {"skipped_primitives", scene.stats.skipped_primitives},
          {"bounds_min_m", scene.bounds_min},
          {"bounds_max_m", scene.bounds_max}};
}

void report_progress(const BakeOptions& options, const char* pass, std::size_t done, std::size_t total) {
  if (options.progress) options.progress(BakeProgress{pass, done, total});
}

}  // namespace

BakeResult run_bake(const BakeSettings& settings, const BakeOptions& options) {
  BakeResult result;
  nlohmann::json passes = nlohmann::json::array();

  auto t = Clock::now();
  report_progress(options, "import", 0, 1);
  Scene scene = import_scene_file(settings.scene);
  if (scene.stats.degenerate_triangles == scene.triangles.size())
    throw Error(scene.source + ": all " + std::to_string(scene.triangles.size()) +
                " triangles are degenerate (zero area or a repeated vertex): nothing to bake");
  passes.push_back({{"name", "import"}, {"wall_seconds", seconds_since(t)}});

  // Slivers: always measured (cheap), fixed before anything else sees the scene if asked.
  t = Clock::now();
  nlohmann::json slivers;
  {
    SliverSummary before;
    (void)scene_quality(scene, settings.slivers.thresholds, before);
    slivers = {{"before", sliver_summary_to_json(before)}, {"fixed", settings.slivers_fix}};
    if (settings.slivers_fix) {
      report_progress(options, "slivers", 0, 1);
      const SliverFixReport fix = fix_scene_slivers(scene, settings.slivers);
      slivers["after"] = sliver_summary_to_json(fix.after);
      slivers["collapses"] = fix.collapses;
      slivers["flips"] = fix.flips;
      slivers["locked_vertices"] = fix.locked_vertices;
      slivers["unfixable_triangles"] = fix.unfixable_triangles;
      slivers["max_surface_distance_m"] = fix.max_surface_distance_m;
    }
  }
  passes.push_back({{"name", "slivers"}, {"wall_seconds", seconds_since(t)}});

  t = Clock::now();
  const BakePlan plan = plan_bake(scene, settings);
  passes.push_back({{"name", "plan"}, {"wall_seconds", seconds_since(t)}});

  const runtime::LightSet lights = collect_lights(scene, settings);
  // Displaced materials: checked now, before any ray, so a bad description fails early.
  const std::vector<DisplacedMaterial> displaced =
      plan.enabled(formats::kChannelDisplacement) ? displaced_materials(scene, scene.stats.warnings)
                                                  : std::vector<DisplacedMaterial>{};

  // Octree by mark and sweep, probes at its corners, kill volumes.
  report_progress(options, "octree", 0, 1);
  const ProbePlacement placed = place_probes(scene, settings);
  const std::uint32_t depth = placed.depth;
  const Vec3d lo = placed.bounds_min, hi = placed.bounds_max;
  const std::vector<ChunkCoord>& coords = placed.chunks;
  const Octree& octree = placed.octree;
  const ProbeLattice& lattice = placed.lattice;
  const std::vector<ProbeToCapture>& to_capture = placed.to_capture;
  const std::vector<std::size_t>& capture_index = placed.capture_index;
  const std::size_t killed = placed.killed;
  std::vector<ProbeOutcome> outcomes(lattice.keys.size());
  for (ProbeOutcome& o : outcomes) o.pruned_reason = formats::kPrunedKillVolume;  // until captured
  passes.push_back({{"name", "octree"}, {"wall_seconds", placed.octree_seconds}, {"sweeps", octree.sweeps},
                    {"leaves", octree.leaves.size()}});
  passes.push_back({{"name", "probes"}, {"wall_seconds", placed.probes_seconds}});

  // The tessellator's base meshes from the surface as modelled; then shadows and GI see it
  // at the talk's "forced min displacement" (tessellation_base_mesh.h).
  t = Clock::now();
  TessellationStats tess_stats;
  std::map<ChunkCoord, TessellationChunk> tess_chunks =
      build_tessellation_chunks(scene, displaced, settings.slivers.thresholds, coords, tess_stats);
  const std::size_t forced_vertices = force_min_displacement(scene, displaced);
  passes.push_back({{"name", "tessellation"}, {"wall_seconds", seconds_since(t)}});

  // Memory: fail now, with what to change, rather than after minutes of capture.
  const BakeMemoryEstimate memory = estimate_bake_memory(scene, placed, plan.enabled(formats::kChannelIrradianceMap));
  if (settings.max_memory_gib > 0)
    check_bake_memory(memory, std::uint64_t(settings.max_memory_gib * double(1ull << 30)), "max_memory_gib");
  else
    check_bake_memory(memory, physical_memory_bytes(), "this machine's memory");

  // G-buffer capture, with relocation of probes inside geometry.
  t = Clock::now();
  CaptureOptions capture_options;
  capture_options.quality = capture_quality(settings);
  capture_options.backface_threshold = settings.probes.backface_threshold;
  if (plan.enabled(formats::kChannelSun)) {
    if (settings.sun) {
      capture_options.sun_direction = settings.sun->direction;
    } else {
      for (const Light& l : scene.lights)
        if (l.type == LightType::directional) {
          capture_options.sun_direction = Vec3d{-l.direction[0], -l.direction[1], -l.direction[2]};
          break;
        }
    }
  }
  // Point and spot lights traced per texel by shadow rays (formats' "Local light factors").
  if (settings.local_light_shadows == BakeSettings::LocalShadows::rays) capture_options.local_lights = lights.locals;
  report_progress(options, "capture", 0, to_capture.size());
  const auto bvh_start = Clock::now();
  const RayScene rays(scene);
  const double bvh_seconds = seconds_since(bvh_start);
  std::vector<CapturedProbe> captured(to_capture.size());
  CaptureStats ray_stats;
  std::mutex progress_mutex;
  const std::size_t step = std::max<std::size_t>(1, to_capture.size() / 100);
  capture_probes(rays, scene, to_capture, capture_options, captured, ray_stats, [&](std::size_t done) {
    if (done % step != 0 && done != to_capture.size()) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    report_progress(options, "capture", done, to_capture.size());
  });
  const double capture_seconds = seconds_since(t);
  std::size_t relocated = 0, inside = 0;
  for (std::size_t i = 0; i < captured.size(); ++i) {
    ProbeOutcome& o = outcomes[capture_index[i]];
    if (captured[i].inside) {
      ++inside;
      o.pruned_reason = formats::kPrunedInsideGeometry;
      continue;
    }
    o.kept = true;
    o.relocated = captured[i].relocated;
    relocated += o.relocated;
    o.offset = captured[i].offset;
    o.gbuffer = &captured[i].gbuffer;
    o.depth = &captured[i].depth;
    if (!capture_options.local_lights.empty()) o.light_factors = &captured[i].light_factors;
  }
  const double capture_ray_seconds = std::max(capture_seconds - bvh_seconds, 1e-9);
  passes.push_back({{"name", "capture"},
                    {"wall_seconds", capture_seconds},
                    {"bvh_build_seconds", bvh_seconds},
                    {"rays", ray_stats.total()},
                    {"gbuffer_rays", ray_stats.gbuffer_rays.load()},
                    {"depth_rays", ray_stats.depth_rays.load()},
                    {"sun_rays", ray_stats.sun_rays.load()},
                    {"relocation_rays", ray_stats.relocation_rays.load()},
                    {"light_shadow_rays", ray_stats.light_shadow_rays.load()},
                    {"light_shadow_rays_per_texel", capture_options.local_lights.empty() ? 0 : capture_options.quality.light_shadow_rays_per_texel},
                    {"rays_per_s", double(ray_stats.total()) / capture_ray_seconds},
                    {"gbuffer_rays_per_texel", capture_options.quality.gbuffer_rays_per_texel},
                    {"depth_rays_per_texel", capture_options.quality.depth_rays_per_texel}});

  // Channels stored: what the plan enabled and the capture really produced.
  std::uint32_t channel_mask = 0;
  if (plan.enabled(formats::kChannelSky)) channel_mask |= formats::kChannelSky;
  if (capture_options.sun_direction) channel_mask |= formats::kChannelSun;
  if (rays.has_water()) channel_mask |= formats::kChannelWater;

  t = Clock::now();
  AssemblyStats assembly;
  if (!lights.locals.empty() || !lights.boxes.empty() || !lights.areas.empty()) channel_mask |= formats::kChannelLocalLights;
  if (plan.enabled(formats::kChannelSound)) channel_mask |= formats::kChannelSound;
  if (has_any_light(lights) && settings.bounces > 0) channel_mask |= formats::kChannelBounces;
  if (has_any_light(lights) && settings.irradiance_map) channel_mask |= formats::kChannelIrradianceMap;
  if (has_any_light(lights) && settings.dominant_light) channel_mask |= formats::kChannelDominantLight;
  std::vector<formats::ChunkData> chunk_data =
      assemble_chunks(octree, lattice, outcomes, coords, lo, hi, channel_mask, assembly, capture_options.local_lights);
  // The chunks hold their own copies now: free the captures before lighting allocates.
  for (ProbeOutcome& o : outcomes) o.gbuffer = nullptr, o.depth = nullptr, o.light_factors = nullptr;
  std::vector<CapturedProbe>().swap(captured);
  for (formats::ChunkData& chunk : chunk_data) {
    const auto it = tess_chunks.find({chunk.info.coord[0], chunk.info.coord[1], chunk.info.coord[2]});
    if (it == tess_chunks.end()) continue;
    chunk.tess_materials = std::move(it->second.materials);
    chunk.tess_vertices = std::move(it->second.vertices);
    chunk.tess_triangles = std::move(it->second.triangles);
    chunk.tess_heights = std::move(it->second.heights);
    chunk.channel_mask |= formats::kChannelDisplacement;
    channel_mask |= formats::kChannelDisplacement;
  }
  std::map<ChunkCoord, TessellationChunk>().swap(tess_chunks);
  passes.push_back({{"name", "prune"}, {"wall_seconds", seconds_since(t)}});

  // Lighting: only when something emits light.
  t = Clock::now();
  LightingStats lighting;
  if (has_any_light(lights)) {
    report_progress(options, "lighting", 0, 1);
    light_chunks(chunk_data, lights, settings.bounces, settings.irradiance_map, settings.dominant_light, lighting);
  }
  passes.push_back({{"name", "lighting"},
                    {"wall_seconds", seconds_since(t)},
                    {"passes", lighting.passes},
                    {"bounces", has_any_light(lights) ? settings.bounces : 0},
                    {"local_lights", lights.locals.size()},
                    {"texels_lit_by_local_lights", lighting.texels_lit_by_locals},
                    {"local_lights_culled", lighting.lights_culled},
                    {"texels_shadowed_from_local_lights", lighting.texels_shadowed},
                    {"local_lights_lit_by_factors", lighting.lights_by_factors},
                    {"gi_samples", lighting.gi_samples},
                    {"hanging_probes", lighting.hanging_probes}});

  // Nothing below may fail on the input: every check happened above, so a bad scene or bad
  // settings leave the output folder untouched.
  t = Clock::now();
  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (!std::filesystem::is_directory(options.output_dir, ec))
    throw Error(options.output_dir.string() + ": cannot create the output folder");
  formats::Manifest manifest;
  manifest.lattice_depth = depth;
  manifest.channel_mask = channel_mask;
  std::uint64_t light_factor_bytes = 0;
  for (std::size_t i = 0; i < chunk_data.size(); ++i) {
    const formats::ChunkData& chunk = chunk_data[i];
    light_factor_bytes += chunk.local_lights.size() * sizeof(formats::BakedLocalLight) +
                        chunk.probe_light_lists.size() * sizeof(formats::ProbeLightList) +
                        chunk.probe_light_factors.size() * sizeof(formats::ProbeLightFactors);
    const std::vector<std::byte> bytes = formats::encode_chunk(chunk);
    formats::ManifestEntry entry;
    std::copy(chunk.info.coord, chunk.info.coord + 3, entry.coord);
    entry.channel_mask = chunk.channel_mask;
    entry.file_size = bytes.size();
    entry.file_crc32 = formats::crc32(bytes);
    entry.file_name = formats::chunk_file_name(chunk.info.coord, entry.file_crc32);
    if (formats::Status s = formats::write_file_atomic(options.output_dir / entry.file_name, bytes); !s)
      throw Error(s.message);
    if (options.file_written) options.file_written(options.output_dir / entry.file_name);
    result.bytes_written += bytes.size();
    manifest.chunks.push_back(std::move(entry));
    report_progress(options, "write", i + 1, chunk_data.size());
  }
  const std::vector<std::byte> manifest_bytes = formats::encode_manifest(manifest);
  if (formats::Status s =
          formats::write_file_atomic(options.output_dir / formats::kManifestFileName, manifest_bytes);
      !s)
    throw Error(s.message);
  if (options.file_written) options.file_written(options.output_dir / formats::kManifestFileName);
  result.bytes_written += manifest_bytes.size();
  result.chunks_written = manifest.chunks.size();
  std::set<std::string> named;
  for (const formats::ManifestEntry& e : manifest.chunks) named.insert(e.file_name);
  // The manifest is in place: chunk files it does not name (an earlier bake's, or a killed
  // bake's) go, and so do temporary files of writers that are no longer running.
  std::vector<std::filesystem::path> stale;
  for (const auto& item : std::filesystem::directory_iterator(options.output_dir, ec)) {
    const std::string name = item.path().filename().string();
    if (item.path().extension() == ".pfc" && !named.count(name)) stale.push_back(item.path());
    const std::size_t tmp = name.rfind(".tmp.");
    if (name.front() == '.' && tmp != std::string::npos) {
      const std::string pid = name.substr(tmp + 5);
      if (!pid.empty() && pid.find_first_not_of("0123456789") == std::string::npos && pid.size() < 10 &&
          ::kill(::pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH)
        stale.push_back(item.path());
    }
  }
  for (const std::filesystem::path& p : stale) std::filesystem::remove(p, ec);
  passes.push_back({{"name", "write"}, {"wall_seconds", seconds_since(t)}, {"bytes", result.bytes_written}});

  result.warnings = scene.stats.warnings;
  nlohmann::json& r = result.report;
  r["probeforge_version"] = kVersionString;
  r["format_version"] = formats::kFormatVersion;
  r["settings"] = settings_to_json(settings);
  r["scene"] = scene_summary(scene);
  r["slivers"] = slivers;
  r["tessellation"] = {{"displaced_materials", displaced.size()},
                       {"triangles", tess_stats.triangles},
                       {"vertices", tess_stats.vertices},
                       {"needles", tess_stats.needles},
                       {"caps", tess_stats.caps},
                       {"degenerate", tess_stats.degenerate},
                       {"outside_baked_chunks", tess_stats.outside_baked_chunks},
                       {"forced_min_displacement_vertices", forced_vertices}};
  r["plan"] = plan_to_json(plan);
  // What the chunks really hold: a planned effect whose data has not been baked yet (the
  // lighting channels, until lighting lands) says so.
  for (auto& [name, entry] : r["plan"].items())
    for (std::uint32_t bit = 1; bit <= formats::kKnownChannels; bit <<= 1)
      if (formats::channel_name(bit) == name) entry["stored"] = (channel_mask & bit) != 0;
  r["lattice_depth"] = depth;
  nlohmann::json per_level = nlohmann::json::array();
  for (std::size_t level = 0; level < octree.leaves_per_level.size(); ++level)
    per_level.push_back({{"level", level}, {"edge_m", 64.0 / double(1u << level)}, {"leaves", octree.leaves_per_level[level]}});
  r["cells"] = {{"generated", octree.leaves.size()},
                {"removed_no_valid_probe", assembly.cells_removed},
                {"kept", assembly.cells_kept},
                {"per_level", per_level}};
  std::vector<std::size_t> probes_per_level(depth + 1, 0);
  for (std::size_t p = 0; p < lattice.keys.size(); ++p)
    if (outcomes[p].kept) probes_per_level[lattice.finest_adjacent_level[p]] += 1;
  r["probes"] = {{"generated", lattice.keys.size()},
                 {"removed_kill_volume", killed},
                 {"removed_inside_geometry", inside},
                 {"relocated", relocated},
                 {"kept", lattice.keys.size() - killed - inside},
                 {"stored_records", assembly.probe_records},
                 {"kept_per_finest_adjacent_level", probes_per_level}};
  r["finest_cell_m"] = 64.0 / double(1u << depth);
  r["passes"] = passes;
  {
    struct rusage usage {};
    if (::getrusage(RUSAGE_SELF, &usage) == 0)  // ru_maxrss is in KiB on Linux
      r["resources"] = {{"peak_resident_bytes", std::uint64_t(usage.ru_maxrss) * 1024}};
    r["resources"]["estimated_peak_bytes"] = memory.peak_bytes;
  }
  r["output"] = {{"folder", options.output_dir.string()},
                 {"chunks", result.chunks_written},
                 {"bytes", result.bytes_written},
                 {"channel_mask", manifest.channel_mask},
                 // What a sampler reads per probe, and what only relighting needs.
                 {"sampling_bytes_per_probe",
                  sizeof(formats::Probe) + sizeof(formats::ProbeDepth) + (has_any_light(lights) ? sizeof(formats::ProbeSh) : 0)},
                 // G-buffer and, with local light shadow rays, the mean of the light factors.
                 {"relighting_bytes_per_probe",
                  double(sizeof(formats::ProbeGBuffer)) +
                      double(light_factor_bytes) / double(std::max<std::size_t>(1, assembly.probe_records))},
                 {"light_factor_bytes", light_factor_bytes}};
  r["warnings"] = result.warnings;
  return result;
}

}  // namespace probeforge::bake
