// The bake's threading under ThreadSanitizer (tests/tsan/CMakeLists.txt): the example scene
// (sun, sky, a point light, two bounces, water) baked on two threads, where octree marking,
// G-buffer capture and every bounce run in parallel, must raise no report and give the same
// bytes as a bake on one thread. libbake is built here with PROBEFORGE_BAKE_STD_THREADS, so
// its parallel loops run on std::threads that TSan sees (src/parallel_for.h says why).
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "probeforge/bake/bake.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/validate.h"
#include "support/temp_dir.h"

namespace bake = probeforge::bake;
using probeforge::testing::TempDir;

namespace {

std::filesystem::path g_settings;

// Every file of the baked folder, by name, with its bytes.
std::vector<std::pair<std::string, std::vector<std::byte>>> bake_on(std::size_t threads, const TempDir& dir) {
  const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  std::vector<std::string> warnings;
  bake::BakeSettings settings = bake::load_settings_file(g_settings, warnings);
  settings.quality = bake::Quality::draft;  // the threading is the same at every quality
  bake::run_bake(settings, bake::BakeOptions{dir / "out", {}, {}});
  probeforge::formats::ValidationReport report;
  probeforge::formats::validate_folder(dir / "out", report);
  EXPECT_TRUE(report.ok());
  std::vector<std::pair<std::string, std::vector<std::byte>>> files;
  for (const std::string& name : probeforge::testing::files_in(dir / "out"))
    files.emplace_back(name, probeforge::testing::read_bytes(dir / "out" / name));
  return files;
}

}  // namespace

TEST(BakeThreads, TwoThreadsRaceNowhereAndBakeTheBytesOfOne) {
  TempDir one, two;
  const auto on_two = bake_on(2, two);
  const auto on_one = bake_on(1, one);
  ASSERT_FALSE(on_two.empty());
  ASSERT_EQ(on_two.size(), on_one.size());
  for (std::size_t i = 0; i < on_two.size(); ++i) {
    EXPECT_EQ(on_two[i].first, on_one[i].first);
    EXPECT_TRUE(on_two[i].second == on_one[i].second) << on_two[i].first << " differs";
  }
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SETTINGS.json (examples/room.json)\n", argv[0]);
    return 2;
  }
  g_settings = argv[1];
  return RUN_ALL_TESTS();
}
