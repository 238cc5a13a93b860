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
// after it, PART_DIR/part_X_Y_Z.json: {"coord", "input_hash", "file_size", "file_crc32"}.
// A part counts only when the record names the file's exact size and CRC and the input hash
// the merge computes for that chunk.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_placement.h"
#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/chunk.h"

namespace probeforge::bake {

struct ChunkJob {
  ChunkCoord coord{0, 0, 0};
  std::size_t probes = 0;             // probes the capture traces for this chunk
  std::uint64_t estimated_rays = 0;   // G-buffer and depth rays of those probes: the cost to balance
  std::uint64_t input_hash = 0;       // bake_input_hash() and the chunk's cells and probes
};

struct ChunkJobPlan {
  std::uint64_t bake_hash = 0;
  std::vector<ChunkJob> chunks;  // in chunk order (z, y, x), as the manifest lists them
};

// Everything outside a chunk that can change its bytes: the imported scene's geometry,
// materials, textures, lights and node extras, the settings (the scene's path aside, the
// sky's EXR by content) and the tool's and format's versions. Conservative: any change to
// the scene changes every chunk's hash.
std::uint64_t bake_input_hash(const Scene& scene, const BakeSettings& settings);

// One job per chunk of the placement, with the chunk's cells and probes in its hash.
ChunkJobPlan plan_chunk_jobs(const ProbePlacement& placed, std::uint64_t bake_hash, const CaptureQuality& quality);

nlohmann::json chunk_job_plan_to_json(const ChunkJobPlan& plan, const std::string& settings_source);

// "0,0,0 1,0,-2" (coordinates separated by spaces or semicolons). Throws bake::Error naming
// the bad item.
std::vector<ChunkCoord> parse_chunk_list(const std::string& text);

std::string part_file_name(const ChunkCoord& coord);    // part_X_Y_Z.pfc
std::string part_record_name(const ChunkCoord& coord);  // part_X_Y_Z.json

// Writes the part and then its record, each atomically, calling `written` (when set) after
// each file is in place. Returns the part's bytes. Throws bake::Error.
std::uint64_t write_part(const std::filesystem::path& dir, const formats::ChunkData& chunk, std::uint64_t input_hash,
                         const std::function<void(const std::filesystem::path&)>& written = {});

// The part of `coord` in `dir`, if its record, file, checksums and hash all agree; otherwise
// nothing, with `problem` saying why ("missing", "hash differs: baked from other inputs", ...).
std::optional<formats::ChunkData> read_part(const std::filesystem::path& dir, const ChunkCoord& coord,
                                            std::uint64_t input_hash, std::string& problem);

// Whether a chunk job finished `coord`'s part: its record is there and names the file's
// exact size and CRC (the input hash is not checked: that needs the scene). `problem` says
// what is wrong otherwise.
bool part_is_complete(const std::filesystem::path& dir, const ChunkCoord& coord, std::string& problem);

}  // namespace probeforge::bake
