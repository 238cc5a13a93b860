// A bake on a Slurm cluster: chunk jobs grouped into array tasks of about equal cost, the
// sbatch scripts that run them, and the merge job that waits for them.
//
// The array's tasks all write parts into one folder (each part a file of its own, written
// atomically); the merge job depends on the array with afterok, and --kill-on-invalid-dep
// cancels it when a task fails instead of leaving it pending. Resubmitting the array, or
// one task, redoes only the chunks whose parts are missing (bake --chunks skips the rest).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "probeforge/bake/chunk_jobs.h"

namespace probeforge::bake {

// Chunks into `tasks` groups (fewer when there are fewer chunks) by estimated rays: longest
// first onto the least loaded group, ties to the lower index, so the grouping is the same
// on every machine. Each group lists its chunks in plan order. A group's load is at most
// the mean load plus the largest chunk's.
std::vector<std::vector<ChunkCoord>> balance_chunk_jobs(const ChunkJobPlan& plan, std::size_t tasks);

struct SlurmFarmOptions {
  std::filesystem::path probeforge;  // the tool the tasks run, absolute
  std::filesystem::path input;       // scene or settings, absolute
  std::filesystem::path folder;      // absolute: folder/parts, folder/baked, folder/farm
  std::string quality;               // passed on when not empty
  std::string partition;             // #SBATCH --partition when not empty
  std::size_t tasks = 8;
};

struct SlurmFarmFiles {
  std::size_t tasks = 0;  // array tasks written (<= options.tasks)
  std::filesystem::path tasks_file, bake_script, merge_script, submit_script;
};

// Writes folder/farm/{tasks.txt, bake_array.sbatch, merge.sbatch, submit.sh} (each
// atomically) and creates folder/farm/logs. Throws bake::Error.
SlurmFarmFiles write_slurm_farm(const ChunkJobPlan& plan, const SlurmFarmOptions& options);

// What a farm folder's tasks have done: per array task (1-based, as Slurm numbers them) its
// chunks, those whose parts are not complete yet with why, and the last line of its log.
struct FarmTaskStatus {
  std::size_t task = 0;
  std::vector<ChunkCoord> chunks;
  std::vector<std::pair<ChunkCoord, std::string>> missing;
  std::string last_log_line;  // of farm/logs/bake_K.out, when there is one
};

// Reads folder/farm/tasks.txt and checks folder/parts. Throws bake::Error when the folder
// has no farm.
std::vector<FarmTaskStatus> slurm_farm_status(const std::filesystem::path& folder);

// A path or word quoted for bash: single quotes, with each ' written as '\''.
std::string shell_quote(const std::string& text);

}  // namespace probeforge::bake
