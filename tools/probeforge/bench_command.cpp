#include <iostream>

#include "commands.h"
#include "probeforge/bake/capture_benchmark.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/procedural_scenes.h"

namespace probeforge::cli {
namespace {

struct BenchArgs {
  std::string suite = "capture";
  std::vector<std::string> scenes;
  std::size_t generated_triangles = 100000;
  std::string quality = "default";
  double min_spacing_m = 1.0;
  int repetitions = 3;
};

}  // namespace

Runner add_bench_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Measure speed (never part of the test run)");
  cmd->footer(
      "Suites:\n"
      "  capture   probe capture rays per second next to Embree's bare loop for the same rays,\n"
      "            on each --scene and on a generated terrain of --triangles triangles.\n"
      "Results: one JSON object per measured variant with --json; a table otherwise.");
  cmd->add_option("--suite", args->suite, "Which benchmark")->check(CLI::IsMember({"capture"}));
  cmd->add_option("--scene", args->scenes, "Scene files to measure (repeatable)");
  cmd->add_option("--triangles", args->generated_triangles, "Triangles of the generated terrain (0: none)");
  cmd->add_option("--quality", args->quality, "Capture quality preset")
      ->check(CLI::IsMember({"draft", "default", "high", "reference"}));
  cmd->add_option("--min-spacing", args->min_spacing_m, "Finest cell edge limit, metres")->check(CLI::Range(0.25, 64.0));
  cmd->add_option("--repetitions", args->repetitions, "Runs per variant; the best is reported")->check(CLI::Range(1, 100));
  return [args, &global]() {
    bake::BakeSettings settings;
    settings.probes.min_spacing_m = args->min_spacing_m;
    settings.quality = args->quality == "draft"       ? bake::Quality::draft
                       : args->quality == "high"      ? bake::Quality::high
                       : args->quality == "reference" ? bake::Quality::reference
                                                      : bake::Quality::standard;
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
