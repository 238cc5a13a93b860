#include <cstdio>
#include <iostream>

#include "bake_input.h"
#include "commands.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::cli {
namespace {

struct PlanArgs {
  std::string input;
  std::string output;
  std::string quality;
};

}  // namespace

Runner add_plan_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand("plan", "List a bake's chunks, their input hashes and costs, for chunk jobs");
  cmd->footer(
      "Imports the scene and places the probes (seconds, no rays) and lists every 64 m chunk the\n"
      "bake writes: its coordinate, the probes its capture traces, the rays that costs (what to\n"
      "balance jobs by) and an input hash over everything that can change its bytes (the scene,\n"
      "the settings, the chunk's cells and probes, the tool's version).\n"
      "Then: 'probeforge bake INPUT --chunks \"X,Y,Z ...\" -o PARTS' per job, and\n"
      "'probeforge merge INPUT PARTS... -o OUT_DIR' once every job is done.");
  add_input_options(*cmd, args->input, args->quality);
  cmd->add_option("-o,--output", args->output, "Write the plan (JSON) to this file");
  return [args, &global]() {
    std::vector<std::string> warnings;
    const bake::BakeSettings settings = load_bake_input(args->input, args->quality, global, warnings);
    const bake::ChunkJobPlan plan = bake::plan_bake_jobs(settings, {});
    const nlohmann::json j = bake::chunk_job_plan_to_json(plan, args->input);
    if (!args->output.empty())
      if (formats::Status s = formats::write_text_atomic(args->output, j.dump(2) + "\n"); !s) throw bake::Error(s.message);
    if (global.json) {
      print_json(j);
    } else if (!global.quiet) {
      std::uint64_t rays = 0;
      for (const bake::ChunkJob& c : plan.chunks) rays += c.estimated_rays;
      std::cout << plan.chunks.size() << " chunks, " << rays << " capture rays in all\n";
      std::printf("%-20s %10s %16s  %s\n", "chunk", "probes", "capture rays", "input hash");
      for (std::size_t i = 0; i < plan.chunks.size(); ++i) {
        const bake::ChunkJob& c = plan.chunks[i];
        std::printf("%-20s %10llu %16llu  %s\n", bake::chunk_coord_text(c.coord).c_str(),
                    static_cast<unsigned long long>(c.probes), static_cast<unsigned long long>(c.estimated_rays),
                    j["chunks"][i]["input_hash"].get<std::string>().c_str());
      }
      std::fflush(stdout);
    }
    return kExitOk;
  };
}

}  // namespace probeforge::cli
