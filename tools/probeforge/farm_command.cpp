#include <unistd.h>

#include <array>
#include <cstdio>
#include <iostream>

#include "bake_input.h"
#include "commands.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/slurm_farm.h"

namespace probeforge::cli {
namespace {

struct FarmArgs {
  std::string input;
  std::string output;
  std::string quality;
  std::string partition;
  std::string probeforge;
  std::size_t tasks = 8;
  bool submit = false;
};

std::filesystem::path this_executable() {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : p;
}

int print_farm_status(const std::string& folder, const GlobalOptions& global) {
  const std::vector<bake::FarmTaskStatus> tasks = bake::slurm_farm_status(folder);
  std::string unfinished;
  nlohmann::json j = nlohmann::json::array();
  for (const bake::FarmTaskStatus& t : tasks) {
    nlohmann::json missing = nlohmann::json::array();
    for (const auto& [c, why] : t.missing) missing.push_back({{"coord", c}, {"problem", why}});
    j.push_back({{"task", t.task}, {"chunks", t.chunks}, {"missing", missing}, {"last_log_line", t.last_log_line}});
    if (!t.missing.empty()) unfinished += (unfinished.empty() ? "" : ",") + std::to_string(t.task);
    if (global.json || global.quiet) continue;
    const std::string chunks = bake::chunk_list_text(t.chunks);
    if (t.missing.empty()) {
      std::cout << "task " << t.task << " (" << chunks << "): done\n";
      continue;
    }
    std::cout << "task " << t.task << " (" << chunks << "): " << t.missing.size() << " of " << t.chunks.size()
              << " chunks not done:";
    for (const auto& [c, why] : t.missing) std::cout << " " << bake::chunk_coord_text(c) << " (" << why << ")";
    std::cout << "\n";
    if (!t.last_log_line.empty()) std::cout << "  log: " << t.last_log_line << "\n";
  }
  const std::filesystem::path farm = std::filesystem::path(folder) / "farm";
  if (global.json) {
    print_json({{"tasks", j}, {"unfinished", unfinished}});
  } else if (!global.quiet) {
    if (unfinished.empty())
      std::cout << "every task is done: sbatch " << (farm / "merge.sbatch").string() << " merges (if it has not run)\n";
    else
      std::cout << "resubmit: sbatch --array=" << unfinished << " " << (farm / "bake_array.sbatch").string()
                << ", then sbatch --dependency=afterok:JOB --kill-on-invalid-dep=yes " << (farm / "merge.sbatch").string()
                << "\n";
  }
  return unfinished.empty() ? kExitOk : kExitFailed;
}

}  // namespace

Runner add_farm_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<FarmArgs>();
  CLI::App* farm = app.add_subcommand("farm", "Bake on a compute farm (Slurm): chunk jobs and a merge");
  farm->require_subcommand(1);
  CLI::App* cmd = farm->add_subcommand("slurm", "Write (and with --submit, submit) a Slurm job array and its merge");
  cmd->footer(
      "Plans the bake (probeforge plan), groups its chunks into --tasks array tasks of about\n"
      "equal capture cost and writes OUT_DIR/farm/: tasks.txt (task K's chunks on line K),\n"
      "bake_array.sbatch (each task: probeforge bake --chunks into OUT_DIR/parts), merge.sbatch\n"
      "(probeforge merge into OUT_DIR/baked) and submit.sh, which submits the array and then the\n"
      "merge with --dependency=afterok:ARRAY --kill-on-invalid-dep=yes, so a failed task cancels\n"
      "the merge instead of leaving it pending. Logs and reports go to OUT_DIR/farm/logs.\n"
      "After a failure: sbatch --array=K OUT_DIR/farm/bake_array.sbatch redoes task K (parts\n"
      "already there from the same inputs are skipped), then sbatch OUT_DIR/farm/merge.sbatch.\n"
      "INPUT, OUT_DIR and the tool must be on storage every node sees.");
  add_input_options(*cmd, args->input, args->quality);
  cmd->add_option("-o,--output", args->output, "Farm folder: parts/, baked/ and farm/ go here")->required();
  cmd->add_option("--tasks", args->tasks, "Array tasks (at most one per chunk)")->check(CLI::Range(1, 100000));
  cmd->add_option("--partition", args->partition, "Slurm partition for both jobs");
  cmd->add_option("--probeforge", args->probeforge, "The probeforge the tasks run (default: this one)");
  cmd->add_flag("--submit", args->submit, "Also submit with sbatch (run on a login node)");
  auto status_dir = std::make_shared<std::string>();
  CLI::App* status = farm->add_subcommand("status", "Which farm tasks are done, and how to resubmit the others");
  status->footer(
      "Reads FARM_DIR/farm/tasks.txt and checks each task's parts in FARM_DIR/parts (record,\n"
      "size and CRC), printing per task done or the chunks still missing, the last line of its\n"
      "log, and the sbatch line that resubmits just the unfinished tasks.\n"
      "Exit 0 when every task is done, 1 when any is not.");
  status->add_option("FARM_DIR", *status_dir, "The folder given to farm slurm -o")->required();
  const Runner run_status = [status_dir, &global]() { return print_farm_status(*status_dir, global); };
  const Runner run_slurm = [args, &global]() {
    std::vector<std::string> warnings;
    const bake::BakeSettings settings = load_bake_input(args->input, args->quality, global, warnings);
    const bake::ChunkJobPlan plan = bake::plan_bake_jobs(settings, {});
    bake::SlurmFarmOptions o;
    o.probeforge = args->probeforge.empty() ? this_executable() : std::filesystem::absolute(args->probeforge);
    if (o.probeforge.empty()) throw bake::Error("farm: cannot tell where this probeforge is; give --probeforge PATH");
    o.input = std::filesystem::absolute(args->input);
    o.folder = std::filesystem::absolute(args->output);
    o.quality = args->quality;
    o.partition = args->partition;
    o.tasks = args->tasks;
    const bake::SlurmFarmFiles files = bake::write_slurm_farm(plan, o);
    if (!global.quiet && !global.json)
      std::cout << "wrote a Slurm farm for " << plan.chunks.size() << " chunks in " << files.tasks << " array tasks to "
                << files.submit_script.parent_path().string() << "\n";
    std::string submitted;
    if (args->submit) {
      if (std::system("command -v sbatch > /dev/null 2>&1") != 0)
        throw bake::Error("farm: sbatch is not on PATH: run " + files.submit_script.string() +
                          " where Slurm is (the scripts are written)");
      const std::string command = "bash " + bake::shell_quote(files.submit_script.string()) + " 2>&1";
      FILE* p = ::popen(command.c_str(), "r");
      if (!p) throw bake::Error("farm: cannot run " + files.submit_script.string());
      std::array<char, 512> buf;
      std::size_t n;
      while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) submitted.append(buf.data(), n);
      if (::pclose(p) != 0) throw bake::Error("farm: submitting failed: " + submitted);
      if (!global.quiet && !global.json) std::cout << submitted;
    }
    if (global.json)
      print_json({{"chunks", plan.chunks.size()},
                  {"tasks", files.tasks},
                  {"tasks_file", files.tasks_file.string()},
                  {"bake_script", files.bake_script.string()},
                  {"merge_script", files.merge_script.string()},
                  {"submit_script", files.submit_script.string()},
                  {"submitted", submitted}});
    return kExitOk;
  };
  return [status, run_status, run_slurm]() { return status->parsed() ? run_status() : run_slurm(); };
}

}  // namespace probeforge::cli
