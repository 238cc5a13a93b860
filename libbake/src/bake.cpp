#include "probeforge/bake/bake.h"

#include <chrono>
#include <set>

#include "probeforge/bake/bake_plan.h"
#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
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
  passes.push_back({{"name", "import"}, {"wall_seconds", seconds_since(t)}});

  t = Clock::now();
  const BakePlan plan = plan_bake(scene, settings);
  const std::uint32_t depth = lattice_depth(settings.probes);
  Vec3d lo = scene.bounds_min, hi = scene.bounds_max;
  if (settings.bounds) {
    lo = (*settings.bounds)[0];
    hi = (*settings.bounds)[1];
  }
  std::vector<ChunkCoord> coords;
  try {
    coords = chunks_overlapping(lo, hi);
  } catch (const Error& e) {
    throw Error((settings.bounds ? std::string("settings: bounds: ") : settings.scene.string() + ": scene bounds: ") +
                e.what());
  }
  passes.push_back({{"name", "plan"}, {"wall_seconds", seconds_since(t)}});

  // Nothing below may fail on the input: every check happened above, so a bad scene or bad
  // settings leave the output folder untouched.
  t = Clock::now();
  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (!std::filesystem::is_directory(options.output_dir, ec))
    throw Error(options.output_dir.string() + ": cannot create the output folder");
  formats::Manifest manifest;
  manifest.lattice_depth = depth;
  // Channels are stored only once their data is: probe capture and lighting write them.
  manifest.channel_mask = 0;
  for (std::size_t i = 0; i < coords.size(); ++i) {
    const std::int32_t coord[3] = {coords[i][0], coords[i][1], coords[i][2]};
    formats::ChunkData chunk = formats::make_empty_chunk(coord, depth);
    for (int a = 0; a < 3; ++a) {
      const double origin = double(coord[a]) * 64.0;
      chunk.info.bounds_min_m[a] = float(std::clamp(lo[a] - origin, 0.0, 64.0));
      chunk.info.bounds_max_m[a] = float(std::clamp(hi[a] - origin, 0.0, 64.0));
    }
    const std::vector<std::byte> bytes = formats::encode_chunk(chunk);
    formats::ManifestEntry entry;
    std::copy(coord, coord + 3, entry.coord);
    entry.channel_mask = chunk.channel_mask;
    entry.file_size = bytes.size();
    entry.file_crc32 = formats::crc32(bytes);
    entry.file_name = formats::canonical_chunk_file_name(coord);
    if (formats::Status s = formats::write_file_atomic(options.output_dir / entry.file_name, bytes); !s)
      throw Error(s.message);
    result.bytes_written += bytes.size();
    manifest.chunks.push_back(std::move(entry));
    report_progress(options, "write", i + 1, coords.size());
  }
  const std::vector<std::byte> manifest_bytes = formats::encode_manifest(manifest);
  if (formats::Status s =
          formats::write_file_atomic(options.output_dir / formats::kManifestFileName, manifest_bytes);
      !s)
    throw Error(s.message);
  result.bytes_written += manifest_bytes.size();
  result.chunks_written = manifest.chunks.size();
  std::set<std::string> named;
  for (const formats::ManifestEntry& e : manifest.chunks) named.insert(e.file_name);
  for (const auto& item : std::filesystem::directory_iterator(options.output_dir, ec))
    if (item.path().extension() == ".pfc" && !named.count(item.path().filename().string()))
      std::filesystem::remove(item.path(), ec);
  passes.push_back({{"name", "write"}, {"wall_seconds", seconds_since(t)}, {"bytes", result.bytes_written}});

  result.warnings = scene.stats.warnings;
  nlohmann::json& r = result.report;
  r["probeforge_version"] = kVersionString;
  r["format_version"] = formats::kFormatVersion;
  r["settings"] = settings_to_json(settings);
  r["scene"] = scene_summary(scene);
  r["plan"] = plan_to_json(plan);
  r["lattice_depth"] = depth;
  r["finest_cell_m"] = 64.0 / double(1u << depth);
  r["passes"] = passes;
  r["output"] = {{"folder", options.output_dir.string()},
                 {"chunks", result.chunks_written},
                 {"bytes", result.bytes_written},
                 {"channel_mask", manifest.channel_mask}};
  r["warnings"] = result.warnings;
  return result;
}

}  // namespace probeforge::bake
