#include "probeforge/bake/bake.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "../support/baked_files.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/formats/validate.h"

using namespace probeforge::bake;
using probeforge::testing::files_in;
using probeforge::testing::read_bytes;
using probeforge::testing::TempDir;

namespace {

BakeResult bake_to(const std::filesystem::path& scene, const std::filesystem::path& out) {
  BakeOptions options;
  options.output_dir = out;
  return run_bake(default_settings(scene), options);
}

std::vector<std::string> files_without_hash(const std::filesystem::path& folder) {
  std::vector<std::string> names;
  for (const std::string& n : files_in(folder)) names.push_back(probeforge::testing::without_content_hash(n));
  return names;
}

}  // namespace

TEST(Bake, WritesAChunkPerOverlappedChunkAndAManifestThatValidate) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  const BakeResult r = bake_to(dir / "scene.glb", dir / "out");
  EXPECT_EQ(r.chunks_written, 2u);  // x from 60 to 70 crosses the border at 64
  EXPECT_EQ(files_without_hash(dir / "out"),
            (std::vector<std::string>{"chunk_0_0_0.pfc", "chunk_1_0_0.pfc", "chunk_inputs.json", "manifest.pfm"}));
  probeforge::formats::ValidationReport v;
  probeforge::formats::validate_folder(dir / "out", v);
  EXPECT_TRUE(v.ok()) << v.problems.front().message;
  EXPECT_EQ(v.chunks_checked, 2u);
  EXPECT_EQ(r.report["scene"]["triangles"], 12);
  EXPECT_EQ(r.report["output"]["chunks"], 2);
  EXPECT_GT(r.report["resources"]["peak_resident_bytes"].get<std::uint64_t>(), 1u << 20);  // at least 1 MiB
  ASSERT_TRUE(r.report["passes"].is_array());
  EXPECT_EQ(r.report["passes"][0]["name"], "import");
  EXPECT_TRUE(r.report["passes"][0]["wall_seconds"].is_number());
  EXPECT_FALSE(r.report["plan"]["sun"]["enabled"].get<bool>());
}

TEST(Bake, SameInputGivesByteIdenticalFiles) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene({-5, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  bake_to(dir / "scene.glb", dir / "a");
  bake_to(dir / "scene.glb", dir / "b");
  const auto names = files_in(dir / "a");
  ASSERT_EQ(names, files_in(dir / "b"));
  for (const std::string& n : names) EXPECT_EQ(read_bytes(dir / "a" / n), read_bytes(dir / "b" / n)) << n;
}

TEST(Bake, BadInputWritesNothing) {
  TempDir dir;
  auto doc = probeforge::testing::box_scene();
  doc.json["meshes"][0]["primitives"][0]["indices"] = 42;
  write_glb(doc, dir / "bad.glb");
  EXPECT_THROW(bake_to(dir / "bad.glb", dir / "out"), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  BakeSettings s = default_settings(dir / "bad.glb");
  EXPECT_THROW(run_bake(s, BakeOptions{dir / "out", {}, {}}), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

TEST(Bake, AbsurdBoundsFailBeforeWriting) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  s.bounds = std::array<Vec3d, 2>{Vec3d{-1e6, -1e6, -1e6}, Vec3d{1e6, 1e6, 1e6}};
  try {
    run_bake(s, BakeOptions{dir / "out", {}, {}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("settings: bounds: bounds span more than"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// A bake that would not fit in memory fails after placement, before a single probe is
// captured, with the estimate and what to change; nothing is written.
TEST(Bake, ABakeThatWouldNotFitFailsBeforeCapture) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  s.probes.min_spacing_m = 0.5;
  BakeResult fits = run_bake(s, BakeOptions{dir / "fits", {}, {}});
  const std::uint64_t estimate = fits.report["resources"]["estimated_peak_bytes"];
  EXPECT_GT(estimate, 32u << 20);  // the process alone, plus probes and cell LUTs

  s.max_memory_gib = double(estimate - 1) / double(1ull << 30);
  std::vector<std::string> passes;
  BakeOptions options{dir / "out", [&](const BakeProgress& p) { passes.push_back(p.pass); }, {}};
  try {
    run_bake(s, options);
    FAIL() << "a bake over its memory limit ran";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("the bake would need about"), std::string::npos) << what;
    EXPECT_NE(what.find("more than max_memory_gib"), std::string::npos) << what;
    EXPECT_NE(what.find("probes.min_spacing"), std::string::npos) << what;
  }
  EXPECT_EQ(std::count(passes.begin(), passes.end(), "capture"), 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));

  s.max_memory_gib = double(estimate) / double(1ull << 30);  // exactly the estimate fits
  EXPECT_NO_THROW(run_bake(s, BakeOptions{dir / "out", {}, {}}));
}

// Finer probes cost more memory: the estimate follows the probe count and the cell LUTs.
TEST(Bake, MemoryEstimateGrowsWithProbesAndCellLuts) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  std::uint64_t previous = 0;
  for (double spacing : {4.0, 1.0, 0.5}) {
    s.probes.min_spacing_m = spacing;
    const BakeResult r = run_bake(s, BakeOptions{dir / "out", {}, {}});
    const std::uint64_t estimate = r.report["resources"]["estimated_peak_bytes"];
    EXPECT_GT(estimate, previous) << spacing;
    previous = estimate;
  }
}

// Irradiance maps cost 1.5 KiB a probe in the chunks and 3 KiB a probe of floats while
// lighting: the estimate counts them when the bake will write them (a lit scene that asks).
TEST(Bake, MemoryEstimateCountsIrradianceMaps) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  s.sky.kind = SkySettings::Kind::constant;
  s.sky.color = {0.5, 0.5, 0.5};
  const BakeResult plain = run_bake(s, BakeOptions{dir / "plain", {}, {}});
  s.irradiance_map = true;
  const BakeResult maps = run_bake(s, BakeOptions{dir / "maps", {}, {}});
  // The estimate counts the probes to capture: between those kept and those generated.
  const std::uint64_t kept = plain.report["probes"]["kept"], generated = plain.report["probes"]["generated"];
  ASSERT_GT(kept, 0u);
  const std::uint64_t a = plain.report["resources"]["estimated_peak_bytes"];
  const std::uint64_t b = maps.report["resources"]["estimated_peak_bytes"];
  ASSERT_GT(b, a);
  // Whichever peak is larger: at least the stored maps, at most stored twice plus floats.
  EXPECT_GE(b - a, kept * 1536) << a << " -> " << b;
  EXPECT_LE(b - a, generated * (2 * 1536 + 3072)) << a << " -> " << b;
}

// slivers.fix: the bake measures slivers always and, when asked, fixes them before anything
// else sees the scene; the report has the counts before and after.
TEST(Bake, SliversAreMeasuredAlwaysAndFixedWhenSettingsSaySo) {
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  for (int z = 0; z < 8; ++z)
    for (int x = 0; x < 8; ++x) p.push_back({z == 3 && x == 3 ? 3.999f : float(x), 0.0f, float(z)});
  for (std::uint32_t z = 0; z < 7; ++z)
    for (std::uint32_t x = 0; x < 7; ++x) {
      const std::uint32_t a = z * 8 + x, b = a + 1, c = a + 8, d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});
    }
  append_box(p, idx, {0, 2, 0}, {1, 3, 1});
  add_node(doc, "floor", add_triangle_mesh(doc, "floor", p, idx));
  write_glb(doc, dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  s.quality = Quality::draft;
  const BakeResult plain = run_bake(s, BakeOptions{dir / "a", {}, {}});
  const nlohmann::json& before = plain.report["slivers"]["before"];
  EXPECT_GT(before["needles"].get<int>() + before["caps"].get<int>(), 0);
  EXPECT_FALSE(plain.report["slivers"]["fixed"].get<bool>());
  EXPECT_FALSE(plain.report["slivers"].contains("after"));

  s.slivers_fix = true;
  const BakeResult fixed = run_bake(s, BakeOptions{dir / "b", {}, {}});
  const nlohmann::json& after = fixed.report["slivers"]["after"];
  EXPECT_EQ(fixed.report["slivers"]["before"], before);
  EXPECT_EQ(after["needles"].get<int>() + after["caps"].get<int>() + after["degenerate"].get<int>(), 0);
  EXPECT_GE(fixed.report["slivers"]["collapses"].get<int>(), 1);
  EXPECT_LT(fixed.report["scene"]["triangles"].get<int>(), plain.report["scene"]["triangles"].get<int>());
  probeforge::formats::ValidationReport v;
  probeforge::formats::validate_folder(dir / "b", v);
  EXPECT_TRUE(v.ok());
}

TEST(Bake, RebakeRemovesChunksTheNewManifestDoesNotName) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4}), dir / "wide.glb");
  write_glb(probeforge::testing::box_scene({1, 1, 1}, {3, 2, 4}), dir / "small.glb");
  bake_to(dir / "wide.glb", dir / "out");
  bake_to(dir / "small.glb", dir / "out");
  EXPECT_EQ(files_without_hash(dir / "out"),
            (std::vector<std::string>{"chunk_0_0_0.pfc", "chunk_inputs.json", "manifest.pfm"}));
}

TEST(Bake, ProgressIsReported) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  std::vector<std::string> passes;
  BakeOptions options{dir / "out", [&](const BakeProgress& p) { passes.push_back(p.pass); }, {}};
  run_bake(default_settings(dir / "scene.glb"), options);
  ASSERT_GE(passes.size(), 3u);
  EXPECT_EQ(passes.front(), "import");
  EXPECT_EQ(passes.back(), "write");
}
