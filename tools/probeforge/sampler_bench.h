// bench --suite sampler: the sampler's speed (Google Benchmark) and what each weighting buys.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace probeforge::cli {

struct SamplerBenchOptions {
  std::string settings;      // a settings JSON or a scene file
  int reference_paths = 1024;
  int points = 200;          // free-space positions of the accuracy columns (accuracy_benchmark.h)
  double min_seconds = 0.3;  // Google Benchmark's minimum time per variant
  bool quiet = false;
};

// Rows: {"suite": "sampler", "scene", "call": "single" | "batch", "pcf", "direction_weight",
// "samples_per_s_per_core", "median_relative_error", "p95_relative_error"} and one
// {"suite": "sampler", "scene", "variant": "chunk_load", "mib", "seconds", "seconds_per_mib"}.
nlohmann::json run_sampler_bench(const SamplerBenchOptions& options);

}  // namespace probeforge::cli
