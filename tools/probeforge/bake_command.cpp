#include <signal.h>

#include <cstdlib>
#include <iostream>

#include "commands.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::cli {
namespace {

struct BakeArgs {
  std::string input;
  std::string output;
  std::string report;
  std::string quality;
};

}  // namespace

Runner add_bake_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<BakeArgs>();
  CLI::App* cmd = app.add_subcommand("bake", "Bake a scene into chunk files and a manifest");
  cmd->footer(
      "Bake a scene into 64 m chunk files and a manifest in OUT_DIR.\n"
      "INPUT is a glTF scene (.gltf/.glb, baked with the default settings) or a settings JSON\n"
      "file that names the scene and overrides defaults (see libbake/SETTINGS.md).\n"
      "Nothing is written if the input is bad; every file is written atomically.");
  cmd->add_option("INPUT", args->input, "Scene (.gltf, .glb, .obj, .ply, .off, .stl) or settings (.json)")
      ->required();
  cmd->add_option("-o,--output", args->output, "Output folder (created if missing)")->required();
  cmd->add_option("--report", args->report, "Also write the bake report (JSON) to this file");
  cmd->add_option("--quality", args->quality, "Quality preset, overriding the settings")
      ->check(CLI::IsMember({"draft", "default", "high", "reference"}));
  return [args, &global]() {
    std::vector<std::string> warnings;
    const std::filesystem::path input(args->input);
    bake::BakeSettings settings = input.extension() == ".json" ? bake::load_settings_file(input, warnings)
                                                               : bake::default_settings(input);
    if (!args->quality.empty()) bake::parse_quality(args->quality, settings.quality);  // CLI11 checked the name
    for (const std::string& w : warnings) print_warning(global, w);

    Progress progress(global);
    bake::BakeOptions options;
    options.output_dir = args->output;
    options.progress = [&progress](const bake::BakeProgress& p) { progress.update(p.pass, p.done, p.total); };
    // Fault injection for the crash-safety test: PROBEFORGE_FAULT_KILL_AFTER_FILES=K makes the
    // bake SIGKILL itself right after its K-th output file is in place.
    if (const char* k = std::getenv("PROBEFORGE_FAULT_KILL_AFTER_FILES"); k && *k) {
      const long after = std::strtol(k, nullptr, 10);
      options.file_written = [after, written = 0L](const std::filesystem::path&) mutable {
        if (++written >= after) ::raise(SIGKILL);
      };
    }
    bake::BakeResult result = bake::run_bake(settings, options);
    progress.finish();
    nlohmann::json all_warnings = warnings;
    for (const std::string& w : result.warnings) all_warnings.push_back(w);
    result.report["warnings"] = all_warnings;
    for (const std::string& w : result.warnings) print_warning(global, w);
    if (!args->report.empty()) {
      const std::string text = result.report.dump(2) + "\n";
      if (formats::Status s = formats::write_text_atomic(args->report, text); !s) throw bake::Error(s.message);
    }
    if (global.json) {
      print_json(result.report);
    } else if (!global.quiet) {
      const auto& scene = result.report["scene"];
      std::cout << "baked " << scene["source"].get<std::string>() << ": " << scene["triangles"] << " triangles, "
                << scene["materials"] << " materials, " << scene["lights"]["directional"].get<int>() +
                                                              scene["lights"]["point"].get<int>() +
                                                              scene["lights"]["spot"].get<int>()
                << " lights, " << scene["degenerate_triangles"] << " degenerate triangles\n";
      std::cout << "wrote " << result.chunks_written << " chunks and the manifest to " << args->output << " ("
                << result.bytes_written << " bytes)\n";
    }
    return kExitOk;
  };
}

}  // namespace probeforge::cli
