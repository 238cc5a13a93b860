#include <iostream>

#include "bake_input.h"
#include "commands.h"
#include "probeforge/bake/bake.h"

namespace probeforge::cli {
namespace {

struct MergeArgs {
  std::string input;
  std::vector<std::string> parts;
  std::string output;
  std::string report;
  std::string quality;
};

}  // namespace

Runner add_merge_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* cmd = app.add_subcommand("merge", "Light chunk jobs' parts and write the chunks and the manifest");
  cmd->footer(
      "Finds every chunk of the bake (see 'probeforge plan') among the parts that\n"
      "'probeforge bake --chunks' wrote to the PARTS folders, lights them all together (bounce\n"
      "light crosses chunk borders) and writes the chunks and the manifest to OUT_DIR, byte-\n"
      "identical to a bake of INPUT without --chunks. INPUT and --quality must be what the jobs\n"
      "were given: a part baked from other inputs does not count. When any chunk is missing or\n"
      "its part is invalid, merge names each one, exits 1 and writes nothing.");
  add_input_options(*cmd, args->input, args->quality, "Quality preset, as given to the jobs");
  cmd->add_option("PARTS", args->parts, "Folders with the jobs' parts (part_X_Y_Z.pfc and .json)")->required();
  cmd->add_option("-o,--output", args->output, "Output folder (created if missing)")->required();
  cmd->add_option("--report", args->report, "Also write the report (JSON) to this file");
  return [args, &global]() {
    std::vector<std::string> warnings;
    const bake::BakeSettings settings = load_bake_input(args->input, args->quality, global, warnings);
    Progress progress(global);
    bake::BakeOptions options;
    options.output_dir = args->output;
    options.progress = [&progress](const bake::BakeProgress& p) { progress.update(p.pass, p.done, p.total); };
    std::vector<std::filesystem::path> dirs(args->parts.begin(), args->parts.end());
    bake::BakeResult result = bake::merge_chunk_parts(settings, dirs, options);
    progress.finish();
    finish_report(result, warnings, global, args->report);
    if (global.json)
      print_json(result.report);
    else if (!global.quiet)
      std::cout << "merged " << result.chunks_written << " chunks from " << dirs.size()
                << " part folder(s); wrote them and the manifest to " << args->output << " ("
                << result.bytes_written << " bytes)\n";
    return kExitOk;
  };
}

}  // namespace probeforge::cli
