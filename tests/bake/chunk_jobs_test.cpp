#include "probeforge/bake/chunk_jobs.h"

#include <gtest/gtest.h>

#include <utility>

#include "../support/baked_files.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/probe_lighting.h"

using namespace probeforge::bake;
using probeforge::testing::files_in;
using probeforge::testing::read_bytes;
using probeforge::testing::TempDir;

namespace {

// A box across the chunk border at x = 64, lit by a sky and a lamp on the border, with two
// bounces: bounce light and the lamp's light factors reach probes of both chunks.
BakeSettings border_scene(const TempDir& dir) {
  GltfDocument doc = probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4});
  add_light(doc, "lamp", "point", {1, 0.9f, 0.8f}, 30, {64, 3, 2.5}, {0, 0, 0, 1}, 20);
  write_glb(doc, dir / "scene.glb");
  BakeSettings s = default_settings(dir / "scene.glb");
  s.quality = Quality::draft;
  s.probes.min_spacing_m = 2;
  s.sky.kind = SkySettings::Kind::constant;
  s.sky.color = {0.2f, 0.3f, 0.5f};
  s.bounces = 2;
  return s;
}

BakeOptions to(const std::filesystem::path& out) {
  BakeOptions o;
  o.output_dir = out;
  return o;
}

void expect_same_files(const std::filesystem::path& a, const std::filesystem::path& b) {
  const auto names = files_in(a);
  ASSERT_EQ(names, files_in(b));
  for (const std::string& n : names) EXPECT_EQ(read_bytes(a / n), read_bytes(b / n)) << n;
}

}  // namespace

// The promise: chunks baked by different jobs merge into the local bake's bytes.
TEST(ChunkJobs, PartsFromSeparateJobsMergeIntoTheLocalBakeByteForByte) {
  TempDir dir;
  const BakeSettings s = border_scene(dir);
  run_bake(s, to(dir / "local"));
  ASSERT_EQ(files_in(dir / "local").size(), 4u);  // two chunks, chunk_inputs.json and the manifest

  EXPECT_EQ(bake_chunk_parts(s, {{0, 0, 0}}, to(dir / "job1")).chunks_written, 1u);
  EXPECT_EQ(bake_chunk_parts(s, {{1, 0, 0}}, to(dir / "job2")).chunks_written, 1u);
  EXPECT_EQ(files_in(dir / "job1"), (std::vector<std::string>{"part_0_0_0.json", "part_0_0_0.pfc"}));
  const BakeResult merged = merge_chunk_parts(s, {dir / "job1", dir / "job2"}, to(dir / "merged"));
  EXPECT_EQ(merged.chunks_written, 2u);
  expect_same_files(dir / "local", dir / "merged");

  // Why the merge lights all parts together: lit alone, chunk 0's probes miss the light
  // that bounces off the box in chunk 1, and its bytes differ from the local bake's.
  std::string problem;
  const Scene scene = import_scene_file(s.scene);  // no slivers fixed, nothing displaced here
  const std::uint64_t structure = plan_bake_jobs(s, {}).chunks[0].structure_hash;
  const ExpectedHash expected = [&](const ReachBox& reach) {
    return chunk_input_hash(structure, scene, scene.positions, reach, 0.0);
  };
  std::optional<probeforge::formats::ChunkData> part = read_part(dir / "job1", {0, 0, 0}, expected, problem);
  ASSERT_TRUE(part) << problem;
  std::vector<probeforge::formats::ChunkData> alone{*part};
  LightingStats stats;
  light_chunks(alone, collect_lights(scene, s), s.bounces, {}, stats);
  EXPECT_NE(probeforge::formats::encode_chunk(alone[0]), read_bytes(probeforge::testing::chunk_file(dir / "local", {0, 0, 0})));

  // One job with both chunks, listed in the other order, merged into its own folder: the
  // same chunks, and the parts stay beside them.
  bake_chunk_parts(s, {{1, 0, 0}, {0, 0, 0}}, to(dir / "both"));
  merge_chunk_parts(s, {dir / "both"}, to(dir / "both"));
  for (const std::string& n : files_in(dir / "local")) EXPECT_EQ(read_bytes(dir / "local" / n), read_bytes(dir / "both" / n)) << n;
  EXPECT_EQ(files_in(dir / "both").size(), 4u + 4u);
}

TEST(ChunkJobs, MergeNamesEveryChunkThatIsNotReadyAndWritesNothing) {
  TempDir dir;
  const BakeSettings s = border_scene(dir);
  bake_chunk_parts(s, {{0, 0, 0}}, to(dir / "job1"));
  auto merge_error = [&](const std::vector<std::filesystem::path>& dirs) -> std::string {
    try {
      merge_chunk_parts(s, dirs, to(dir / "out"));
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  std::string e = merge_error({dir / "job1"});
  EXPECT_NE(e.find("1 of 2 chunks are not ready"), std::string::npos) << e;
  EXPECT_NE(e.find("chunk 1,0,0: missing"), std::string::npos) << e;
  EXPECT_EQ(e.find("chunk 0,0,0"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));

  // A part whose bytes changed after its record (a job killed mid-copy, a disk error).
  bake_chunk_parts(s, {{1, 0, 0}}, to(dir / "job2"));
  std::vector<std::byte> bytes = read_bytes(dir / "job2" / "part_1_0_0.pfc");
  bytes[bytes.size() / 2] ^= std::byte{1};
  probeforge::testing::write_text(dir / "job2" / "part_1_0_0.pfc", std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  e = merge_error({dir / "job1", dir / "job2"});
  EXPECT_NE(e.find("chunk 1,0,0: " + (dir / "job2").string()), std::string::npos) << e;
  EXPECT_NE(e.find("size or CRC differs"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));

  // A part baked from other settings does not count, even with intact bytes.
  BakeSettings other = s;
  other.bounces = 1;
  bake_chunk_parts(other, {{1, 0, 0}}, to(dir / "job3"));
  e = merge_error({dir / "job1", dir / "job3"});
  EXPECT_NE(e.find("input hash differs"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));

  // The first folder with a valid part wins: a good copy after the bad ones completes it.
  bake_chunk_parts(s, {{1, 0, 0}}, to(dir / "job4"));
  EXPECT_EQ(merge_chunk_parts(s, {dir / "job1", dir / "job2", dir / "job3", dir / "job4"}, to(dir / "out")).chunks_written, 2u);
}

TEST(ChunkJobs, ARebakeSkipsPartsFromTheSameInputsAndRedoesTheOthers) {
  TempDir dir;
  const BakeSettings s = border_scene(dir);
  bake_chunk_parts(s, {{0, 0, 0}, {1, 0, 0}}, to(dir / "job"));
  const std::vector<std::byte> before = read_bytes(dir / "job" / "part_1_0_0.pfc");
  // Touching nothing rebakes nothing: no capture runs at all.
  const BakeResult again = bake_chunk_parts(s, {{0, 0, 0}, {1, 0, 0}}, to(dir / "job"));
  EXPECT_EQ(again.chunks_written, 0u);
  EXPECT_EQ(again.report["skipped_parts"], (nlohmann::json{{0, 0, 0}, {1, 0, 0}}));
  for (const auto& pass : again.report["passes"]) EXPECT_NE(pass["name"], "capture");
  // A part that lost its record, or changed, is baked again; the intact one is skipped.
  std::filesystem::remove(dir / "job" / "part_0_0_0.json");
  const BakeResult repaired = bake_chunk_parts(s, {{0, 0, 0}, {1, 0, 0}}, to(dir / "job"));
  EXPECT_EQ(repaired.chunks_written, 1u);
  EXPECT_EQ(repaired.report["skipped_parts"], (nlohmann::json{{1, 0, 0}}));
  EXPECT_EQ(read_bytes(dir / "job" / "part_1_0_0.pfc"), before);
  // Other settings: every part again.
  BakeSettings other = s;
  other.probes.backface_threshold = 0.3;
  EXPECT_EQ(bake_chunk_parts(other, {{0, 0, 0}, {1, 0, 0}}, to(dir / "job")).chunks_written, 2u);
  EXPECT_TRUE(merge_chunk_parts(other, {dir / "job"}, to(dir / "out")).chunks_written == 2u);
}

namespace {

// A closed corridor along x from 1 to 191 m (faces inward), cut into three rooms by closed
// partitions on the chunk borders x = 64 and x = 128, with a crate at `crate_x` in the last
// room and a lamp in the first. Kill volumes remove every probe outside the corridor, so
// each chunk's rays stay in its own room and the rooms beyond its borders.
BakeSettings corridor_scene(const TempDir& dir, float crate_x) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {1, 1, 1}, {191, 5, 7});
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3) std::swap(idx[t + 1], idx[t + 2]);  // inward
  const int grey = add_material(doc, "grey", {0.6f, 0.6f, 0.6f, 1});
  add_node(doc, "corridor", add_triangle_mesh(doc, "corridor", p, idx, grey));
  for (float x : {64.0f, 128.0f}) {  // through the walls, so no ray slips past a partition's edge
    std::vector<Vec3f> q;
    std::vector<std::uint32_t> qi;
    append_box(q, qi, {x - 0.1f, 0.9f, 0.9f}, {x + 0.1f, 5.1f, 7.1f});
    add_node(doc, "partition", add_triangle_mesh(doc, "partition", q, qi, grey));
  }
  std::vector<Vec3f> c;
  std::vector<std::uint32_t> ci;
  append_box(c, ci, {crate_x, 1, 3}, {crate_x + 1, 2, 4});
  add_node(doc, "crate", add_triangle_mesh(doc, "crate", c, ci, add_material(doc, "crate", {0.8f, 0.3f, 0.2f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 20, {30, 4, 4}, {0, 0, 0, 1}, 30);
  write_glb(doc, dir / "corridor.glb");
  BakeSettings s = default_settings(dir / "corridor.glb");
  s.quality = Quality::draft;
  s.probes.min_spacing_m = 2;  // at 4 m a stale capture of chunk 1 happens to match: the check would be weaker
  s.bounces = 1;
  const double big = 1000;
  for (int a = 0; a < 3; ++a) {
    const double lo[3] = {1, 1, 1}, hi[3] = {191, 5, 7};
    OrientedBox below, above;
    below.center = {0, 0, 0};
    below.half_extents_m = {big, big, big};
    above = below;
    below.center[std::size_t(a)] = lo[a] - big - 0.01;
    above.center[std::size_t(a)] = hi[a] + big + 0.01;
    s.kill_volumes.push_back(below);
    s.kill_volumes.push_back(above);
  }
  return s;
}

}  // namespace

// The incremental test: moving one object rebakes only the chunks whose rays can
// reach it, touching nothing rebakes nothing, and the merge of kept and new parts is the
// local bake of the edited scene.
TEST(ChunkJobs, MovingOneObjectRebakesOnlyTheChunksItsRaysReach) {
  TempDir dir;
  const std::vector<ChunkCoord> all = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  BakeSettings s = corridor_scene(dir, 150);
  ASSERT_EQ(plan_bake_jobs(s, {}).chunks.size(), 3u);
  EXPECT_EQ(bake_chunk_parts(s, all, to(dir / "parts")).chunks_written, 3u);
  EXPECT_EQ(bake_chunk_parts(s, all, to(dir / "parts")).chunks_written, 0u);  // nothing touched

  // The crate moves within the last room: chunk 0 sees only rooms 0 and 1, chunks 1 and 2
  // see room 2.
  s = corridor_scene(dir, 160);
  BakeResult r = bake_chunk_parts(s, all, to(dir / "parts"));
  EXPECT_EQ(r.report["skipped_parts"], (nlohmann::json{{0, 0, 0}})) << r.report["skipped_parts"];
  EXPECT_EQ(r.chunks_written, 2u);
  merge_chunk_parts(s, {dir / "parts"}, to(dir / "merged"));
  run_bake(s, to(dir / "local"));
  expect_same_files(dir / "local", dir / "merged");

  // Into the first room: it leaves the last one and enters the first, every chunk sees that.
  s = corridor_scene(dir, 20);
  EXPECT_EQ(bake_chunk_parts(s, all, to(dir / "parts")).chunks_written, 3u);
  // Within the first room, by its lamp: chunk 0 sees it, and the probes of chunks 1 and 2
  // cast shadow rays to the lamp's photons, which the crate moves (the partitions stop
  // every one of those rays, but only the rays can tell: lamp_photons.h). So all three are
  // captured again, and the parts still merge to the local bake's bytes.
  s = corridor_scene(dir, 30);
  r = bake_chunk_parts(s, all, to(dir / "parts"));
  EXPECT_EQ(r.report["skipped_parts"], nlohmann::json::array()) << r.report["skipped_parts"];
  EXPECT_EQ(r.chunks_written, 3u);
  merge_chunk_parts(s, {dir / "parts"}, to(dir / "merged2"));
  run_bake(s, to(dir / "local2"));
  expect_same_files(dir / "local2", dir / "merged2");
}

// The same for a plain bake into the folder of the last one: chunk_inputs.json beside the
// manifest says what each chunk's capture depended on.
TEST(ChunkJobs, ABakeIntoItsOwnFolderCapturesOnlyTheChunksAnEditReaches) {
  TempDir dir;
  BakeSettings s = corridor_scene(dir, 150);
  BakeResult first = run_bake(s, to(dir / "out"));
  EXPECT_EQ(first.report["incremental"]["captured_chunks"], 3);
  const BakeResult again = run_bake(s, to(dir / "out"));  // touching nothing captures nothing
  EXPECT_EQ(again.report["incremental"]["captured_chunks"], 0);
  EXPECT_EQ(again.report["incremental"]["reused_chunks"].size(), 3u);
  for (const auto& pass : again.report["passes"]) EXPECT_NE(pass["name"], "capture");
  run_bake(s, to(dir / "fresh"));
  expect_same_files(dir / "fresh", dir / "out");

  s = corridor_scene(dir, 160);
  const BakeResult edited = run_bake(s, to(dir / "out"));
  EXPECT_EQ(edited.report["incremental"]["captured_chunks"], 2);
  EXPECT_EQ(edited.report["incremental"]["reused_chunks"], (nlohmann::json{{0, 0, 0}}));
  run_bake(s, to(dir / "fresh2"));
  expect_same_files(dir / "fresh2", dir / "out");
  // A damaged inputs file costs a full capture, never a wrong reuse.
  probeforge::testing::write_text(dir / "out" / kChunkInputsFileName, "{not json");
  EXPECT_EQ(run_bake(s, to(dir / "out")).report["incremental"]["captured_chunks"], 3);
  expect_same_files(dir / "fresh2", dir / "out");
}

TEST(ChunkJobs, AChunkOutsideThePlanIsAnErrorThatWritesNothing) {
  TempDir dir;
  const BakeSettings s = border_scene(dir);
  try {
    bake_chunk_parts(s, {{0, 0, 0}, {5, 0, 0}}, to(dir / "job"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("chunk 5,0,0 is not one of this bake's 2 chunks"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "job"));
}

TEST(ChunkJobs, ThePlanListsEveryChunkWithAHashOfItsInputs) {
  TempDir dir;
  const BakeSettings s = border_scene(dir);
  const ChunkJobPlan a = plan_bake_jobs(s, {});
  ASSERT_EQ(a.chunks.size(), 2u);
  EXPECT_EQ(a.chunks[0].coord, (ChunkCoord{0, 0, 0}));
  EXPECT_EQ(a.chunks[1].coord, (ChunkCoord{1, 0, 0}));
  const CaptureQuality q = capture_quality(s);
  // G-buffer and depth rays, and the lamp (its 20 m range reaches both chunks) at most
  // light_shadow_rays_per_texel a texel; none for it when it is shadowed by depth.
  BakeSettings by_depth = s;
  by_depth.local_light_shadows = BakeSettings::LocalShadows::depth;
  const ChunkJobPlan d = plan_bake_jobs(by_depth, {});
  for (std::size_t i = 0; i < a.chunks.size(); ++i) {
    const ChunkJob& j = a.chunks[i];
    EXPECT_GT(j.probes, 0u);
    const std::uint64_t capture = 16 * 16 * std::uint64_t(q.gbuffer_rays_per_texel) + 24 * 24 * std::uint64_t(q.depth_rays_per_texel);
    EXPECT_EQ(j.estimated_rays, j.probes * (capture + 16 * 16 * std::uint64_t(q.light_shadow_rays_per_texel)));
    EXPECT_EQ(d.chunks[i].estimated_rays, j.probes * capture);
  }
  EXPECT_NE(a.chunks[0].input_hash, a.chunks[1].input_hash);
  // The same inputs: the same hashes.
  const ChunkJobPlan again = plan_bake_jobs(s, {});
  EXPECT_EQ(again.bake_hash, a.bake_hash);
  EXPECT_EQ(again.chunks[0].input_hash, a.chunks[0].input_hash);
  // A setting, or the scene, changes every hash.
  BakeSettings brighter = s;
  brighter.sky.color[0] = 0.25f;
  const ChunkJobPlan b = plan_bake_jobs(brighter, {});
  EXPECT_NE(b.chunks[0].input_hash, a.chunks[0].input_hash);
  EXPECT_NE(b.chunks[1].input_hash, a.chunks[1].input_hash);
  GltfDocument moved = probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4.5f});
  add_light(moved, "lamp", "point", {1, 0.9f, 0.8f}, 30, {64, 3, 2.5}, {0, 0, 0, 1}, 20);
  write_glb(moved, dir / "scene.glb");
  EXPECT_NE(plan_bake_jobs(s, {}).chunks[0].input_hash, a.chunks[0].input_hash);
  // The JSON a farm script reads.
  const nlohmann::json j = chunk_job_plan_to_json(a, "level.json");
  EXPECT_EQ(j["chunks"].size(), 2u);
  EXPECT_EQ(j["chunks"][1]["coord"], (nlohmann::json{1, 0, 0}));
  EXPECT_EQ(j["chunks"][0]["input_hash"].get<std::string>().size(), 16u);
}

TEST(ChunkJobs, ChunkListsParseOrNameTheBadItem) {
  EXPECT_EQ(parse_chunk_list("0,0,0 1,-2,3;4,5,6"), (std::vector<ChunkCoord>{{0, 0, 0}, {1, -2, 3}, {4, 5, 6}}));
  EXPECT_EQ(parse_chunk_list("  7,8,9  "), (std::vector<ChunkCoord>{{7, 8, 9}}));
  for (const char* bad : {"1,2", "a,b,c", "1,2,3,4", "1,2,3x", "0,0,0 0,0,0", "", " ; ", "1,2,99999999999"}) {
    try {
      parse_chunk_list(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("chunk list"), std::string::npos) << e.what();
    }
  }
}
