#include <unistd.h>

#include <chrono>
#include <iostream>

#include "commands.h"
#include <fstream>

#include "probeforge/bake/accuracy_benchmark.h"
#include "probeforge/bake/capture_benchmark.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/procedural_scenes.h"
#include "probeforge/bake/tessellation_benchmark.h"
#include "sampler_bench.h"

namespace probeforge::cli {
namespace {

struct BenchArgs {
  std::string suite = "capture";
  std::vector<std::string> scenes;
  std::size_t generated_triangles = 100000;
  bool triangles_given = false;
  bool default_only = false;
  std::string quality = "default";
  double min_spacing_m = 1.0;
  int repetitions = 3;
  std::string out = "bench_bake";
  int reference_paths = 2048;
  int points = 200;
  bool generated = true;
};

void write_text_file(const std::string& path, const std::string& text) {
  if (formats::Status s = formats::write_text_atomic(path, text); !s) throw bake::Error(s.message);
}

}  // namespace

Runner add_bench_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Measure speed (never part of the test run)");
  cmd->footer(
      "Suites:\n"
      "  capture   probe capture rays per second next to Embree's bare loop for the same rays,\n"
      "            on each --scene and on a generated terrain of --triangles triangles.\n"
      "  bake      the accuracy-vs-time table: each quality preset, G-buffer rays per texel\n"
      "            1..256, bounces 0..3, the irradiance map instead of the SH, bounce gather\n"
      "            rays per texel 4 and 9, and (with point or spot lights) local light shadows by\n"
      "            depth or by 1, 4, 16 shadow rays per texel; baked and sampled at free-space\n"
      "            points against a path-traced reference; on each --scene (settings JSON or\n"
      "            glTF) and a generated indoor scene; writes OUT.json, OUT.csv and OUT.svg.\n"
      "  sampler   samples per second per core (Google Benchmark, one thread) of single and\n"
      "            batch calls with and without PCF and the direction weight, each variant's\n"
      "            irradiance error against the path-traced reference, the batch call on each\n"
      "            slower code path this processor also runs (avx2, portable), and chunk load\n"
      "            seconds per MiB; on the first --scene (default: examples/room.json).\n"
      "  slivers   sliver analysis and fix-up speed in triangles per second on a generated\n"
      "            grid of --triangles triangles (default 1M) with 10% slivers.\n"
      "  tessellate the CPU reference tessellator on one thread, on a generated terrain of\n"
      "            --triangles base triangles (default 100K): at uniform LOD 1 and 2 next to\n"
      "            OpenMesh's Loop split (update_points off) and OpenSubdiv's Bfr pattern for the\n"
      "            same output, then the talk's two view-dependent scenarios (about 600K and\n"
      "            1.3M output triangles) with time per pass, pool bytes and the share of the\n"
      "            machine's memory write bandwidth (memset, timed between each row's own\n"
      "            repetitions); and LOD 1, LOD 2 and the views with tessellate and morph on\n"
      "            every thread (--threads), against the better of one and every thread's memset.\n"
      "Results: one JSON object per measured variant with --json; a table otherwise.");
  cmd->add_option("--suite", args->suite, "Which benchmark")->check(CLI::IsMember({"capture", "bake", "sampler", "slivers", "tessellate"}));
  cmd->add_option("--out", args->out, "bake suite: prefix of the JSON, CSV and SVG files");
  cmd->add_option("--reference-paths", args->reference_paths, "bake and sampler suites: paths per reference point")
      ->check(CLI::Range(16, 1 << 20))
      ->capture_default_str();
  cmd->add_option("--points", args->points,
                  "bake and sampler suites: free-space positions to measure at, spread evenly over the free\n"
                  "points of a 9 x 5 x 9 grid over the scene bounds, each read with normals +Y and +X")
      ->check(CLI::Range(1, 405))
      ->capture_default_str();
  cmd->add_flag("!--no-generated", args->generated, "Skip the generated scene");
  cmd->add_flag("--default-only", args->default_only, "bake suite: only the default preset (one bake a scene)");
  cmd->add_option("--scene", args->scenes, "Scene files to measure (repeatable)");
  cmd->add_option("--triangles", args->generated_triangles, "Triangles of the generated terrain (0: none)")
      ->each([args](const std::string&) { args->triangles_given = true; });
  cmd->add_option("--quality", args->quality, "Capture quality preset")
      ->check(CLI::IsMember({"draft", "default", "high", "reference"}))
      ->capture_default_str();
  cmd->add_option("--min-spacing", args->min_spacing_m, "Finest cell edge limit, metres")
      ->check(CLI::Range(0.25, 64.0))
      ->capture_default_str();
  cmd->add_option("--repetitions", args->repetitions, "Runs per variant; the best is reported")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  return [args, &global]() {
    if (args->suite == "sampler") {
      SamplerBenchOptions o;
      o.settings = args->scenes.empty() ? std::string("examples/room.json") : args->scenes.front();
      o.reference_paths = std::min(args->reference_paths, 1 << 14);
      o.points = args->points;
      o.quiet = global.quiet;
      const nlohmann::json rows = run_sampler_bench(o);
      if (global.json) {
        print_json(rows);
        return kExitOk;
      }
      std::printf("%-8s %-5s %-10s %-9s %16s %8s %8s\n", "call", "pcf", "direction", "path", "samples/s/core", "median",
                  "p95");
      for (const auto& r : rows) {
        if (r.contains("variant")) {
          std::printf("chunk load: %.2f MiB in %.4f s, %.4f s per MiB\n", r["mib"].get<double>(), r["seconds"].get<double>(),
                      r["seconds_per_mib"].get<double>());
          continue;
        }
        std::printf("%-8s %-5s %-10s %-9s %16.4g %7.1f%% %7.1f%%\n", r["call"].get<std::string>().c_str(),
                    r["pcf"].get<bool>() ? "on" : "off", r["direction_weight"].get<bool>() ? "on" : "off",
                    r["path"].get<std::string>().c_str(), r["samples_per_s_per_core"].get<double>(),
                    100 * r["median_relative_error"].get<double>(),
                    100 * r["p95_relative_error"].get<double>());
      }
      return kExitOk;
    }
    if (args->suite == "tessellate") {
      bake::TessellationBenchmarkOptions o;
      o.base_triangles = args->triangles_given ? args->generated_triangles : 100000;
      o.repetitions = args->repetitions;
      if (o.base_triangles < 2) throw bake::Error("bench --suite tessellate needs --triangles of at least 2");
      const nlohmann::json rows = bake::benchmark_tessellation(o);
      if (global.json) {
        print_json(rows);
        return kExitOk;
      }
      std::printf("%-16s %-26s %10s %10s %14s %9s %s\n", "scenario", "variant", "base", "output", "triangles/s",
                  "speedup", "notes");
      for (const auto& r : rows) {
        if (r["variant"] == "memset_write" || r["variant"] == "memset_write_threads") {
          std::printf("memory write bandwidth (memset, %d thread%s): %.2f GB/s\n", r["threads"].get<int>(),
                      r["threads"].get<int>() == 1 ? "" : "s", r["bytes_per_s"].get<double>() / 1e9);
          continue;
        }
        std::string notes;
        char buf[160];
        if (r.contains("fraction_of_memset_bandwidth")) {
          std::snprintf(buf, sizeof buf, "writes %.0f%% of memset's %.1f GB/s (%.0f%% of %.1f timed with the row)",
                        100 * r.value("fraction_of_opening_memset_bandwidth", 0.0),
                        r.value("opening_memset_bytes_per_s", 0.0) / 1e9,
                        100 * r["fraction_of_memset_bandwidth"].get<double>(),
                        r.value("memset_bytes_per_s", 0.0) / 1e9);
          notes += buf;
          if (r.value("morph_rewritten_bytes", 0.0) > 0) {
            std::snprintf(buf, sizeof buf, "; %.0f%% with morph's %.1f MB of rewrites",
                          100 * r["fraction_of_memset_bandwidth_all_writes"].get<double>(),
                          r["morph_rewritten_bytes"].get<double>() / 1e6);
            notes += buf;
          }
        }
        if (r.contains("pool_mib")) {
          std::snprintf(buf, sizeof buf, "; pools %.1f MiB (talk: 144 MiB for 1.3M)", r["pool_mib"].get<double>());
          notes += buf;
        }
        std::printf("%-16s %-26s %10zu %10zu %14.4g %9s %s\n", r["scenario"].get<std::string>().c_str(),
                    r["variant"].get<std::string>().c_str(), r["base_triangles"].get<std::size_t>(),
                    r["output_triangles"].get<std::size_t>(), r["output_triangles_per_s"].get<double>(),
                    r.contains("probeforge_speedup")
                        ? (std::to_string(int(std::lround(r["probeforge_speedup"].get<double>()))) + "x").c_str()
                        : "", notes.c_str());
      }
      return kExitOk;
    }
    if (args->suite == "slivers") {
      // --triangles when given, else the 1M.
      const std::size_t triangles = args->triangles_given ? args->generated_triangles : 1000000;
      bake::SliverMesh mesh = bake::make_sliver_benchmark_mesh(triangles, 0.10);
      const bake::SliverFixSettings settings;
      auto t0 = std::chrono::steady_clock::now();
      const bake::SliverSummary before = bake::summarize_slivers(mesh, settings.thresholds);
      const double analysis = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t0 = std::chrono::steady_clock::now();
      const bake::SliverFixReport fix = bake::fix_slivers(mesh, settings);
      const double fixing = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const std::size_t slivers_before = before.needles + before.caps + before.degenerate;
      const std::size_t slivers_after = fix.after.needles + fix.after.caps + fix.after.degenerate;
      const nlohmann::json row = {{"suite", "slivers"},
                                  {"triangles", before.triangles},
                                  {"slivers_before", slivers_before},
                                  {"slivers_after", slivers_after},
                                  {"analysis_seconds", analysis},
                                  {"analysis_triangles_per_s", double(before.triangles) / analysis},
                                  {"fix_seconds", fixing},
                                  {"fix_triangles_per_s", double(before.triangles) / fixing},
                                  {"collapses", fix.collapses},
                                  {"flips", fix.flips},
                                  {"passes", fix.passes}};
      if (global.json) {
        print_json(nlohmann::json::array({row}));
        return kExitOk;
      }
      std::printf("slivers: %zu triangles, %zu slivers (%.1f%%) -> %zu\n", before.triangles, slivers_before,
                  100.0 * double(slivers_before) / double(before.triangles), slivers_after);
      std::printf("analysis %.3f s (%.3g triangles/s), fix %.3f s (%.3g triangles/s, %zu collapses, %zu flips, %zu passes)\n",
                  analysis, double(before.triangles) / analysis, fixing, double(before.triangles) / fixing, fix.collapses,
                  fix.flips, fix.passes);
      return kExitOk;
    }
    if (args->suite == "bake") {
      // The results must not land on an input: `--scene level.json --out level` would
      // replace the settings with the table.
      for (const std::string& scene : args->scenes)
        for (const char* ext : {".json", ".csv", ".svg"}) {
          std::error_code a, b;
          const auto in = std::filesystem::weakly_canonical(scene, a), out = std::filesystem::weakly_canonical(args->out + ext, b);
          if (!a && !b && in == out)
            throw bake::Error(scene + ": --out " + args->out + " would overwrite this file with the results; choose another --out");
        }
      nlohmann::json rows = nlohmann::json::array();
      const std::filesystem::path work = std::filesystem::temp_directory_path() / ("probeforge_bench_" + std::to_string(::getpid()));
      std::filesystem::create_directories(work);
      bake::AccuracyOptions options;
      options.reference_paths = args->reference_paths;
      options.max_points = args->points;
      options.default_only = args->default_only;
      options.work_dir = work;
      options.progress = [&](const std::string& what) {
        if (!global.quiet) std::cerr << "bench bake: " << what << "\n";
      };
      auto run = [&](const std::string& input, const std::string& name) {
        std::vector<std::string> warnings;
        const bake::BakeSettings s = std::filesystem::path(input).extension() == ".json"
                                         ? bake::load_settings_file(input, warnings)
                                         : bake::default_settings(input);
        for (auto& row : bake::benchmark_bake_accuracy(s, name, options)) rows.push_back(row);
      };
      for (const std::string& path : args->scenes) run(path, path);
      if (args->generated) {
        bake::write_indoor_benchmark_scene(work / "indoor.glb", work / "indoor.json");
        run((work / "indoor.json").string(), "generated indoor room");
      }
      std::error_code ec;
      std::filesystem::remove_all(work, ec);
      write_text_file(args->out + ".json", rows.dump(2) + "\n");
      write_text_file(args->out + ".csv", bake::accuracy_csv(rows));
      write_text_file(args->out + ".svg", bake::accuracy_svg(rows));
      if (global.json) {
        print_json(rows);
        return kExitOk;
      }
      std::printf("%-28s %-24s %-9s %9s %9s %8s %8s %8s  %-17s %s\n", "scene", "knob", "value", "seconds", "points",
                  "median", "p95", "worst", "at probes (m/p95)", "reference vs itself (median / p95)");
      for (const auto& r : rows) {
        char at_probes[32] = "-";
        if (r["probe_points"].get<int>() > 0)
          std::snprintf(at_probes, sizeof at_probes, "%.1f%% / %.1f%%",
                        100 * r["probe_median_relative_error"].get<double>(),
                        100 * r["probe_p95_relative_error"].get<double>());
        // Points measured (the threshold keeps those at least 1% of the brightest) of those sampled.
        char points[24];
        std::snprintf(points, sizeof points, "%d/%d", r["points"].get<int>(), r["points_total"].get<int>());
        std::printf("%-28s %-24s %-9s %9.2f %9s %7.1f%% %7.1f%% %7.1f%%  %-17s %.1f%% / %.1f%%\n",
                    r["scene"].get<std::string>().substr(0, 28).c_str(), r["knob"].get<std::string>().c_str(),
                    r["value"].get<std::string>().c_str(), r["bake_wall_seconds"].get<double>(), points,
                    100 * r["median_relative_error"].get<double>(), 100 * r["p95_relative_error"].get<double>(),
                    100 * r["worst_relative_error"].get<double>(), at_probes,
                    100 * r["reference_seed_difference_median"].get<double>(),
                    100 * r["reference_seed_difference_p95"].get<double>());
      }
      std::printf("wrote %s.json, %s.csv, %s.svg\n", args->out.c_str(), args->out.c_str(), args->out.c_str());
      return kExitOk;
    }
    bake::BakeSettings settings;
    settings.probes.min_spacing_m = args->min_spacing_m;
    bake::parse_quality(args->quality, settings.quality);  // CLI11 checked the name
    nlohmann::json rows = nlohmann::json::array();
    auto run = [&](const bake::Scene& scene, const std::string& name) {
      if (!global.quiet) std::cerr << "bench capture: " << name << "...\n";
      for (auto& row : bake::benchmark_capture(scene, name, settings, args->repetitions)) rows.push_back(row);
    };
    for (const std::string& path : args->scenes) run(bake::import_scene_file(path), path);
    if (args->generated_triangles > 0)
      run(bake::make_terrain_scene(args->generated_triangles, 120.0),
          "generated terrain " + std::to_string(args->generated_triangles) + " triangles");
    if (global.json) {
      print_json(rows);
      return kExitOk;
    }
    std::printf("%-44s %-17s %9s %12s %9s %14s %8s\n", "scene", "variant", "probes", "rays", "seconds", "rays/s",
                "ratio");
    for (const auto& r : rows)
      std::printf("%-44s %-17s %9zu %12llu %9.3f %14.4g %8s\n", r["scene"].get<std::string>().substr(0, 44).c_str(),
                  r["variant"].get<std::string>().c_str(), r["probes"].get<std::size_t>(),
                  (unsigned long long)r["rays"].get<std::uint64_t>(), r["wall_seconds"].get<double>(),
                  r["rays_per_s"].get<double>(),
                  r.contains("ratio_to_bare_loop")
                      ? std::to_string(r["ratio_to_bare_loop"].get<double>()).substr(0, 5).c_str()
                      : "");
    return kExitOk;
  };
}

}  // namespace probeforge::cli
