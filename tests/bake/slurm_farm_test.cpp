#include "probeforge/bake/slurm_farm.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "../support/temp_dir.h"

using namespace probeforge::bake;
using probeforge::testing::read_text;
using probeforge::testing::TempDir;

namespace {

ChunkJobPlan plan_with_costs(const std::vector<std::uint64_t>& rays) {
  ChunkJobPlan plan;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    ChunkJob j;
    j.coord = {std::int32_t(i), 0, -1};
    j.estimated_rays = rays[i];
    plan.chunks.push_back(j);
  }
  return plan;
}

}  // namespace

TEST(SlurmFarm, GroupsHoldEveryChunkOnceWithinTheLongestFirstBound) {
  const std::vector<std::uint64_t> rays = {900, 10, 10, 500, 480, 30, 0, 70, 260, 260, 5, 120};
  const ChunkJobPlan plan = plan_with_costs(rays);
  for (std::size_t tasks : {1u, 2u, 3u, 5u, 12u, 40u}) {
    const auto groups = balance_chunk_jobs(plan, tasks);
    ASSERT_EQ(groups.size(), std::min<std::size_t>(tasks, rays.size()));
    std::map<ChunkCoord, int> seen;
    std::uint64_t total = 0, largest = 0;
    for (std::uint64_t r : rays) total += std::max<std::uint64_t>(r, 1), largest = std::max(largest, r);
    for (const auto& g : groups) {
      EXPECT_FALSE(g.empty());
      std::uint64_t load = 0;
      for (const ChunkCoord& c : g) {
        seen[c] += 1;
        load += std::max<std::uint64_t>(rays[std::size_t(c[0])], 1);
      }
      EXPECT_LE(load, total / groups.size() + largest) << tasks << " tasks";
      EXPECT_TRUE(std::is_sorted(g.begin(), g.end(), [](const ChunkCoord& a, const ChunkCoord& b) { return a[0] < b[0]; }));
    }
    EXPECT_EQ(seen.size(), rays.size());
    for (const auto& [c, n] : seen) EXPECT_EQ(n, 1);
  }
  // Two tasks: the costliest chunk opens the first group (1325 against 1321 rays here).
  const auto two = balance_chunk_jobs(plan, 2);
  EXPECT_EQ(two[0].front(), (ChunkCoord{0, 0, -1}));
  EXPECT_EQ(balance_chunk_jobs(plan, 5), balance_chunk_jobs(plan, 5));  // deterministic
}

TEST(SlurmFarm, ScriptsRunTheTasksAndAMergeThatWaitsForAllOfThem) {
  TempDir dir;
  SlurmFarmOptions o;
  o.probeforge = "/opt/pf/bin/probeforge";
  o.input = dir / "level's settings.json";  // a quote in a path survives the shell
  o.folder = dir / "farm run";
  o.partition = "bake";
  o.quality = "high";
  o.tasks = 3;
  const SlurmFarmFiles f = write_slurm_farm(plan_with_costs({5, 4, 3, 2, 1}), o);
  EXPECT_EQ(f.tasks, 3u);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "farm run" / "farm" / "logs"));
  const std::string tasks = read_text(f.tasks_file);
  EXPECT_EQ(std::count(tasks.begin(), tasks.end(), '\n'), 3);
  EXPECT_NE(tasks.find("0,0,-1"), std::string::npos);
  const std::string bake = read_text(f.bake_script);
  EXPECT_NE(bake.find("#SBATCH --array=1-3\n"), std::string::npos) << bake;
  EXPECT_NE(bake.find("#SBATCH --partition=bake\n"), std::string::npos) << bake;
  EXPECT_NE(bake.find("${SLURM_ARRAY_TASK_ID}p"), std::string::npos) << bake;
  EXPECT_NE(bake.find("no such line in tasks.txt"), std::string::npos) << bake;  // an empty list is no whole bake
  EXPECT_NE(bake.find("'/opt/pf/bin/probeforge' bake -q " + shell_quote(o.input.string()) + " --quality 'high' --chunks \"$chunks\" -o " +
                      shell_quote((o.folder / "parts").string())),
            std::string::npos)
      << bake;
  const std::string merge = read_text(f.merge_script);
  EXPECT_NE(merge.find(" merge -q "), std::string::npos) << merge;
  EXPECT_NE(merge.find(shell_quote((o.folder / "baked").string())), std::string::npos) << merge;
  const std::string submit = read_text(f.submit_script);
  EXPECT_NE(submit.find("--dependency=afterok:\"$array\" --kill-on-invalid-dep=yes"), std::string::npos) << submit;
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
}
