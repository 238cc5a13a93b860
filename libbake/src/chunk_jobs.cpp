#include "probeforge/bake/chunk_jobs.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "probeforge/bake/error.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/version.h"

namespace probeforge::bake {
namespace {

// 64-bit FNV-1a: not cryptographic, but every byte counts and the same bytes give the same
// hash on every machine (integers and floats are hashed as their little-endian bytes).
struct Hasher {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof(T));
  }
  template <typename T>
  void array(const std::vector<T>& v) {
    value(std::uint64_t(v.size()));
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
  void text(const std::string& s) {
    value(std::uint64_t(s.size()));
    bytes(s.data(), s.size());
  }
};

std::string coord_text(const ChunkCoord& c) {
  return std::to_string(c[0]) + "_" + std::to_string(c[1]) + "_" + std::to_string(c[2]);
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

// What the capture writes for the same inputs, revised whenever that changes (2: PROBE_SUN_LIGHT
// joined the parts), so that a folder baked before keeps none of its captures: reused, they
// would lack what a fresh bake writes. The version string and the format version stay the
// same across such changes.
constexpr std::uint32_t kCaptureRevision = 2;

std::uint64_t bake_input_hash(const Scene& scene, const BakeSettings& settings) {
  Hasher h;
  h.text(kVersionString);
  h.value(formats::kFormatVersion);
  h.value(kCaptureRevision);
  h.value(std::uint64_t(scene.materials.size()));
  for (const Material& m : scene.materials) {
    h.text(m.name);  // settings name water materials
    h.value(m.base_color);
    h.value(m.base_color_texture), h.value(m.displacement_texture);
    h.value(m.double_sided), h.value(m.water);
    h.text(m.extras.dump());
  }
  h.value(std::uint64_t(scene.textures.size()));
  for (const Texture& t : scene.textures) {
    h.value(t.width), h.value(t.height);
    h.array(t.rgba8);
    h.array(t.height16);
  }
  h.value(std::uint64_t(scene.lights.size()));
  for (const Light& l : scene.lights) {
    h.text(l.name);
    h.value(int(l.type));
    h.value(l.color), h.value(l.intensity), h.value(l.range_m), h.value(l.inner_cone_rad), h.value(l.outer_cone_rad);
    h.value(l.position), h.value(l.direction), h.value(l.node);
    h.text(l.extras.dump());
  }
  for (const NodeInfo& n : scene.nodes) {  // kill volumes and box lights come from nodes' extras
    if (n.extras.empty()) continue;
    h.value(n.index);
    h.text(n.name);
    h.value(n.world_from_node);
    h.text(n.extras.dump());
  }
  h.value(scene.bounds_min), h.value(scene.bounds_max);
  h.text(scene.extras.dump());
  // The settings as the bake sees them; paths only by what they hold.
  nlohmann::json s = settings_to_json(settings);
  s.erase("scene");
  if (settings.sky.kind == SkySettings::Kind::exr) {
    // Unreadable: the path stands in (importing the sky says what is wrong with it).
    std::vector<std::byte> exr;
    if (formats::read_file(settings.sky.exr, exr)) {
      h.array(exr);
      if (s.contains("sky")) s["sky"].erase("exr");
    }
  }
  h.text(s.dump());
  return h.h;
}

namespace {

// The triangles meeting `reach` (widened by margin_m), by content.
std::uint64_t reach_geometry_hash(const Scene& scene, std::span<const Vec3d> positions, const ReachBox& reach,
                                  double margin_m) {
  Hasher h;
  std::uint64_t count = 0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto& tri = scene.triangles[t];
    bool outside = false;
    for (int a = 0; a < 3 && !outside; ++a) {
      const double lo = std::min({positions[tri[0]][a], positions[tri[1]][a], positions[tri[2]][a]}) - margin_m;
      const double hi = std::max({positions[tri[0]][a], positions[tri[1]][a], positions[tri[2]][a]}) + margin_m;
      outside = hi < reach.min[std::size_t(a)] || lo > reach.max[std::size_t(a)];
    }
    if (outside) continue;
    for (std::uint32_t v : tri) {
      h.value(positions[v]);
      if (v < scene.normals.size()) h.value(scene.normals[v]);
      if (v < scene.uvs.size()) h.value(scene.uvs[v]);
      if (v < scene.color_red.size()) h.value(scene.color_red[v]);
    }
    const std::uint32_t prim = t < scene.triangle_primitive.size() ? scene.triangle_primitive[t] : 0;
    h.value(prim < scene.primitives.size() ? scene.primitives[prim].material : 0u);
    count += 1;
  }
  h.value(count);
  return h.h;
}

std::uint64_t combine(std::uint64_t structure_hash, const ReachBox& reach, std::uint64_t geometry_hash) {
  Hasher h;
  h.value(structure_hash);
  h.value(reach.min), h.value(reach.max);
  h.value(geometry_hash);
  return h.h;
}

}  // namespace

std::uint64_t chunk_input_hash(std::uint64_t structure_hash, const Scene& scene, std::span<const Vec3d> positions,
                               const ReachBox& reach, double margin_m) {
  return combine(structure_hash, reach, reach_geometry_hash(scene, positions, reach, margin_m));
}

ChunkJobPlan plan_chunk_jobs(const ProbePlacement& placed, std::uint64_t bake_hash, const CaptureQuality& quality,
                             const Scene& scene, std::span<const Vec3d> positions, double margin_m,
                             std::span<const runtime::LocalLight> shadowed_lights) {
  ChunkJobPlan plan;
  plan.bake_hash = bake_hash;
  std::vector<std::size_t> capture_of(placed.lattice.keys.size(), SIZE_MAX);
  for (std::size_t i = 0; i < placed.capture_index.size(); ++i) capture_of[placed.capture_index[i]] = i;
  std::map<ChunkCoord, std::vector<std::size_t>> leaves_of;
  for (std::size_t i = 0; i < placed.octree.leaves.size(); ++i)
    leaves_of[chunk_of_leaf(placed.octree.leaves[i], placed.depth)].push_back(i);
  const std::uint64_t rays_per_probe =
      std::uint64_t(formats::kGBufferSide * formats::kGBufferSide) * std::uint64_t(quality.gbuffer_rays_per_texel) +
      std::uint64_t(formats::kDepthSide * formats::kDepthSide) * std::uint64_t(quality.depth_rays_per_texel);
  const double inf = std::numeric_limits<double>::infinity();
  const ReachBox everything{{-inf, -inf, -inf}, {inf, inf, inf}};
  const std::uint64_t all_geometry = reach_geometry_hash(scene, positions, everything, margin_m);  // once, not per chunk
  for (const ChunkCoord& coord : placed.chunks) {
    ChunkJob job;
    job.coord = coord;
    Hasher h;
    h.value(bake_hash);
    h.value(coord);
    std::vector<std::uint32_t> probes;
    for (std::size_t li : leaves_of[coord]) {
      h.value(placed.octree.leaves[li].min);
      h.value(placed.octree.leaves[li].level);
      for (std::uint32_t p : placed.lattice.leaf_corners[li]) probes.push_back(p);
    }
    std::sort(probes.begin(), probes.end());
    probes.erase(std::unique(probes.begin(), probes.end()), probes.end());
    for (std::uint32_t p : probes) {
      h.value(placed.lattice.keys[p]);
      const bool captured = capture_of[p] != SIZE_MAX;
      h.value(captured);  // false: in a kill volume
      if (!captured) continue;
      h.value(placed.to_capture[capture_of[p]].max_relocation_m);
      job.probes += 1;
    }
    std::uint64_t lights_reaching = 0;
    for (const runtime::LocalLight& l : shadowed_lights) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double lo = 64.0 * double(coord[std::size_t(a)]), hi = lo + 64.0, p = l.position[std::size_t(a)];
        const double e = std::max({lo - p, 0.0, p - hi});
        d2 += e * e;
      }
      lights_reaching += l.range_m <= 0 || d2 <= double(l.range_m) * double(l.range_m);
    }
    job.estimated_rays = job.probes * (rays_per_probe + lights_reaching * std::uint64_t(formats::kGBufferSide * formats::kGBufferSide) *
                                                            std::uint64_t(quality.light_shadow_rays_per_texel));
    job.structure_hash = h.h;
    job.input_hash = combine(job.structure_hash, everything, all_geometry);  // = chunk_input_hash() through everything
    plan.chunks.push_back(job);
  }
  return plan;
}

nlohmann::json chunk_job_plan_to_json(const ChunkJobPlan& plan, const std::string& settings_source) {
  nlohmann::json chunks = nlohmann::json::array();
  for (const ChunkJob& j : plan.chunks)
    chunks.push_back({{"coord", j.coord},
                      {"probes", j.probes},
                      {"estimated_rays", j.estimated_rays},
                      {"input_hash", hex64(j.input_hash)}});
  return {{"probeforge_version", kVersionString},
          {"format_version", formats::kFormatVersion},
          {"settings", settings_source},
          {"bake_hash", hex64(plan.bake_hash)},
          {"chunks", chunks}};
}

std::vector<ChunkCoord> parse_chunk_list(const std::string& text) {
  std::vector<ChunkCoord> out;
  std::string item;
  std::string normalised = text;
  std::replace(normalised.begin(), normalised.end(), ';', ' ');
  std::istringstream in(normalised);
  while (in >> item) {
    ChunkCoord c{};
    int used = 0;
    long long v[3];
    if (std::sscanf(item.c_str(), "%lld,%lld,%lld%n", &v[0], &v[1], &v[2], &used) != 3 ||
        used != int(item.size()))
      throw Error("chunk list: '" + item + "' is not a chunk coordinate X,Y,Z (integers)");
    for (int a = 0; a < 3; ++a) {
      if (v[a] < INT32_MIN || v[a] > INT32_MAX) throw Error("chunk list: '" + item + "' is out of range");
      c[std::size_t(a)] = std::int32_t(v[a]);
    }
    if (std::find(out.begin(), out.end(), c) != out.end()) throw Error("chunk list: '" + item + "' appears twice");
    out.push_back(c);
  }
  if (out.empty()) throw Error("chunk list: no chunk coordinates in '" + text + "'");
  return out;
}

std::string chunk_coord_text(const ChunkCoord& c) {
  return std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]);
}

std::string chunk_list_text(const std::vector<ChunkCoord>& chunks) {
  std::string out;
  for (const ChunkCoord& c : chunks) {
    if (!out.empty()) out += ' ';
    out += chunk_coord_text(c);
  }
  return out;
}

std::string part_file_name(const ChunkCoord& coord) { return "part_" + coord_text(coord) + ".pfc"; }
std::string part_record_name(const ChunkCoord& coord) { return "part_" + coord_text(coord) + ".json"; }

std::uint64_t write_part(const std::filesystem::path& dir, const formats::ChunkData& chunk, std::uint64_t input_hash,
                         const ReachBox& reach, const std::function<void(const std::filesystem::path&)>& written) {
  const ChunkCoord coord{chunk.info.coord[0], chunk.info.coord[1], chunk.info.coord[2]};
  const std::vector<std::byte> bytes = formats::encode_chunk(chunk);
  if (formats::Status s = formats::write_file_atomic(dir / part_file_name(coord), bytes); !s) throw Error(s.message);
  if (written) written(dir / part_file_name(coord));
  // The reach as exact doubles: JSON numbers round-trip through nlohmann-json's shortest form.
  const nlohmann::json record = {{"coord", coord},
                                 {"input_hash", hex64(input_hash)},
                                 {"reach_min_m", reach.min},
                                 {"reach_max_m", reach.max},
                                 {"file_size", bytes.size()},
                                 {"file_crc32", formats::crc32(bytes)}};
  if (formats::Status s = formats::write_text_atomic(dir / part_record_name(coord), record.dump(2) + "\n"); !s)
    throw Error(s.message);
  if (written) written(dir / part_record_name(coord));
  return bytes.size();
}

namespace {

// The record and file checks shared by read_part() and part_is_complete(); `bytes` gets the
// part's file.
bool check_part(const std::filesystem::path& dir, const ChunkCoord& coord, const ExpectedHash* expected,
                std::vector<std::byte>& bytes, std::string& problem, ChunkInputs* inputs) {
  std::vector<std::byte> record_bytes;
  if (!formats::read_file(dir / part_record_name(coord), record_bytes)) {
    problem = "missing";
    return false;
  }
  nlohmann::json record;
  try {
    record = nlohmann::json::parse(std::string(reinterpret_cast<const char*>(record_bytes.data()), record_bytes.size()));
    if (record.at("coord").get<ChunkCoord>() != coord) {
      problem = (dir / part_record_name(coord)).string() + " names another chunk";
      return false;
    }
    const ReachBox reach{record.at("reach_min_m").get<Vec3d>(), record.at("reach_max_m").get<Vec3d>()};
    const std::uint64_t want = expected ? (*expected)(reach) : 0;
    if (inputs) *inputs = {want, reach};
    if (expected && record.at("input_hash").get<std::string>() != hex64(want)) {
      problem = "input hash differs: baked from other inputs (scene, settings or version)";
      return false;
    }
    if (formats::Status s = formats::read_file(dir / part_file_name(coord), bytes); !s) {
      problem = s.message;
      return false;
    }
    if (record.at("file_size").get<std::uint64_t>() != bytes.size() ||
        record.at("file_crc32").get<std::uint32_t>() != formats::crc32(bytes)) {
      problem = (dir / part_file_name(coord)).string() + ": size or CRC differs from its record (incomplete or changed)";
      return false;
    }
  } catch (const nlohmann::json::exception& e) {
    problem = (dir / part_record_name(coord)).string() + ": not a part record (" + e.what() + ")";
    return false;
  }
  return true;
}

}  // namespace

bool part_is_complete(const std::filesystem::path& dir, const ChunkCoord& coord, std::string& problem) {
  std::vector<std::byte> bytes;
  return check_part(dir, coord, nullptr, bytes, problem, nullptr);
}

std::optional<formats::ChunkData> read_part(const std::filesystem::path& dir, const ChunkCoord& coord,
                                            const ExpectedHash& expected, std::string& problem, ChunkInputs* inputs) {
  std::vector<std::byte> bytes;
  if (!check_part(dir, coord, &expected, bytes, problem, inputs)) return std::nullopt;
  formats::ChunkView view;
  if (formats::Status s = formats::read_chunk(bytes, {true}, view); !s) {
    problem = (dir / part_file_name(coord)).string() + ": " + s.message;
    return std::nullopt;
  }
  if (view.info.coord[0] != coord[0] || view.info.coord[1] != coord[1] || view.info.coord[2] != coord[2]) {
    problem = (dir / part_file_name(coord)).string() + " holds another chunk";
    return std::nullopt;
  }
  return formats::chunk_data_from_view(view);
}

nlohmann::json chunk_inputs_to_json(const ChunkInputs& inputs, const std::string& chunk_file) {
  return {{"file", chunk_file},
          {"input_hash", hex64(inputs.input_hash)},
          {"reach_min_m", inputs.reach.min},
          {"reach_max_m", inputs.reach.max}};
}

std::optional<formats::ChunkData> reuse_capture(const std::filesystem::path& dir, const ChunkCoord& coord,
                                                const ExpectedHash& expected, ChunkInputs& inputs) {
  std::vector<std::byte> manifest_bytes, inputs_bytes, bytes;
  formats::Manifest manifest;
  if (!formats::read_file(dir / formats::kManifestFileName, manifest_bytes) ||
      !formats::read_manifest(manifest_bytes, manifest) || !formats::read_file(dir / kChunkInputsFileName, inputs_bytes))
    return std::nullopt;
  std::string file;
  for (const formats::ManifestEntry& e : manifest.chunks)
    if (e.coord[0] == coord[0] && e.coord[1] == coord[1] && e.coord[2] == coord[2]) file = e.file_name;
  if (file.empty()) return std::nullopt;
  try {
    const nlohmann::json j =
        nlohmann::json::parse(std::string(reinterpret_cast<const char*>(inputs_bytes.data()), inputs_bytes.size()));
    bool found = false;
    for (const nlohmann::json& e : j.at("chunks")) {
      if (e.at("file").get<std::string>() != file) continue;
      inputs.reach = {e.at("reach_min_m").get<Vec3d>(), e.at("reach_max_m").get<Vec3d>()};
      inputs.input_hash = expected(inputs.reach);
      if (e.at("input_hash").get<std::string>() != hex64(inputs.input_hash)) return std::nullopt;
      found = true;
      break;
    }
    if (!found) return std::nullopt;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;  // not ours, or damaged: capture again
  }
  formats::ChunkView view;
  if (!formats::read_file(dir / file, bytes) || !formats::read_chunk(bytes, {true}, view)) return std::nullopt;
  if (view.info.coord[0] != coord[0] || view.info.coord[1] != coord[1] || view.info.coord[2] != coord[2])
    return std::nullopt;
  formats::ChunkData data = formats::chunk_data_from_view(view);
  data.sh.clear();  // the lighting: the bake lights every chunk again
  data.irradiance.clear();
  data.dominant_light.clear();
  return data;
}

}  // namespace probeforge::bake
