// A bake split into chunk jobs, for farms: the plan (every chunk with an input hash and a
// cost), chunk lists, and the part files a chunk job leaves for the merge.
//
// Why parts and a merge: a chunk's capture (G-buffers, depths, light factors: most of a
// bake's time) depends only on the scene, the settings and the chunk, but its lighting does
// not: bounce light reaches a probe from surfaces in other chunks, lit by their probes. So a
// chunk job captures its chunks and writes them unlit ("parts"); the merge reads every
// part, lights them together exactly as a single-process bake does and writes the chunks
// and the manifest. The result is byte-identical to a local bake whatever the split.
//
// A part is PART_DIR/part_X_Y_Z.pfc (an unlit chunk file, formats/FORMAT.md) and, written
// after it, PART_DIR/part_X_Y_Z.json: {"coord", "input_hash", "reach_min_m", "reach_max_m",
// "file_size", "file_crc32"}. A part counts only when the record names the file's exact size
// and CRC and the input hash the merge computes for that chunk through the record's reach
// (the box around every ray its capture cast): so a rebake after an edit the chunk's rays
// never reached keeps the part (incremental bakes).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_placement.h"
#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

// A world box: what a chunk's capture rays reached (CapturedProbe::reach_min).
struct ReachBox {
  Vec3d min{0, 0, 0}, max{0, 0, 0};
};

struct ChunkJob {
  ChunkCoord coord{0, 0, 0};
  std::size_t probes = 0;             // probes the capture traces for this chunk
  // What capturing those probes costs, to balance jobs by: G-buffer and depth rays, and at
  // most light_shadow_rays_per_texel a texel for each local light whose range reaches the
  // chunk (an upper bound: only texels with a front-face hit the light faces cast them).
  std::uint64_t estimated_rays = 0;
  std::uint64_t structure_hash = 0;   // bake_input_hash(), the coordinate, the chunk's cells and probes
  std::uint64_t input_hash = 0;       // chunk_input_hash() over the whole scene: before any capture
};

struct ChunkJobPlan {
  std::uint64_t bake_hash = 0;
  std::vector<ChunkJob> chunks;  // in chunk order (z, y, x), as the manifest lists them
};

// Everything but the geometry that can change a chunk's bytes: the scene's materials,
// textures, lights, bounds and nodes with extras (kill volumes, box lights: their
// transforms too), the settings (the scene's path aside, the sky's EXR by content) and the
// tool's and format's versions. A change to any of these changes every chunk's hash.
std::uint64_t bake_input_hash(const Scene& scene, const BakeSettings& settings);

// A chunk's full input hash: its structure hash and every triangle whose box, widened by
// `margin_m` (the largest forced displacement: positions are taken before it), meets
// `reach`: the triangle's corners' positions, normals, UVs and displacement weights and its
// material, not its index, so geometry added or removed elsewhere leaves it alone. A capture
// whose rays stayed inside `reach` is unchanged while this hash is: a triangle outside the
// box meets none of its ray segments, and the scene's bounds (beyond which misses travel
// unseen) are in bake_input_hash(). (Exact ties between a kept and a new triangle at the
// same ray distance are outside this argument.)
std::uint64_t chunk_input_hash(std::uint64_t structure_hash, const Scene& scene, std::span<const Vec3d> positions,
                               const ReachBox& reach, double margin_m);

// One job per chunk of the placement; input_hash with the whole scene in reach.
// `shadowed_lights`: the local lights the capture casts shadow rays to (none when settings
// shadow them by depth or not at all).
ChunkJobPlan plan_chunk_jobs(const ProbePlacement& placed, std::uint64_t bake_hash, const CaptureQuality& quality,
                             const Scene& scene, std::span<const Vec3d> positions, double margin_m,
                             std::span<const runtime::LocalLight> shadowed_lights = {});

nlohmann::json chunk_job_plan_to_json(const ChunkJobPlan& plan, const std::string& settings_source);

// "0,0,0 1,0,-2" (coordinates separated by spaces or semicolons). Throws bake::Error naming
// the bad item.
std::vector<ChunkCoord> parse_chunk_list(const std::string& text);

// "X,Y,Z", and coordinates separated by spaces: what parse_chunk_list() reads back, and how
// messages name chunks.
std::string chunk_coord_text(const ChunkCoord& coord);
std::string chunk_list_text(const std::vector<ChunkCoord>& chunks);

std::string part_file_name(const ChunkCoord& coord);    // part_X_Y_Z.pfc
std::string part_record_name(const ChunkCoord& coord);  // part_X_Y_Z.json

// Writes the part and then its record (with `reach` and its chunk_input_hash() through it),
// each atomically, calling `written` (when set) after each file is in place. Returns the
// part's bytes. Throws bake::Error.
std::uint64_t write_part(const std::filesystem::path& dir, const formats::ChunkData& chunk, std::uint64_t input_hash,
                         const ReachBox& reach, const std::function<void(const std::filesystem::path&)>& written = {});

// What a part's input hash must be, given the reach its record names: chunk_input_hash()
// over the current scene.
using ExpectedHash = std::function<std::uint64_t(const ReachBox& reach)>;

// What a chunk's capture depended on: its input hash through the box its rays reached.
struct ChunkInputs {
  std::uint64_t input_hash = 0;
  ReachBox reach;
};

// A bake's folder keeps these beside the manifest, so that the next bake into it captures
// only the chunks whose inputs changed: {"chunks": [{"coord", "file", "input_hash",
// "reach_min_m", "reach_max_m"}]}, "file" the chunk file the entry belongs to.
inline constexpr const char* kChunkInputsFileName = "chunk_inputs.json";
nlohmann::json chunk_inputs_to_json(const ChunkInputs& inputs, const std::string& chunk_file);

// The capture of `coord` from an earlier bake in `dir` (the chunk the manifest names, with
// its lighting taken out: exactly what capturing it again would give), when the folder's
// chunk_inputs.json entry belongs to that file and its hash is still `expected` through
// its reach; `inputs` gets the entry. Nothing otherwise (no earlier bake, changed inputs,
// an invalid file).
std::optional<formats::ChunkData> reuse_capture(const std::filesystem::path& dir, const ChunkCoord& coord,
                                                const ExpectedHash& expected, ChunkInputs& inputs);

// The part of `coord` in `dir`, if its record, file, checksums and hash all agree; otherwise
// nothing, with `problem` saying why ("missing", "hash differs: baked from other inputs", ...).
std::optional<formats::ChunkData> read_part(const std::filesystem::path& dir, const ChunkCoord& coord,
                                            const ExpectedHash& expected, std::string& problem,
                                            ChunkInputs* inputs = nullptr);

// Whether a chunk job finished `coord`'s part: its record is there and names the file's
// exact size and CRC (the input hash is not checked: that needs the scene). `problem` says
// what is wrong otherwise.
bool part_is_complete(const std::filesystem::path& dir, const ChunkCoord& coord, std::string& problem);

}  // namespace probeforge::bake
