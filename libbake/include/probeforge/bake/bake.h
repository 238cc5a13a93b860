// The bake pipeline: import, plan, place, capture, light, write. Each pass is its own
// algorithm file; this runs them in order, times them and writes the report.
//
// Output: OUT_DIR/chunk_<x>_<y>_<z>.pfc per 64 m chunk and OUT_DIR/manifest.pfm, each
// written atomically, the manifest last; .pfc files of an earlier bake that the new
// manifest does not name are removed. Nothing is written when any input is bad.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

}  // namespace probeforge::bake
