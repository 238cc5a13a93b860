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
#include "probeforge/bake/chunk_jobs.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_lighting.h"
#include "probeforge/bake/probe_placement.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/lamp_photons.h"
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

// What every entry point does first: import, slivers, the effects plan, the lights and the
// probe placement (all cheap next to the capture; a chunk job and the merge repeat them and
// get the same octree and probes).
struct Prepared {
  Scene scene;
  nlohmann::json passes = nlohmann::json::array();
  nlohmann::json slivers;
  std::uint64_t input_hash = 0;  // bake_input_hash(), before the slivers fix changes the scene
  BakePlan plan;
  runtime::LightSet lights;
  std::vector<DisplacedMaterial> displaced;
  ProbePlacement placed;
  // For chunk_input_hash(): the positions as the capture sees them before the forced
  // displacement, and how far that moves a vertex at most.
  std::vector<Vec3d> positions;
  double margin_m = 0;
};

Prepared prepare(const BakeSettings& settings, const BakeOptions& options) {
  Prepared prep;
  nlohmann::json& passes = prep.passes;
  Scene& scene = prep.scene;
  auto t = Clock::now();
  report_progress(options, "import", 0, 1);
  scene = import_scene_file(settings.scene);
  if (scene.stats.degenerate_triangles == scene.triangles.size())
    throw Error(scene.source + ": all " + std::to_string(scene.triangles.size()) +
                " triangles are degenerate (zero area or a repeated vertex): nothing to bake");
  passes.push_back({{"name", "import"}, {"wall_seconds", seconds_since(t)}});
  prep.input_hash = bake_input_hash(scene, settings);

  // Slivers: always measured (cheap), fixed before anything else sees the scene if asked.
  t = Clock::now();
  nlohmann::json& slivers = prep.slivers;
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
  prep.plan = plan_bake(scene, settings);
  passes.push_back({{"name", "plan"}, {"wall_seconds", seconds_since(t)}});

  prep.lights = collect_lights(scene, settings);
  // Displaced materials: checked now, before any ray, so a bad description fails early.
  if (prep.plan.enabled(formats::kChannelDisplacement)) prep.displaced = displaced_materials(scene, scene.stats.warnings);

  // Octree by mark and sweep, probes at its corners, kill volumes.
  report_progress(options, "octree", 0, 1);
  prep.placed = place_probes(scene, settings);
  passes.push_back({{"name", "octree"}, {"wall_seconds", prep.placed.octree_seconds}, {"sweeps", prep.placed.octree.sweeps},
                    {"leaves", prep.placed.octree.leaves.size()}});
  passes.push_back({{"name", "probes"}, {"wall_seconds", prep.placed.probes_seconds}});
  prep.positions = scene.positions;
  for (const DisplacedMaterial& m : prep.displaced)
    prep.margin_m = std::max(prep.margin_m, 1e-3 + std::fabs(double(m.record.min_displacement_m)));
  return prep;
}

ChunkJobPlan plan_for(const Prepared& prep, const BakeSettings& settings) {
  const std::span<const runtime::LocalLight> shadowed =
      settings.local_light_shadows == BakeSettings::LocalShadows::rays ? std::span<const runtime::LocalLight>(prep.lights.locals)
                                                                        : std::span<const runtime::LocalLight>();
  return plan_chunk_jobs(prep.placed, prep.input_hash, capture_quality(settings), prep.scene, prep.positions,
                         prep.margin_m, shadowed);
}

// A job's input hash through a part's reach, over this run's scene.
ExpectedHash expected_hash(const Prepared& prep, const ChunkJob& job) {
  return [&prep, structure = job.structure_hash](const ReachBox& reach) {
    return chunk_input_hash(structure, prep.scene, prep.positions, reach, prep.margin_m);
  };
}

// The unlit chunks capture_chunks() produced and what producing them measured.
struct Captured {
  std::vector<formats::ChunkData> chunks;
  std::uint32_t channel_mask = 0;
  std::uint64_t estimated_peak_bytes = 0;
  std::map<ChunkCoord, ReachBox> reach;  // per chunk: its cube and its probes' ray boxes
};

// `only`: the chunks to capture (nullptr: every chunk of the bake).
Captured capture_chunks(Prepared& prep, const BakeSettings& settings, const BakeOptions& options,
                        const std::vector<ChunkCoord>* only_chunks, nlohmann::json& r) {
  static const std::vector<ChunkCoord> none;
  const std::vector<ChunkCoord>& only = only_chunks ? *only_chunks : none;
  Captured out;
  nlohmann::json& passes = prep.passes;
  Scene& scene = prep.scene;
  const BakePlan& plan = prep.plan;
  const runtime::LightSet& lights = prep.lights;
  const std::vector<DisplacedMaterial>& displaced = prep.displaced;
  const ProbePlacement& placed = prep.placed;
  const std::uint32_t depth = placed.depth;
  const Vec3d lo = placed.bounds_min, hi = placed.bounds_max;
  const Octree& octree = placed.octree;
  const ProbeLattice& lattice = placed.lattice;
  const std::size_t killed = placed.killed;
  auto t = Clock::now();
  // A chunk job captures the probes of its chunks' cells only (shared border probes too:
  // each probe's rays are seeded by its lattice key, so every job traces them alike).
  std::vector<ChunkCoord> coords = placed.chunks;
  std::vector<ProbeToCapture> to_capture = placed.to_capture;
  std::vector<std::size_t> capture_index = placed.capture_index;
  if (only_chunks) {
    for (const ChunkCoord& c : only)
      if (std::find(coords.begin(), coords.end(), c) == coords.end())
        throw Error("chunk " + chunk_coord_text(c) +
                    " is not one of this bake's " + std::to_string(coords.size()) + " chunks (see probeforge plan)");
    std::vector<ChunkCoord> kept;
    for (const ChunkCoord& c : coords)
      if (std::find(only.begin(), only.end(), c) != only.end()) kept.push_back(c);
    coords = kept;
    std::vector<char> wanted(lattice.keys.size(), 0);
    for (std::size_t li = 0; li < octree.leaves.size(); ++li)
      if (std::find(coords.begin(), coords.end(), chunk_of_leaf(octree.leaves[li], depth)) != coords.end())
        for (std::uint32_t p : lattice.leaf_corners[li]) wanted[p] = 1;
    to_capture.clear();
    capture_index.clear();
    for (std::size_t i = 0; i < placed.capture_index.size(); ++i)
      if (wanted[placed.capture_index[i]]) {
        to_capture.push_back(placed.to_capture[i]);
        capture_index.push_back(placed.capture_index[i]);
      }
  }
  std::vector<ProbeOutcome> outcomes(lattice.keys.size());
  for (ProbeOutcome& o : outcomes) o.pruned_reason = formats::kPrunedKillVolume;  // until captured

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
  capture_options.record_reach = true;  // for incremental rebakes (chunk_jobs.h)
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
  const LampPhotons photons = trace_lamp_photons(rays, scene, capture_options.local_lights, capture_options.quality.lamp_photons);
  if (!photons.photons.empty()) capture_options.lamp_photons = &photons;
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
    if (capture_options.sun_direction) o.sun_light = &captured[i].sun_light;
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
                    {"lamp_photons", photons.per_lamp.empty() ? 0 : capture_options.quality.lamp_photons},
                    {"lamp_photons_landed", photons.photons.size()},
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
  for (ProbeOutcome& o : outcomes)
    o.gbuffer = nullptr, o.depth = nullptr, o.sun_light = nullptr, o.light_factors = nullptr;
  // What each chunk's capture reached: the chunk itself (its cells and base meshes come from
  // the geometry there) and every ray of its probes.
  {
    std::vector<const CapturedProbe*> capture_of(lattice.keys.size(), nullptr);
    for (std::size_t i = 0; i < captured.size(); ++i) capture_of[capture_index[i]] = &captured[i];
    for (const ChunkCoord& c : coords) {
      ReachBox box;
      for (int a = 0; a < 3; ++a) {
        box.min[std::size_t(a)] = 64.0 * double(c[std::size_t(a)]);
        box.max[std::size_t(a)] = 64.0 * double(c[std::size_t(a)]) + 64.0;
      }
      out.reach[c] = box;
    }
    for (std::size_t li = 0; li < octree.leaves.size(); ++li) {
      const auto it = out.reach.find(chunk_of_leaf(octree.leaves[li], depth));
      if (it == out.reach.end()) continue;
      for (std::uint32_t p : lattice.leaf_corners[li])
        if (const CapturedProbe* cp = capture_of[p])
          for (std::size_t a = 0; a < 3; ++a) {
            it->second.min[a] = std::min(it->second.min[a], cp->reach_min[a]);
            it->second.max[a] = std::max(it->second.max[a], cp->reach_max[a]);
          }
    }
  }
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

  r["tessellation"] = {{"displaced_materials", displaced.size()},
                       {"triangles", tess_stats.triangles},
                       {"vertices", tess_stats.vertices},
                       {"needles", tess_stats.needles},
                       {"caps", tess_stats.caps},
                       {"degenerate", tess_stats.degenerate},
                       {"outside_baked_chunks", tess_stats.outside_baked_chunks},
                       {"forced_min_displacement_vertices", forced_vertices}};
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
  out.chunks = std::move(chunk_data);
  out.channel_mask = channel_mask;
  out.estimated_peak_bytes = memory.peak_bytes;
  return out;
}

// Lights the chunks (all of the bake's: bounce light crosses chunk borders), writes them
// and the manifest, and completes the report.
BakeResult light_and_write(Prepared& prep, const BakeSettings& settings, const BakeOptions& options,
                           std::vector<formats::ChunkData> chunk_data, std::uint32_t channel_mask,
                           std::uint64_t estimated_peak_bytes, const std::map<ChunkCoord, ChunkInputs>& inputs,
                           nlohmann::json r) {
  BakeResult result;
  nlohmann::json& passes = prep.passes;
  const Scene& scene = prep.scene;
  const BakePlan& plan = prep.plan;
  const runtime::LightSet& lights = prep.lights;
  const std::uint32_t depth = prep.placed.depth;
  std::size_t probe_records = 0;
  for (const formats::ChunkData& c : chunk_data) probe_records += c.probes.size();

  // Lighting: only when something emits light.
  auto t = Clock::now();
  LightingStats lighting;
  if (has_any_light(lights)) {
    report_progress(options, "lighting", 0, 1);
    // Bounce gathering traces the scene again (bounce_gather.h), only when asked for and
    // when there is a bounce to gather.
    const int gather = capture_quality(settings).bounce_gather_rays_per_texel;
    std::unique_ptr<RayScene> gather_rays;
    if (gather > 0 && settings.bounces > 0) gather_rays = std::make_unique<RayScene>(scene);
    const LightingSections sections{settings.irradiance_map, settings.dominant_light, settings.sh_band4};
    light_chunks(chunk_data, lights, settings.bounces, sections, lighting, {gather_rays.get(), gather});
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
                    {"bounce_gather_rays", lighting.gather_rays},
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
  std::uint64_t light_factor_bytes = 0, bounce_factor_bytes = 0, sun_light_bytes = 0;
  for (std::size_t i = 0; i < chunk_data.size(); ++i) {
    const formats::ChunkData& chunk = chunk_data[i];
    light_factor_bytes += chunk.local_lights.size() * sizeof(formats::BakedLocalLight) +
                        chunk.probe_light_lists.size() * sizeof(formats::ProbeLightList) +
                        chunk.probe_light_factors.size() * sizeof(formats::ProbeLightFactors);
    bounce_factor_bytes += chunk.bounce_scale.size() * sizeof(formats::ProbeBounceScale);
    sun_light_bytes += chunk.sun_light.size() * sizeof(formats::ProbeSunLight);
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
  // What each chunk's capture depended on, for the next bake into this folder (before the
  // manifest: each entry names its chunk's file, so a bake killed between the two leaves
  // entries that match nothing).
  {
    nlohmann::json entries = nlohmann::json::array();
    for (const formats::ManifestEntry& e : manifest.chunks) {
      const auto it = inputs.find({e.coord[0], e.coord[1], e.coord[2]});
      if (it == inputs.end()) continue;
      entries.push_back(chunk_inputs_to_json(it->second, e.file_name));
    }
    if (formats::Status s = formats::write_text_atomic(options.output_dir / kChunkInputsFileName,
                                                       nlohmann::json{{"chunks", entries}}.dump(1) + "\n");
        !s)
      throw Error(s.message);
    if (options.file_written) options.file_written(options.output_dir / kChunkInputsFileName);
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
    // Only chunk files: a farm's parts (part_*.pfc) may share the folder.
    if (item.path().extension() == ".pfc" && name.rfind("chunk_", 0) == 0 && !named.count(name))
      stale.push_back(item.path());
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
  r["probeforge_version"] = kVersionString;
  r["format_version"] = formats::kFormatVersion;
  r["settings"] = settings_to_json(settings);
  r["scene"] = scene_summary(scene);
  r["slivers"] = prep.slivers;
  r["plan"] = plan_to_json(plan);
  // What the chunks really hold: a planned effect whose data has not been baked yet (the
  // lighting channels, until lighting lands) says so.
  for (auto& [name, entry] : r["plan"].items())
    for (std::uint32_t bit = 1; bit <= formats::kKnownChannels; bit <<= 1)
      if (formats::channel_name(bit) == name) entry["stored"] = (channel_mask & bit) != 0;
  r["finest_cell_m"] = 64.0 / double(1u << depth);
  r["passes"] = passes;
  {
    struct rusage usage {};
    if (::getrusage(RUSAGE_SELF, &usage) == 0)  // ru_maxrss is in KiB on Linux
      r["resources"] = {{"peak_resident_bytes", std::uint64_t(usage.ru_maxrss) * 1024}};
    r["resources"]["estimated_peak_bytes"] = estimated_peak_bytes;
  }
  const std::size_t lit_bytes = sizeof(formats::ProbeSh) + (settings.sh_band4 ? sizeof(formats::ProbeShBand4) : 0);
  const std::size_t sampling_bytes_per_probe =
      sizeof(formats::Probe) + sizeof(formats::ProbeDepth) + (has_any_light(lights) ? lit_bytes : 0);
  r["output"] = {{"folder", options.output_dir.string()},
                 {"chunks", result.chunks_written},
                 {"bytes", result.bytes_written},
                 {"channel_mask", manifest.channel_mask},
                 // What a sampler reads per probe, and what only relighting needs.
                 {"sampling_bytes_per_probe", sampling_bytes_per_probe},
                 // G-buffer and, with local light shadow rays, the mean of the light factors,
                 // with bounce factors theirs, and with a sun its texels' sun light.
                 {"relighting_bytes_per_probe", double(sizeof(formats::ProbeGBuffer)) +
                                                    double(light_factor_bytes + bounce_factor_bytes + sun_light_bytes) /
                                                        double(std::max<std::size_t>(1, probe_records))},
                 {"light_factor_bytes", light_factor_bytes},
                 {"bounce_factor_bytes", bounce_factor_bytes},
                 {"sun_light_bytes", sun_light_bytes}};
  r["warnings"] = result.warnings;
  result.report = std::move(r);
  return result;
}

}  // namespace

BakeResult run_bake(const BakeSettings& settings, const BakeOptions& options) {
  Prepared prep = prepare(settings, options);
  const ChunkJobPlan plan = plan_for(prep, settings);
  // Incremental: chunks of an earlier bake in the output folder whose inputs, seen through
  // what their rays reached, are unchanged keep their capture; the rest are captured again.
  std::map<ChunkCoord, formats::ChunkData> kept;
  std::map<ChunkCoord, ChunkInputs> inputs;
  std::vector<ChunkCoord> recapture;
  for (const ChunkJob& job : plan.chunks) {
    ChunkInputs previous;
    if (std::optional<formats::ChunkData> c = reuse_capture(options.output_dir, job.coord, expected_hash(prep, job), previous)) {
      kept.emplace(job.coord, std::move(*c));
      inputs.emplace(job.coord, previous);
    } else {
      recapture.push_back(job.coord);
    }
  }
  nlohmann::json r = nlohmann::json::object();
  Captured captured;
  if (kept.empty()) captured = capture_chunks(prep, settings, options, nullptr, r);
  else if (!recapture.empty()) captured = capture_chunks(prep, settings, options, &recapture, r);
  std::vector<formats::ChunkData> chunks;
  std::uint32_t channel_mask = 0;
  std::size_t next = 0;
  for (const ChunkJob& job : plan.chunks) {  // plan order, as a bake of every chunk assembles them
    if (const auto it = kept.find(job.coord); it != kept.end()) {
      chunks.push_back(std::move(it->second));
    } else {
      chunks.push_back(std::move(captured.chunks.at(next++)));
      const ReachBox& reach = captured.reach.at(job.coord);
      inputs[job.coord] = {expected_hash(prep, job)(reach), reach};
    }
    channel_mask |= chunks.back().channel_mask;  // the bake's mask, and each chunk's displacement bit
  }
  nlohmann::json reused = nlohmann::json::array();
  for (const auto& [c, data] : kept) reused.push_back(c);
  r["incremental"] = {{"captured_chunks", recapture.size()}, {"reused_chunks", reused}};
  return light_and_write(prep, settings, options, std::move(chunks), channel_mask, captured.estimated_peak_bytes,
                         inputs, std::move(r));
}

ChunkJobPlan plan_bake_jobs(const BakeSettings& settings, const BakeOptions& options) {
  const Prepared prep = prepare(settings, options);
  return plan_for(prep, settings);
}

BakeResult bake_chunk_parts(const BakeSettings& settings, const std::vector<ChunkCoord>& chunks,
                            const BakeOptions& options) {
  if (chunks.empty()) throw Error("chunk job: no chunks to bake");
  Prepared prep = prepare(settings, options);
  const ChunkJobPlan plan = plan_for(prep, settings);
  // Incremental: a chunk whose part in the output folder is valid and was baked from the same
  // inputs is skipped.
  std::vector<ChunkCoord> to_bake;
  nlohmann::json skipped = nlohmann::json::array();
  for (const ChunkCoord& c : chunks) {
    const auto job = std::find_if(plan.chunks.begin(), plan.chunks.end(), [&](const ChunkJob& j) { return j.coord == c; });
    std::string problem;
    if (job != plan.chunks.end() && read_part(options.output_dir, c, expected_hash(prep, *job), problem))
      skipped.push_back(c);
    else
      to_bake.push_back(c);  // an unknown chunk fails in capture_chunks(), naming it
  }
  nlohmann::json r = nlohmann::json::object();
  Captured captured;
  if (!to_bake.empty()) captured = capture_chunks(prep, settings, options, &to_bake, r);

  auto t = Clock::now();
  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (!std::filesystem::is_directory(options.output_dir, ec))
    throw Error(options.output_dir.string() + ": cannot create the output folder");
  BakeResult result;
  nlohmann::json parts = nlohmann::json::array();
  for (std::size_t i = 0; i < captured.chunks.size(); ++i) {
    const formats::ChunkData& chunk = captured.chunks[i];
    const ChunkCoord coord{chunk.info.coord[0], chunk.info.coord[1], chunk.info.coord[2]};
    const auto job = std::find_if(plan.chunks.begin(), plan.chunks.end(), [&](const ChunkJob& j) { return j.coord == coord; });
    if (job == plan.chunks.end()) throw Error("internal: a captured chunk is not in the plan");
    const ReachBox& reach = captured.reach.at(coord);
    result.bytes_written +=
        write_part(options.output_dir, chunk, expected_hash(prep, *job)(reach), reach, options.file_written);
    result.chunks_written += 1;
    parts.push_back({{"coord", coord}, {"file", part_file_name(coord)}, {"probes", chunk.probes.size()}});
    report_progress(options, "write", i + 1, captured.chunks.size());
  }
  prep.passes.push_back({{"name", "write"}, {"wall_seconds", seconds_since(t)}, {"bytes", result.bytes_written}});
  result.warnings = prep.scene.stats.warnings;
  r["probeforge_version"] = kVersionString;
  r["format_version"] = formats::kFormatVersion;
  r["settings"] = settings_to_json(settings);
  r["scene"] = scene_summary(prep.scene);
  r["slivers"] = prep.slivers;
  r["plan"] = plan_to_json(prep.plan);
  r["lattice_depth"] = prep.placed.depth;
  r["passes"] = prep.passes;
  r["parts"] = parts;
  r["skipped_parts"] = skipped;  // already in the folder, from the same inputs
  r["output"] = {{"folder", options.output_dir.string()}, {"parts", result.chunks_written},
                 {"skipped_parts", skipped.size()}, {"bytes", result.bytes_written}};
  {
    struct rusage usage {};
    if (::getrusage(RUSAGE_SELF, &usage) == 0)
      r["resources"] = {{"peak_resident_bytes", std::uint64_t(usage.ru_maxrss) * 1024}};
    r["resources"]["estimated_peak_bytes"] = captured.estimated_peak_bytes;
  }
  r["warnings"] = result.warnings;
  result.report = std::move(r);
  return result;
}

BakeResult merge_chunk_parts(const BakeSettings& settings, const std::vector<std::filesystem::path>& part_dirs,
                             const BakeOptions& options) {
  if (part_dirs.empty()) throw Error("merge: no part folders");
  Prepared prep = prepare(settings, options);
  const ChunkJobPlan plan = plan_for(prep, settings);
  auto t = Clock::now();
  std::vector<formats::ChunkData> chunks;
  std::vector<std::string> problems;
  std::uint32_t channel_mask = 0;
  std::map<ChunkCoord, ChunkInputs> inputs;
  nlohmann::json from = nlohmann::json::array();
  for (std::size_t i = 0; i < plan.chunks.size(); ++i) {
    const ChunkJob& job = plan.chunks[i];
    std::string why;
    std::optional<formats::ChunkData> part;
    ChunkInputs part_inputs;
    std::string found_in;
    for (const std::filesystem::path& dir : part_dirs) {
      std::string problem;
      part = read_part(dir, job.coord, expected_hash(prep, job), problem, &part_inputs);
      if (part) {
        found_in = dir.string();
        break;
      }
      if (problem != "missing") why += (why.empty() ? "" : "; ") + dir.string() + ": " + problem;
    }
    const std::string name = chunk_coord_text(job.coord);
    if (!part) {
      problems.push_back("chunk " + name + ": " + (why.empty() ? std::string("missing from every part folder") : why));
      continue;
    }
    channel_mask |= part->channel_mask;  // every part has the bake's mask, and its own displacement bit
    inputs[job.coord] = part_inputs;
    from.push_back({{"coord", job.coord}, {"folder", found_in}});
    chunks.push_back(std::move(*part));
    report_progress(options, "read parts", i + 1, plan.chunks.size());
  }
  if (!problems.empty()) {
    std::string message = "merge: " + std::to_string(problems.size()) + " of " + std::to_string(plan.chunks.size()) +
                          " chunks are not ready; nothing was written:";
    for (std::size_t i = 0; i < problems.size() && i < 50; ++i) message += "\n  " + problems[i];
    if (problems.size() > 50) message += "\n  ... and " + std::to_string(problems.size() - 50) + " more";
    throw Error(message);
  }
  prep.passes.push_back({{"name", "read_parts"}, {"wall_seconds", seconds_since(t)}, {"parts", chunks.size()}});
  nlohmann::json r = nlohmann::json::object();
  r["merged_from"] = from;
  return light_and_write(prep, settings, options, std::move(chunks), channel_mask, 0, inputs, std::move(r));
}

}  // namespace probeforge::bake
