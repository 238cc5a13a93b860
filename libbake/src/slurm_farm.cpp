#include "probeforge/bake/slurm_farm.h"

#include <algorithm>
#include <numeric>
#include <sstream>

#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::bake {
namespace {

void write_text(const std::filesystem::path& path, const std::string& text) {
  if (formats::Status s = formats::write_text_atomic(path, text); !s) throw Error(s.message);
}

}  // namespace

std::vector<std::vector<ChunkCoord>> balance_chunk_jobs(const ChunkJobPlan& plan, std::size_t tasks) {
  const std::size_t n = std::min(std::max<std::size_t>(tasks, 1), plan.chunks.size());
  std::vector<std::size_t> order(plan.chunks.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return plan.chunks[a].estimated_rays > plan.chunks[b].estimated_rays;
  });
  std::vector<std::uint64_t> load(n, 0);
  std::vector<std::vector<std::size_t>> members(n);
  for (std::size_t i : order) {
    const std::size_t g = std::size_t(std::min_element(load.begin(), load.end()) - load.begin());
    load[g] += std::max<std::uint64_t>(plan.chunks[i].estimated_rays, 1);  // empty chunks still cost a write
    members[g].push_back(i);
  }
  std::vector<std::vector<ChunkCoord>> out(n);
  for (std::size_t g = 0; g < n; ++g) {
    std::sort(members[g].begin(), members[g].end());
    for (std::size_t i : members[g]) out[g].push_back(plan.chunks[i].coord);
  }
  return out;
}

std::string shell_quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

SlurmFarmFiles write_slurm_farm(const ChunkJobPlan& plan, const SlurmFarmOptions& options) {
  if (plan.chunks.empty()) throw Error("farm: the bake has no chunks");
  for (const std::filesystem::path* p : {&options.probeforge, &options.input, &options.folder})
    if (!p->is_absolute()) throw Error("farm: internal: " + p->string() + " is not an absolute path");
  const std::vector<std::vector<ChunkCoord>> groups = balance_chunk_jobs(plan, options.tasks);
  const std::filesystem::path farm = options.folder / "farm";
  std::error_code ec;
  std::filesystem::create_directories(farm / "logs", ec);
  if (!std::filesystem::is_directory(farm / "logs", ec)) throw Error(farm.string() + ": cannot create the folder");

  SlurmFarmFiles files;
  files.tasks = groups.size();
  files.tasks_file = farm / "tasks.txt";
  files.bake_script = farm / "bake_array.sbatch";
  files.merge_script = farm / "merge.sbatch";
  files.submit_script = farm / "submit.sh";

  std::string tasks;
  for (const std::vector<ChunkCoord>& g : groups) tasks += chunk_list_text(g) + "\n";
  write_text(files.tasks_file, tasks);

  const std::string tool = shell_quote(options.probeforge.string());
  const std::string input = shell_quote(options.input.string());
  const std::string quality = options.quality.empty() ? "" : " --quality " + shell_quote(options.quality);
  const std::string partition = options.partition.empty() ? "" : "#SBATCH --partition=" + options.partition + "\n";
  const std::string logs = (farm / "logs").string();
  write_text(files.bake_script,
             "#!/bin/bash\n"
             "# probeforge chunk jobs: task K captures the chunks on line K of tasks.txt into parts/.\n"
             "# Resubmit one failed task with: sbatch --array=K " + files.bake_script.string() + "\n"
             "#SBATCH --job-name=probeforge-bake\n"
             "#SBATCH --array=1-" + std::to_string(groups.size()) + "\n"
             "#SBATCH --output=" + logs + "/bake_%a.out\n" + partition +
             "set -euo pipefail\n"
             "chunks=$(sed -n \"${SLURM_ARRAY_TASK_ID}p\" " + shell_quote(files.tasks_file.string()) + ")\n"
             "[ -n \"$chunks\" ] || { echo \"task ${SLURM_ARRAY_TASK_ID}: no such line in tasks.txt\" >&2; exit 1; }\n"
             "exec " + tool + " bake -q " + input + quality + " --chunks \"$chunks\" -o " +
             shell_quote((options.folder / "parts").string()) + " --report " +
             shell_quote(logs) + "/bake_\"${SLURM_ARRAY_TASK_ID}\".json\n");
  write_text(files.merge_script,
             "#!/bin/bash\n"
             "# probeforge merge: lights every part and writes baked/ (chunks and manifest), or names\n"
             "# the chunks that are missing and writes nothing.\n"
             "#SBATCH --job-name=probeforge-merge\n"
             "#SBATCH --output=" + logs + "/merge.out\n" + partition +
             "set -euo pipefail\n"
             "exec " + tool + " merge -q " + input + quality + " " + shell_quote((options.folder / "parts").string()) +
             " -o " + shell_quote((options.folder / "baked").string()) + " --report " + shell_quote(logs + "/merge.json") +
             "\n");
  write_text(files.submit_script,
             "#!/bin/bash\n"
             "# Submits the chunk jobs and the merge that waits for all of them; prints both job ids.\n"
             "set -euo pipefail\n"
             "array=$(sbatch --parsable " + shell_quote(files.bake_script.string()) + ")\n"
             "array=${array%%;*}\n"
             "merge=$(sbatch --parsable --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes " +
             shell_quote(files.merge_script.string()) + ")\n"
             "echo \"bake array $array, merge ${merge%%;*}\"\n");
  std::filesystem::permissions(files.submit_script, std::filesystem::perms::owner_exec | std::filesystem::perms::group_exec,
                               std::filesystem::perm_options::add, ec);
  return files;
}

std::vector<FarmTaskStatus> slurm_farm_status(const std::filesystem::path& folder) {
  std::vector<std::byte> bytes;
  const std::filesystem::path tasks_file = folder / "farm" / "tasks.txt";
  if (formats::Status s = formats::read_file(tasks_file, bytes); !s)
    throw Error(tasks_file.string() + ": not a farm folder (probeforge farm slurm writes it): " + s.message);
  std::vector<FarmTaskStatus> out;
  std::istringstream lines(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  std::string line;
  while (std::getline(lines, line)) {
    FarmTaskStatus t;
    t.task = out.size() + 1;
    try {
      t.chunks = parse_chunk_list(line);
    } catch (const Error& e) {
      throw Error(tasks_file.string() + ": line " + std::to_string(t.task) + ": " + e.what());
    }
    for (const ChunkCoord& c : t.chunks) {
      std::string problem;
      if (!part_is_complete(folder / "parts", c, problem)) t.missing.push_back({c, problem});
    }
    std::vector<std::byte> log;
    if (formats::read_file(folder / "farm" / "logs" / ("bake_" + std::to_string(t.task) + ".out"), log)) {
      std::string text(reinterpret_cast<const char*>(log.data()), log.size());
      while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
      t.last_log_line = text.substr(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1);
    }
    out.push_back(std::move(t));
  }
  return out;
}

}  // namespace probeforge::bake
