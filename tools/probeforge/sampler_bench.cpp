#include "sampler_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "probeforge/bake/accuracy_benchmark.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/settings.h"
#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_world.h"

#ifdef PROBEFORGE_HAVE_BENCHMARK
#include <benchmark/benchmark.h>
#endif

namespace probeforge::cli {
namespace {

double luminance(const runtime::Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

#ifdef PROBEFORGE_HAVE_BENCHMARK
// Collects each run's samples per second (iterations x samples per iteration / real time).
class Collector : public benchmark::BenchmarkReporter {
 public:
  explicit Collector(std::map<std::string, double>& rates, std::size_t per_iteration)
      : rates_(rates), per_iteration_(per_iteration) {}
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (!r.error_occurred && r.real_accumulated_time > 0)
        rates_[r.run_name.function_name] = double(r.iterations) * double(per_iteration_) / r.real_accumulated_time;
  }

 private:
  std::map<std::string, double>& rates_;
  std::size_t per_iteration_;
};
#endif

}  // namespace

nlohmann::json run_sampler_bench(const SamplerBenchOptions& options) {
#ifndef PROBEFORGE_HAVE_BENCHMARK
  (void)options;
  throw bake::Error("bench --suite sampler: this build has no Google Benchmark (configure with -DPROBEFORGE_BUILD_BENCHMARKS=ON)");
#else
  std::vector<std::string> warnings;
  const bake::BakeSettings settings = std::filesystem::path(options.settings).extension() == ".json"
                                          ? bake::load_settings_file(options.settings, warnings)
                                          : bake::default_settings(options.settings);
  const std::filesystem::path work =
      std::filesystem::temp_directory_path() / ("probeforge_sampler_bench_" + std::to_string(::getpid()));
  std::error_code ec;
  std::filesystem::remove_all(work, ec);
  bake::run_bake(settings, bake::BakeOptions{work, {}, {}});
  nlohmann::json rows = nlohmann::json::array();

  // Chunk load time per MiB: open the folder and load every chunk (read and check), best of 3.
  double best = 1e30, mib = 0;
  for (int rep = 0; rep < 3; ++rep) {
    runtime::ProbeWorld w;
    const auto t0 = std::chrono::steady_clock::now();
    if (formats::Status s = w.open(work); !s) throw bake::Error(s.message);
    w.stream_around({0, 0, 0}, 1e12);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    mib = 0;
    for (const auto& [k, c] : w.snapshot()->chunks) mib += double(c->bytes.size()) / (1024.0 * 1024.0);
  }
  rows.push_back({{"suite", "sampler"}, {"scene", options.settings}, {"variant", "chunk_load"}, {"mib", mib},
                  {"seconds", best}, {"seconds_per_mib", mib > 0 ? best / mib : 0.0}});

  runtime::ProbeWorld world;
  if (formats::Status s = world.open(work); !s) throw bake::Error(s.message);
  world.stream_around({0, 0, 0}, 1e12);
  const auto snap = world.snapshot();
  // Speed: 4096 points spread over the baked region with random normals (fixed seed).
  std::vector<std::array<double, 3>> positions;
  std::vector<std::array<float, 3>> normals;
  {
    // Around the free-space grid points of the scene (where an engine samples), not in the
    // empty rest of its chunks.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<float> g;
    const auto refs = bake::reference_points(settings, 16, 1000000);  // only their positions are used
    while (positions.size() < 4096 && !refs.empty()) {
      const auto& r = refs[positions.size() % refs.size()];
      positions.push_back({r.position[0] + (u(rng) - 0.5), r.position[1] + (u(rng) - 0.5), r.position[2] + (u(rng) - 0.5)});
      std::array<float, 3> n{g(rng), g(rng), g(rng)};
      const float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) + 1e-9f;
      normals.push_back({n[0] / l, n[1] / l, n[2] / l});
    }
    if (positions.empty()) throw bake::Error(options.settings + ": no free-space points to sample at");
  }
  // Error of each weighting against the path-traced reference.
  if (!options.quiet) std::fprintf(stderr, "bench sampler: reference (%d paths a point)\n", options.reference_paths);
  const std::vector<bake::ReferencePoint> refs =
      bake::reference_points(settings, options.reference_paths, options.points);
  std::map<std::string, double> rates;
  struct Variant {
    std::string name;
    bool batch, pcf, direction;
    runtime::SamplerPath path = runtime::SamplerPath::fastest;
    runtime::ProbeWeightSettings settings() const {
      runtime::ProbeWeightSettings ws;
      ws.pcf = pcf;
      ws.direction_weight = direction;
      ws.path = path;
      return ws;
    }
  };
  std::vector<Variant> variants;
  for (bool batch : {false, true})
    for (bool pcf : {true, false})
      for (bool direction : {true, false})
        variants.push_back({std::string(batch ? "batch" : "single") + (pcf ? "/pcf" : "/no_pcf") +
                                (direction ? "/direction" : "/no_direction"),
                            batch, pcf, direction});
  // What the slower code paths this processor also runs give for the headline call.
  const runtime::SamplerPath fastest = runtime::sampler_path_used({});
  for (runtime::SamplerPath path : {runtime::SamplerPath::avx2, runtime::SamplerPath::portable}) {
    runtime::ProbeWeightSettings ws;
    ws.path = path;
    if (path != fastest && runtime::sampler_path_used(ws) == path)
      variants.push_back(
          {std::string("batch/pcf/direction/") + runtime::sampler_path_name(path), true, true, true, path});
  }
  std::vector<runtime::IrradianceSample> out(positions.size());
  for (const Variant& v : variants) {
    const runtime::ProbeWeightSettings ws = v.settings();
    benchmark::RegisterBenchmark(v.name.c_str(), [&, v, ws](benchmark::State& state) {
      for (auto _ : state) {
        if (v.batch) {
          runtime::sample_irradiance_batch(*snap, positions.data(), normals.data(), positions.size(), out.data(), ws);
        } else {
          for (std::size_t i = 0; i < positions.size(); ++i) out[i] = runtime::sample_irradiance(*snap, positions[i], normals[i], ws);
        }
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
      }
    })->MinTime(options.min_seconds)->Unit(benchmark::kMillisecond);
  }
  Collector collector(rates, positions.size());
  benchmark::RunSpecifiedBenchmarks(&collector);
  benchmark::ClearRegisteredBenchmarks();
  for (const Variant& v : variants) {
    const runtime::ProbeWeightSettings ws = v.settings();
    double brightest = 0;
    for (const auto& r : refs) brightest = std::max(brightest, luminance(r.irradiance));
    std::vector<double> errors;
    for (const auto& r : refs) {
      const double lr = luminance(r.irradiance);
      if (!(lr >= 0.01 * brightest) || !(lr > 0)) continue;
      const runtime::IrradianceSample s = runtime::sample_irradiance(*snap, r.position, r.normal, ws);
      if (s.status == runtime::SampleStatus::outside) continue;
      errors.push_back(std::fabs(luminance(s.rgb) - lr) / lr);
    }
    rows.push_back({{"suite", "sampler"},
                    {"scene", options.settings},
                    {"call", v.batch ? "batch" : "single"},
                    {"pcf", v.pcf},
                    {"direction_weight", v.direction},
                    {"path", runtime::sampler_path_name(runtime::sampler_path_used(ws))},
                    {"samples_per_s_per_core", rates.count(v.name) ? rates[v.name] : 0.0},
                    {"points", errors.size()},
                    {"median_relative_error", bake::percentile(errors, 0.5)},
                    {"p95_relative_error", bake::percentile(errors, 0.95)}});
  }
  std::filesystem::remove_all(work, ec);
  return rows;
#endif
}

}  // namespace probeforge::cli
