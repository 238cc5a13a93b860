#include <signal.h>

#include <cstdlib>
#include <iostream>

#include "commands.h"
#include "bake_input.h"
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
  std::string chunks;
};

}  // namespace

Runner add_bake_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<BakeArgs>();
  CLI::App* cmd = app.add_subcommand("bake", "Bake a scene into chunk files and a manifest");
  cmd->footer(
      "Bake a scene into 64 m chunk files and a manifest in OUT_DIR.\n"
      "INPUT is a glTF scene (.gltf/.glb, baked with the default settings) or a settings JSON\n"
      "file that names the scene and overrides defaults (see libbake/SETTINGS.md).\n"
      "Nothing is written if the input is bad; every file is written atomically.\n"
      "\n"
      "Farms: with --chunks, bake only those chunks' captures as parts (part_X_Y_Z.pfc and\n"
      ".json) in OUT_DIR and write no manifest; 'probeforge merge' lights every part and\n"
      "writes the chunks and the manifest, byte-identical to a bake without --chunks.\n"
      "'probeforge plan' lists the chunks.");
  add_input_options(*cmd, args->input, args->quality);
  cmd->add_option("-o,--output", args->output, "Output folder (created if missing)")->required();
  cmd->add_option("--report", args->report, "Also write the bake report (JSON) to this file");
  cmd->add_option("--chunks", args->chunks,
                  "Bake only these chunks as parts for a merge: \"X,Y,Z X,Y,Z ...\" (spaces or semicolons)");
  return [args, cmd, &global]() {
    std::vector<std::string> warnings;
    const bake::BakeSettings settings = load_bake_input(args->input, args->quality, global, warnings);
    // An empty --chunks is an error (parse_chunk_list says so), never a bake of everything.
    const std::vector<bake::ChunkCoord> chunks =
        cmd->count("--chunks") == 0 ? std::vector<bake::ChunkCoord>{} : bake::parse_chunk_list(args->chunks);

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
    bake::BakeResult result =
        chunks.empty() ? bake::run_bake(settings, options) : bake::bake_chunk_parts(settings, chunks, options);
    progress.finish();
    finish_report(result, warnings, global, args->report);
    if (global.json) {
      print_json(result.report);
    } else if (!chunks.empty()) {
      if (!global.quiet)
        std::cout << "wrote " << result.chunks_written << " chunk parts to " << args->output << " ("
                  << result.bytes_written << " bytes), skipped " << result.report["skipped_parts"].size()
                  << " already there from the same inputs; 'probeforge merge' writes the chunks and the manifest\n";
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
