// The bake pipeline: import, plan, place, capture, light, write. Each pass is its own
// algorithm file; this runs them in order, times them and writes the report.
//
// Output: OUT_DIR/chunk_<x>_<y>_<z>.pfc per 64 m chunk, OUT_DIR/chunk_inputs.json (what each
// chunk's capture depended on, chunk_jobs.h) and OUT_DIR/manifest.pfm, each written
// atomically, the manifest last; chunk files of an earlier bake that the new manifest does
// not name are removed. A bake into the folder of an earlier one reuses the captures of
// chunks whose inputs did not change. Nothing is written when any input is bad.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/chunk_jobs.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {

struct BakeProgress {
  const char* pass = "";
  std::size_t done = 0;
  std::size_t total = 0;
};
using ProgressCallback = std::function<void(const BakeProgress&)>;

struct BakeOptions {
  std::filesystem::path output_dir;
  ProgressCallback progress;  // may be empty
  // Called after each output file is in place (chunks, then the manifest); may be empty.
  std::function<void(const std::filesystem::path&)> file_written;
};

struct BakeResult {
  nlohmann::json report;  // see README, "Bake report"
  std::vector<std::string> warnings;
  std::size_t chunks_written = 0;
  std::uint64_t bytes_written = 0;
};

// Throws bake::Error on bad input or when the output cannot be written.
BakeResult run_bake(const BakeSettings& settings, const BakeOptions& options);

// A bake split into chunk jobs (chunk_jobs.h says why it takes parts and a merge). Each of
// these repeats the import and probe placement, which are cheap next to the capture.
//
// The plan: every chunk with its input hash and its cost.
ChunkJobPlan plan_bake_jobs(const BakeSettings& settings, const BakeOptions& options);

// A chunk job: captures `chunks` (each one of the plan's; an error names any other) and
// writes them as parts to options.output_dir. No manifest; parts of other chunks there are
// left alone. A chunk whose part is already there, valid and from the same inputs, is
// skipped (the report's "skipped_parts"; chunks_written counts the parts written).
BakeResult bake_chunk_parts(const BakeSettings& settings, const std::vector<ChunkCoord>& chunks,
                            const BakeOptions& options);

// The merge: finds every chunk of the plan among the parts in `part_dirs` (the first folder
// with a valid part wins), lights them and writes chunks and manifest to options.output_dir
// exactly as run_bake() would. When any chunk is missing or its part is invalid or from other
// inputs it throws bake::Error naming each such chunk, and writes nothing.
BakeResult merge_chunk_parts(const BakeSettings& settings, const std::vector<std::filesystem::path>& part_dirs,
                             const BakeOptions& options);

}  // namespace probeforge::bake
