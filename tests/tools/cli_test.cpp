// Golden-behaviour tests of the real probeforge binary: exit codes, messages, JSON output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <functional>
#include <fstream>
#include <map>
#include <cstdio>
#include <sstream>
#include <nlohmann/json.hpp>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <cmath>
#include <cstring>

#include "../formats/format_test_util.h"
#include "../support/baked_files.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/gltf_import.h"
#include "probeforge/runtime/baked_folder.h"

using probeforge::testing::TempDir;

namespace {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr, interleaved
};

CliRun probeforge_cli(const std::string& args, bool merge_stderr = true) {
  // Under a timeout: a hang fails the test (exit 124) instead of stalling the run.
  const std::string cmd =
      "timeout 600 " + std::string(PROBEFORGE_EXE) + " " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null");
  CliRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace

TEST(Cli, HelpAndVersion) {
  CliRun r = probeforge_cli("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("bake"), std::string::npos);
  EXPECT_NE(r.out.find("Exit codes"), std::string::npos);
  for (const char* sub : {"bake", "validate", "inspect"}) {
    r = probeforge_cli(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
  r = probeforge_cli("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("probeforge 0."), std::string::npos);
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(probeforge_cli("").exit_code, 2);
  EXPECT_EQ(probeforge_cli("frobnicate").exit_code, 2);
  EXPECT_EQ(probeforge_cli("bake").exit_code, 2);
  EXPECT_EQ(probeforge_cli("bake x.glb").exit_code, 2);  // no -o
  EXPECT_EQ(probeforge_cli("bake x.glb -o out --quality ultra").exit_code, 2);
  EXPECT_EQ(probeforge_cli("--threads -3 validate x").exit_code, 2);
}

TEST(Cli, BakeValidateInspect) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  const std::string out = (dir / "out").string();
  CliRun r = probeforge_cli("bake " + (dir / "scene.glb").string() + " -o " + out + " --report " +
                         (dir / "report.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 2 chunks"), std::string::npos) << r.out;
  std::ifstream report(dir / "report.json");
  const nlohmann::json j = nlohmann::json::parse(report);
  EXPECT_EQ(j["scene"]["triangles"], 12);

  r = probeforge_cli("validate " + out);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("ok: "), std::string::npos);
  r = probeforge_cli("validate --json " + out, false);
  EXPECT_EQ(r.exit_code, 0);
  const nlohmann::json v = nlohmann::json::parse(r.out);
  EXPECT_TRUE(v["ok"].get<bool>());
  EXPECT_EQ(v["chunks_checked"], 2);

  r = probeforge_cli("--json inspect " + probeforge::testing::chunk_file(out, {1, 0, 0}).string(), false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json ins = nlohmann::json::parse(r.out);
  EXPECT_EQ(ins["kind"], "chunk");
  EXPECT_EQ(ins["chunk_coord"][0], 1);
  EXPECT_EQ(ins["sections"].size(), 8u);
  r = probeforge_cli("inspect " + out);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("2 chunks"), std::string::npos) << r.out;

  r = probeforge_cli("bake --json --quiet " + (dir / "scene.glb").string() + " -o " + out, false);
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(r.out)["output"]["chunks"], 2);

  // Asking for irradiance maps the bake did not make: a warning, and the SH's values.
  probeforge::testing::write_text(dir / "points.csv", "65,1.5,2,0,1,0\n");
  const CliRun sh = probeforge_cli("sample " + out + " --points " + (dir / "points.csv").string(), false);
  r = probeforge_cli("sample " + out + " --irradiance-map --points " + (dir / "points.csv").string());
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("has no irradiance maps"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(sh.out), std::string::npos) << r.out;
}

// A bake with "sh_band4": the section is written (validate and inspect know it), sample reads
// it by default, and --no-sh-band4 reads the SH alone.
TEST(Cli, SampleReadsBandFourWhereTheBakeWroteIt) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({-1, 0, -1}, {1, 1, 1}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "level.json", R"({"scene": "scene.glb", "sky": {"color": [0.3, 0.5, 1.0]},
      "sun": {"direction": [0.3, 1.0, 0.4], "illuminance": 3.0}, "sh_band4": true})");
  const std::string out = (dir / "out").string();
  CliRun r = probeforge_cli("bake -q " + (dir / "level.json").string() + " -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = probeforge_cli("validate " + out);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  r = probeforge_cli("--json inspect " + probeforge::testing::chunk_file(out, {0, 0, 0}).string(), false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("PROBE_SH_BAND4"), std::string::npos) << r.out;
  probeforge::testing::write_text(dir / "points.csv", "1.6,0.5,0.2,-1,0,0\n0.3,1.6,-1.5,0,0,1\n-1.7,0.4,0.1,0,1,0\n");
  const CliRun with = probeforge_cli("sample " + out + " --points " + (dir / "points.csv").string(), false);
  const CliRun without = probeforge_cli("sample " + out + " --no-sh-band4 --points " + (dir / "points.csv").string(), false);
  ASSERT_EQ(with.exit_code, 0) << with.out;
  ASSERT_EQ(without.exit_code, 0) << without.out;
  EXPECT_EQ(std::count(with.out.begin(), with.out.end(), '\n'), 3) << with.out;
  EXPECT_NE(with.out, without.out);
}

TEST(Cli, CorruptChunkFailsValidationNamingTheFile) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  const std::string out = (dir / "out").string();
  ASSERT_EQ(probeforge_cli("bake -q " + (dir / "scene.glb").string() + " -o " + out).exit_code, 0);
  const std::filesystem::path chunk = probeforge::testing::chunk_file(dir / "out", {0, 0, 0});
  const std::string chunk_name = chunk.filename().string();
  std::vector<std::byte> bytes = probeforge::testing::read_bytes(chunk);
  bytes[100] ^= std::byte{1};
  {
    std::ofstream f(chunk, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  CliRun r = probeforge_cli("validate " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find(chunk_name), std::string::npos) << r.out;
  r = probeforge_cli("validate " + chunk.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("checksum"), std::string::npos) << r.out;
  r = probeforge_cli("inspect " + chunk.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("error: "), std::string::npos) << r.out;
}

// Every kind of chunk corruption the reader names, through the real binary: `validate` on
// the file exits 1 and its --json names the file, the section and what is wrong; `validate`
// on the folder exits 1; `sample` (the runtime's load path) exits 1 instead of crashing.
TEST(Cli, EveryChunkCorruptionIsNamedByValidateAndRefusedBySample) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  ASSERT_EQ(probeforge_cli("bake -q " + (dir / "scene.glb").string() + " -o " + (dir / "clean").string()).exit_code, 0);
  const std::string chunk_name = probeforge::testing::chunk_file(dir / "clean", {0, 0, 0}).filename().string();
  const std::vector<std::byte> clean = probeforge::testing::read_bytes(dir / "clean" / chunk_name);
  ASSERT_GT(clean.size(), 256u);
  probeforge::testing::write_text(dir / "points.csv", "1,1,1,0,1,0\n");

  using probeforge::testing::poke;
  using probeforge::testing::reseal;
  using probeforge::testing::table_field;
  auto field64 = [&](std::size_t at) {
    std::uint64_t v;
    std::memcpy(&v, clean.data() + at, 8);
    return v;
  };
  std::uint32_t second_id;
  std::memcpy(&second_id, clean.data() + table_field(1, 0), 4);
  const std::string second = probeforge::formats::chunk_section_name(second_id);
  using Bytes = std::vector<std::byte>;
  struct Case {
    std::string name;
    std::function<void(Bytes&)> corrupt;
    std::string section, fragment;
  };
  const std::vector<Case> cases = {
      {"empty file", [](Bytes& b) { b.clear(); }, "header", "header alone is 64"},
      {"truncated header", [](Bytes& b) { b.resize(63); }, "header", "header alone is 64"},
      {"truncated table", [](Bytes& b) { b.resize(80); }, "header", "file"},
      {"truncated by one byte", [](Bytes& b) { b.pop_back(); }, "header", "file"},
      {"header bit flip", [](Bytes& b) { b[20] ^= std::byte{4}; }, "header", "checksum mismatch"},
      {"table bit flip", [](Bytes& b) { b[table_field(0, 16)] ^= std::byte{1}; }, "section table", "checksum mismatch"},
      {"payload bit flip", [&](Bytes& b) { b[field64(table_field(1, 8))] ^= std::byte{0x80}; }, second, "checksum mismatch"},
      {"wrong magic", [](Bytes& b) { b[0] = std::byte{'X'}; }, "header", "bad magic"},
      {"newer version", [](Bytes& b) { poke<std::uint32_t>(b, 8, 2); reseal(b); }, "header", "version 2"},
      {"overlapping sections", [&](Bytes& b) { poke<std::uint64_t>(b, table_field(1, 8), field64(table_field(0, 8))); reseal(b); },
       second, "overlaps"},
      {"offset past the end", [&](Bytes& b) { poke<std::uint64_t>(b, table_field(1, 8), b.size() + 16); reseal(b); }, second, "past"},
      {"count that overflows", [](Bytes& b) { poke<std::uint64_t>(b, table_field(1, 16), std::uint64_t(1) << 61); reseal(b); }, second, ""},
      {"section count 2^31 - 1", [](Bytes& b) { poke<std::uint32_t>(b, 16, 0x7FFFFFFFu); reseal(b); }, "header", "section_count"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::filesystem::path folder = dir / "case";
    std::filesystem::remove_all(folder);
    std::filesystem::copy(dir / "clean", folder);
    Bytes bytes = clean;
    c.corrupt(bytes);
    {
      std::ofstream f(folder / chunk_name, std::ios::binary | std::ios::trunc);
      f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    }
    CliRun r = probeforge_cli("validate --json " + (folder / chunk_name).string(), false);
    ASSERT_EQ(r.exit_code, 1) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    ASSERT_FALSE(j["problems"].empty());
    const nlohmann::json& problem = j["problems"][0];
    EXPECT_EQ(problem["file"], (folder / chunk_name).string());
    EXPECT_EQ(problem["section"], c.section) << problem.dump();
    EXPECT_NE(problem["message"].get<std::string>().find(c.fragment), std::string::npos) << problem.dump();

    r = probeforge_cli("validate " + folder.string());
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.out.find(chunk_name + ": " + c.section + ": "), std::string::npos) << r.out;
    r = probeforge_cli("sample " + folder.string() + " --points " + (dir / "points.csv").string());
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.out.find("error: "), std::string::npos) << r.out;
  }
}

TEST(Cli, BenchRefusesToWriteItsResultsOverTheScene) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  const std::string settings = R"({"scene": "scene.glb"})";
  probeforge::testing::write_text(dir / "level.json", settings);
  const CliRun r = probeforge_cli("bench --suite bake --no-generated --default-only --scene " + (dir / "level.json").string() +
                                  " --out " + (dir / "level").string());
  // A build without the benchmarks (the sanitizer builds) says so and exits 2; either way
  // the settings file is left as it was.
  const bool has_benchmarks = r.out.find("this build has no benchmarks") == std::string::npos;
  if (has_benchmarks) {
    EXPECT_EQ(r.exit_code, 1) << r.out;
    EXPECT_NE(r.out.find("level.json: --out " + (dir / "level").string() + " would overwrite this file"), std::string::npos) << r.out;
  } else {
    EXPECT_EQ(r.exit_code, 2) << r.out;
  }
  std::ifstream in(dir / "level.json");
  const std::string after((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(after, settings);
  EXPECT_FALSE(std::filesystem::exists(dir / "level.csv"));
}

TEST(Cli, BakeBenchMeasuresTheProbesOwnErrorBesideTheFreeSpacePoints) {
  // A box on a ground slab under a sky and a sun: the probes, read at their own positions,
  // match the path-traced reference taken there (0.3% in the median, 4% at the 95th
  // percentile when written); a reference read for the wrong probes is 4% / 55% off.
  TempDir dir;
  auto doc = probeforge::testing::box_scene({-1, 0, -1}, {1, 2, 1});
  std::vector<probeforge::bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  probeforge::bake::append_box(p, idx, {-6, -0.3f, -6}, {6, 0, 6});
  probeforge::bake::add_node(doc, "ground", probeforge::bake::add_triangle_mesh(doc, "ground", p, idx, 0));
  probeforge::bake::write_glb(doc, dir / "scene.glb");
  probeforge::testing::write_text(dir / "level.json", R"({"scene": "scene.glb", "sky": {"color": [0.3, 0.5, 1.0]},
      "sun": {"direction": [0.3, 1.0, 0.4], "illuminance": 3.0}, "bounces": 1})");
  const CliRun r =
      probeforge_cli("--json bench --suite bake --no-generated --default-only --reference-paths 4096 --scene " +
                         (dir / "level.json").string() + " --out " + (dir / "table").string(),
                     false);
  // A build without the benchmarks (the sanitizer builds) says so on stderr and writes nothing.
  if (r.exit_code == 2 && r.out.empty()) {
    EXPECT_FALSE(std::filesystem::exists(dir / "table.json"));
    return;
  }
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json rows = nlohmann::json::parse(r.out);
  ASSERT_EQ(rows.size(), 1u);
  const nlohmann::json& row = rows[0];
  const int probes = row["probe_points"].get<int>();
  EXPECT_GE(probes, 10) << row.dump();
  EXPECT_EQ(probes % 2, 0) << "each probe position is read with normals +Y and +X";
  const double probe_median = row["probe_median_relative_error"].get<double>();
  const double probe_p95 = row["probe_p95_relative_error"].get<double>();
  EXPECT_GT(probe_median, 0.0);
  EXPECT_LE(probe_median, probe_p95);
  EXPECT_LT(probe_median, 0.02) << row.dump();
  EXPECT_LT(probe_p95, 0.06) << row.dump();
  const std::string csv = probeforge::testing::read_text(dir / "table.csv");
  EXPECT_NE(csv.find("probe_median_relative_error"), std::string::npos) << csv;
}

TEST(Cli, BakeBenchSpreadsItsPointsOverTheWholeScene) {
  // A 40 m corridor: six of its free-space grid points, taken as the first six in grid order,
  // would all lie in the first of the grid's nine slabs across it (z < -15.5 m); spread over
  // all of them, they reach along the corridor.
  TempDir dir;
  auto doc = probeforge::bake::make_gltf_document();
  std::vector<probeforge::bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  probeforge::bake::append_box(p, idx, {-2, -0.3f, -20}, {2, 0, 20});
  probeforge::bake::append_box(p, idx, {-2.3f, 0, -20}, {-2, 3, 20});
  probeforge::bake::append_box(p, idx, {2, 0, -20}, {2.3f, 3, 20});
  probeforge::bake::add_node(doc, "corridor", probeforge::bake::add_triangle_mesh(doc, "corridor", p, idx));
  probeforge::bake::write_glb(doc, dir / "corridor.glb");
  probeforge::testing::write_text(dir / "level.json", R"({"scene": "corridor.glb", "sky": {"color": [0.3, 0.5, 1.0]},
      "bounces": 1})");
  const CliRun r = probeforge_cli(
      "--json bench --suite bake --no-generated --default-only --reference-paths 16 --points 6 --scene " +
          (dir / "level.json").string() + " --out " + (dir / "table").string(),
      false);
  if (r.exit_code == 2 && r.out.empty()) {  // a build without the benchmarks
    EXPECT_FALSE(std::filesystem::exists(dir / "table.json"));
    return;
  }
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json rows = nlohmann::json::parse(r.out);
  ASSERT_EQ(rows.size(), 1u);
  const nlohmann::json& points = rows[0]["per_point"];
  ASSERT_EQ(points.size(), 12u) << "six positions, each with normals +Y and +X";
  EXPECT_LE(rows[0]["points"].get<int>(), 12);
  EXPECT_EQ(rows[0]["points_total"].get<int>(), 12);
  double z_min = 1e9, z_max = -1e9;
  for (const nlohmann::json& q : points) {
    const double z = q["position_m"][2].get<double>();
    z_min = std::min(z_min, z), z_max = std::max(z_max, z);
  }
  EXPECT_LT(z_min, -10.0) << rows[0].dump();
  EXPECT_GT(z_max, 10.0) << rows[0].dump();
}

TEST(Cli, BadInputsExitOneWithAMessageAndWriteNothing) {
  TempDir dir;
  auto doc = probeforge::testing::box_scene();
  doc.json["accessors"][1]["count"] = 400;
  probeforge::bake::write_glb(doc, dir / "bad.glb");
  probeforge::testing::write_text(dir / "bad.json", "{\"scene\": \"scene.glb\", \"probes\": {\"min_spacing\": -2}}");
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  probeforge::testing::write_text(dir / "type.json", R"({"scene": "scene.glb", "bounces": "two"})");
  probeforge::testing::write_text(dir / "sky.json", R"({"scene": "scene.glb", "sky": {"exr": "nowhere.exr"}})");
  probeforge::testing::write_text(dir / "tight.json", R"({"scene": "scene.glb", "max_memory_gib": 0.001})");
  probeforge::testing::write_text(dir / "huge.json", R"({"scene": "scene.glb", "bounds": {"min": [-2000, 0, -2000],
                                                        "max": [2000, 60, 2000]}, "probes": {"filler_spacing": 1}})");
  {
    auto flat = probeforge::bake::make_gltf_document();  // only a collinear triangle
    probeforge::bake::add_node(flat, "flat", probeforge::bake::add_triangle_mesh(flat, "flat", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {0, 1, 2}));
    probeforge::bake::write_glb(flat, dir / "degenerate.glb");
    auto empty = probeforge::bake::make_gltf_document();
    probeforge::bake::write_glb(empty, dir / "empty.glb");
    auto huge = probeforge::testing::box_scene();  // a transform that overflows
    huge.json["nodes"][0]["scale"] = {1e300, 1e300, 1e300};
    const int child = probeforge::bake::add_node(huge, "child", 0, {0, 0, 0}, 0);
    huge.json["nodes"][std::size_t(child)]["scale"] = {1e300, 1e300, 1e300};
    probeforge::bake::write_glb(huge, dir / "overflow.glb");
  }
  struct Case {
    std::string input, fragment;
  };
  const Case cases[] = {
      {(dir / "missing.glb").string(), "missing.glb: no such file"},
      {(dir / "bad.glb").string(), "bad.glb: mesh 0 primitive 0 indices: accessor 1"},
      {(dir / "bad.json").string(), "bad.json: probes.min_spacing: must be a number"},
      {(dir / "missing.json").string(), "missing.json: cannot open settings file"},
      {(dir / "type.json").string(), "type.json: bounces: must be an integer from 0 to 16, got \"two\""},
      {(dir / "sky.json").string(), "nowhere.exr: sky.exr: no such file"},
      {(dir / "huge.json").string(), "the probe octree would grow past 4194304 cells"},
      {(dir / "tight.json").string(), "the bake would need about"},
      {(dir / "degenerate.glb").string(), "degenerate.glb: all 1 triangles are degenerate"},
      {(dir / "empty.glb").string(), "empty.glb: the scene has no triangles to bake"},
      {(dir / "overflow.glb").string(), "overflow.glb: node 1: world transform overflows"},
  };
  for (const Case& c : cases) {
    const CliRun r = probeforge_cli("bake " + c.input + " -o " + (dir / "out").string());
    EXPECT_EQ(r.exit_code, 1) << c.input << ": " << r.out;
    EXPECT_NE(r.out.find("error: "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(c.fragment), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "out")) << c.input;
  }
  const CliRun r = probeforge_cli("validate " + (dir / "nothing").string());
  EXPECT_EQ(r.exit_code, 1);
}

TEST(Cli, ThreadCountDoesNotChangeOutput) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({-70, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "s.json", R"({"scene": "scene.glb", "probes": {"min_spacing": 4}, "quality": "draft"})");
  const std::string in = (dir / "s.json").string();
  ASSERT_EQ(probeforge_cli("--threads 1 bake -q " + in + " -o " + (dir / "a").string()).exit_code, 0);
  ASSERT_EQ(probeforge_cli("bake -q --threads 2 " + in + " -o " + (dir / "b").string()).exit_code, 0);
  const auto names = probeforge::testing::files_in(dir / "a");
  ASSERT_EQ(names, probeforge::testing::files_in(dir / "b"));
  ASSERT_EQ(names.size(), 6u);  // x from -70 to 70 spans chunks -2..1, plus chunk_inputs.json and the manifest
  for (const auto& n : names)
    EXPECT_EQ(probeforge::testing::read_bytes(dir / "a" / n), probeforge::testing::read_bytes(dir / "b" / n)) << n;
}

// The issue's determinism check on the example scene: --threads 1, --threads 2 and a second
// --threads 2 run give the same bytes in every file, and the same report once what measures
// time or memory (and the output folder's name) is taken out.
// A farm as a user drives it: plan, one job per chunk, merge; the merge refuses while a
// job's part is missing and names the chunk.
TEST(Cli, PlanChunkJobsAndMergeGiveTheLocalBake) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({60, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "s.json", R"({"scene": "scene.glb", "probes": {"min_spacing": 4}, "quality": "draft",
                                                     "sky": {"color": [0.3, 0.4, 0.5]}})");
  const std::string in = (dir / "s.json").string();
  CliRun plan = probeforge_cli("plan " + in + " -o " + (dir / "plan.json").string());
  ASSERT_EQ(plan.exit_code, 0) << plan.out;
  EXPECT_NE(plan.out.find("2 chunks"), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("1,0,0"), std::string::npos) << plan.out;
  const nlohmann::json j = nlohmann::json::parse(probeforge::testing::read_text(dir / "plan.json"));
  ASSERT_EQ(j["chunks"].size(), 2u);

  ASSERT_EQ(probeforge_cli("bake -q " + in + " -o " + (dir / "local").string()).exit_code, 0);
  CliRun job = probeforge_cli("bake " + in + " --chunks 0,0,0 -o " + (dir / "a").string());
  ASSERT_EQ(job.exit_code, 0) << job.out;
  EXPECT_NE(job.out.find("wrote 1 chunk parts"), std::string::npos) << job.out;
  CliRun early = probeforge_cli("merge " + in + " " + (dir / "a").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(early.exit_code, 1);
  EXPECT_NE(early.out.find("chunk 1,0,0: missing"), std::string::npos) << early.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  ASSERT_EQ(probeforge_cli("bake -q " + in + " --chunks \"1,0,0\" -o " + (dir / "b").string()).exit_code, 0);
  CliRun merged = probeforge_cli("merge " + in + " " + (dir / "a").string() + " " + (dir / "b").string() + " -o " +
                                 (dir / "out").string());
  ASSERT_EQ(merged.exit_code, 0) << merged.out;
  const auto names = probeforge::testing::files_in(dir / "local");
  ASSERT_EQ(names, probeforge::testing::files_in(dir / "out"));
  for (const auto& n : names)
    EXPECT_EQ(probeforge::testing::read_bytes(dir / "local" / n), probeforge::testing::read_bytes(dir / "out" / n)) << n;
  EXPECT_EQ(probeforge_cli("validate -q " + (dir / "out").string()).exit_code, 0);

  CliRun empty = probeforge_cli("bake " + in + " --chunks \"\" -o " + (dir / "c").string());
  EXPECT_EQ(empty.exit_code, 1);  // never a whole bake into a parts folder
  EXPECT_NE(empty.out.find("no chunk coordinates"), std::string::npos) << empty.out;
  CliRun bad = probeforge_cli("bake " + in + " --chunks 0,0 -o " + (dir / "c").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.out.find("'0,0' is not a chunk coordinate"), std::string::npos) << bad.out;
  CliRun outside = probeforge_cli("bake " + in + " --chunks 9,9,9 -o " + (dir / "c").string());
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_NE(outside.out.find("chunk 9,9,9 is not one of this bake's 2 chunks"), std::string::npos) << outside.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "c"));
}

// The Slurm scripts, run by bash the way Slurm runs them (one process per array task with
// SLURM_ARRAY_TASK_ID set, then the merge): the farm's bake is the local bake.
TEST(Cli, FarmSlurmScriptsBakeWhatALocalBakeDoes) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({-70, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "s.json", R"({"scene": "scene.glb", "probes": {"min_spacing": 4}, "quality": "draft",
                                                     "sky": {"color": [0.3, 0.4, 0.5]}})");
  const std::string in = (dir / "s.json").string();
  ASSERT_EQ(probeforge_cli("bake -q " + in + " -o " + (dir / "local").string()).exit_code, 0);
  CliRun farm = probeforge_cli("farm slurm " + in + " -o " + (dir / "farm").string() + " --tasks 3");
  ASSERT_EQ(farm.exit_code, 0) << farm.out;
  EXPECT_NE(farm.out.find("4 chunks in 3 array tasks"), std::string::npos) << farm.out;
  const std::string scripts = (dir / "farm" / "farm").string();
  CliRun before = probeforge_cli("farm status " + (dir / "farm").string());
  EXPECT_EQ(before.exit_code, 1);
  EXPECT_NE(before.out.find("resubmit: sbatch --array=1,2,3 "), std::string::npos) << before.out;
  for (int task = 1; task <= 3; ++task) {
    const std::string run = "SLURM_ARRAY_TASK_ID=" + std::to_string(task) + " bash " + scripts + "/bake_array.sbatch 2>&1";
    ASSERT_EQ(std::system(run.c_str()), 0) << run;
  }
  CliRun after = probeforge_cli("farm status " + (dir / "farm").string());
  EXPECT_EQ(after.exit_code, 0) << after.out;
  EXPECT_NE(after.out.find("task 3 ("), std::string::npos) << after.out;
  EXPECT_EQ(after.out.find("not done"), std::string::npos) << after.out;
  ASSERT_EQ(std::system(("bash " + scripts + "/merge.sbatch").c_str()), 0);
  const auto names = probeforge::testing::files_in(dir / "local");
  ASSERT_EQ(names, probeforge::testing::files_in(dir / "farm" / "baked"));
  for (const auto& n : names)
    EXPECT_EQ(probeforge::testing::read_bytes(dir / "local" / n), probeforge::testing::read_bytes(dir / "farm" / "baked" / n)) << n;
  EXPECT_TRUE(std::filesystem::exists(dir / "farm" / "farm" / "logs" / "bake_2.json"));
  // Without Slurm on this machine, --submit says so and exits 1 (the scripts are written).
  if (std::system("command -v sbatch > /dev/null 2>&1") != 0) {
    CliRun submit = probeforge_cli("farm slurm " + in + " -o " + (dir / "farm2").string() + " --submit");
    EXPECT_EQ(submit.exit_code, 1);
    EXPECT_NE(submit.out.find("sbatch is not on PATH"), std::string::npos) << submit.out;
  }
}

TEST(Cli, ExampleSceneBakesByteIdenticallyWhateverTheThreadCount) {
  TempDir dir;
  const std::string settings = std::string(PROBEFORGE_EXAMPLES_DIR) + "/room.json";
  const char* runs[] = {"--threads 1", "--threads 2", "--threads 2"};
  std::vector<nlohmann::json> reports;
  for (int i = 0; i < 3; ++i) {
    const std::filesystem::path out = dir / ("run" + std::to_string(i));
    const std::filesystem::path report = dir / ("report" + std::to_string(i) + ".json");
    ASSERT_EQ(probeforge_cli(std::string(runs[i]) + " bake -q " + settings + " -o " + out.string() + " --report " +
                             report.string())
                  .exit_code,
              0);
    nlohmann::json r = nlohmann::json::parse(probeforge::testing::read_text(report));
    r.erase("resources");
    r["output"].erase("folder");
    for (nlohmann::json& pass : r["passes"])
      for (const char* measured : {"wall_seconds", "rays_per_s", "bvh_build_seconds"}) pass.erase(measured);
    reports.push_back(r);
  }
  const auto names = probeforge::testing::files_in(dir / "run0");
  ASSERT_EQ(names.size(), 4u);  // two chunks, chunk_inputs.json and the manifest
  for (int i = 1; i < 3; ++i) {
    ASSERT_EQ(probeforge::testing::files_in(dir / ("run" + std::to_string(i))), names);
    for (const auto& n : names)
      EXPECT_EQ(probeforge::testing::read_bytes(dir / "run0" / n),
                probeforge::testing::read_bytes(dir / ("run" + std::to_string(i)) / n))
          << runs[i] << ": " << n;
    EXPECT_EQ(reports[std::size_t(i)], reports[0]) << runs[i];
  }
}

// The example's displaced floor, from the baked folder: loaded from both chunks, culled to
// the view, tessellated and displaced by its sine (5 cm), its border locked.
TEST(Cli, TessellateABakedFolderDisplacesTheExampleFloor) {
  TempDir dir;
  const std::string settings = std::string(PROBEFORGE_EXAMPLES_DIR) + "/room.json";
  const std::string out = (dir / "baked").string();
  ASSERT_EQ(probeforge_cli("bake -q --quality draft " + settings + " -o " + out).exit_code, 0);
  const std::string obj = (dir / "floor.obj").string();
  CliRun r = probeforge_cli("--json tessellate " + out + " --camera 63 1.7 5 --look 1 -0.3 0.1 --fov 70 --obj " + obj, false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["chunks"], 2);
  EXPECT_EQ(j["displaced_materials"], 1);
  EXPECT_EQ(j["triangles"], 1152);  // the floor's 24 x 24 quads
  EXPECT_GT(j["culled_frustum"].get<int>(), 0);
  EXPECT_GT(j["visible"].get<int>(), 0);
  EXPECT_EQ(j["dropped"], 0);
  EXPECT_EQ(j["passes"].size(), 5u);
  EXPECT_GT(j["output_triangles"].get<int>(), j["visible"].get<int>());
  // The floor lies at y = 0.2 m; displaced, between 0.15 and 0.25, reaching both sides.
  std::istringstream lines(probeforge::testing::read_text(obj));
  double lo = 1e9, hi = -1e9;
  std::size_t vertices = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("v ", 0) != 0) continue;
    double x, y, z;
    ASSERT_EQ(std::sscanf(line.c_str(), "v %lf %lf %lf", &x, &y, &z), 3) << line;
    lo = std::min(lo, y), hi = std::max(hi, y);
    ++vertices;
  }
  EXPECT_EQ(vertices, j["vertices_used"].get<std::size_t>());
  EXPECT_GE(lo, 0.15 - 1e-4);
  EXPECT_LE(hi, 0.25 + 1e-4);
  EXPECT_LT(lo, 0.17);
  EXPECT_GT(hi, 0.23);
  // The issue's spelling, X,Y,Z, is the same camera.
  CliRun commas = probeforge_cli("--json tessellate " + out + " --camera 63,1.7,5 --look 1,-0.3,0.1 --fov 70", false);
  ASSERT_EQ(commas.exit_code, 0) << commas.out;
  const nlohmann::json jc = nlohmann::json::parse(commas.out);
  EXPECT_EQ(jc["output_triangles"], j["output_triangles"]);
  EXPECT_EQ(jc["visible"], j["visible"]);
  EXPECT_EQ(jc["culled_frustum"], j["culled_frustum"]);
  // --frames runs the passes again on the same memory: the same frame, the same surface (the
  // OBJ byte for byte), each pass's best time; 0 frames is refused.
  const std::string obj3 = (dir / "floor3.obj").string();
  CliRun frames = probeforge_cli(
      "--json tessellate " + out + " --camera 63 1.7 5 --look 1 -0.3 0.1 --fov 70 --frames 3 --obj " + obj3, false);
  ASSERT_EQ(frames.exit_code, 0) << frames.out;
  const nlohmann::json jf = nlohmann::json::parse(frames.out);
  EXPECT_EQ(jf["frames"], 3);
  EXPECT_EQ(jf["output_triangles"], j["output_triangles"]);
  EXPECT_EQ(jf["passes"].size(), 5u);
  for (const auto& pass : jf["passes"]) EXPECT_GT(pass["seconds"].get<double>(), 0.0) << pass;
  EXPECT_EQ(jf["passes"][4]["vertices_written"], j["passes"][4]["vertices_written"]);
  EXPECT_EQ(probeforge::testing::read_text(obj3), probeforge::testing::read_text(obj));
  EXPECT_EQ(probeforge_cli("tessellate " + out + " --camera 63 1.7 5 --frames 0").exit_code, 2);  // a usage error
  // Tessellate and morph on one thread and on up to three (as parts of the work list; no more
  // than the cores): the same surface, byte for byte, and the report says how many ran.
  for (const int threads : {1, 3}) {
    const std::string obj_t = (dir / ("floor_threads" + std::to_string(threads) + ".obj")).string();
    CliRun t = probeforge_cli("--json --threads " + std::to_string(threads) + " tessellate " + out +
                                  " --camera 63 1.7 5 --look 1 -0.3 0.1 --fov 70 --obj " + obj_t,
                              false);
    ASSERT_EQ(t.exit_code, 0) << t.out;
    const nlohmann::json jt = nlohmann::json::parse(t.out);
    if (threads == 1) {
      EXPECT_EQ(jt["threads"], 1);
    } else {
      EXPECT_GE(jt["threads"].get<int>(), 1);
      EXPECT_LE(jt["threads"].get<int>(), threads);
    }
    EXPECT_EQ(jt["passes"][4]["vertices_written"], j["passes"][4]["vertices_written"]);
    EXPECT_EQ(probeforge::testing::read_text(obj_t), probeforge::testing::read_text(obj)) << threads << " threads";
  }
  // A path that is not there is named as such (not as a scene of unknown format).
  r = probeforge_cli("tessellate " + (dir / "no_such_bake").string() + " --camera 2 1.5 2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("no_such_bake: no such file or folder"), std::string::npos) << r.out;
  // A bake without displaced materials has nothing to tessellate: said, exit 1.
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "box.glb");
  ASSERT_EQ(probeforge_cli("bake -q --quality draft " + (dir / "box.glb").string() + " -o " + (dir / "box").string()).exit_code, 0);
  r = probeforge_cli("tessellate " + (dir / "box").string() + " --camera 2 1.5 2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("no chunk holds tessellation data"), std::string::npos) << r.out;
}

TEST(Cli, ABakeKilledAfterAnyFileLeavesThePreviousBakeOrTheNewOne) {
  // Bake A, then bake B (other lights: every file differs) over it, SIGKILLed right after its
  // k-th file is in place (PROBEFORGE_FAULT_KILL_AFTER_FILES), for every k. What remains is
  // either bake A (its manifest and every chunk it names, byte for byte) or bake B complete;
  // it always validates. A later bake removes what a killed one left.
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({-70, 1, 1}, {70, 2, 4}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "a.json", R"({"scene": "scene.glb", "probes": {"min_spacing": 4}, "quality": "draft"})");
  probeforge::testing::write_text(dir / "b.json", R"({"scene": "scene.glb", "probes": {"min_spacing": 4}, "quality": "draft",
                                                      "sky": {"color": [1, 1, 1]}})");
  auto bake = [&](const char* settings, const std::filesystem::path& out) {
    return probeforge_cli("bake -q " + (dir / settings).string() + " -o " + out.string());
  };
  auto contents = [](const std::filesystem::path& folder) {
    std::map<std::string, std::vector<std::byte>> files;
    for (const std::string& n : probeforge::testing::files_in(folder)) files[n] = probeforge::testing::read_bytes(folder / n);
    return files;
  };
  ASSERT_EQ(bake("a.json", dir / "a").exit_code, 0);
  ASSERT_EQ(bake("b.json", dir / "b").exit_code, 0);
  const auto a = contents(dir / "a"), b = contents(dir / "b");
  ASSERT_EQ(a.size(), 6u);  // four chunks, chunk_inputs.json and the manifest
  for (const auto& [name, bytes] : a)
    EXPECT_TRUE(name == "manifest.pfm" || name == "chunk_inputs.json" || !b.count(name)) << name;
  for (std::size_t k = 1; k <= a.size(); ++k) {
    const std::filesystem::path out = dir / ("out" + std::to_string(k));
    std::filesystem::copy(dir / "a", out);
    ::setenv("PROBEFORGE_FAULT_KILL_AFTER_FILES", std::to_string(k).c_str(), 1);
    const CliRun killed = bake("b.json", out);
    ::unsetenv("PROBEFORGE_FAULT_KILL_AFTER_FILES");
    EXPECT_NE(killed.exit_code, 0) << "k = " << k;  // it died
    const auto left = contents(out);
    const auto& expect = left.at("manifest.pfm") == a.at("manifest.pfm") ? a : b;
    EXPECT_EQ(&expect == &a, k < a.size()) << "k = " << k << ": the manifest is the commit, written last";
    for (const auto& [name, bytes] : expect) {
      // Bake B's chunk_inputs.json lands just before its manifest; its entries name B's
      // chunk files, so beside A's manifest it matches nothing (the next bake tests that).
      if (name == "chunk_inputs.json" && &expect == &a) continue;
      ASSERT_TRUE(left.count(name)) << "k = " << k << ": " << name << " is gone";
      EXPECT_EQ(left.at(name), bytes) << "k = " << k << ": " << name;
    }
    EXPECT_EQ(probeforge_cli("validate " + out.string()).exit_code, 0) << "k = " << k;
    ASSERT_EQ(bake("b.json", out).exit_code, 0);
    EXPECT_EQ(contents(out), b) << "k = " << k << ": the next bake cleans up";
  }
}

TEST(Cli, SliversFindsNeedlesCapsAndDegenerateTrianglesAndWhatTheyCost) {
  TempDir dir;
  // An OBJ with a fine triangle, a needle, a cap and a collinear (degenerate) one.
  probeforge::testing::write_text(dir / "m.obj",
                                  "v 0 0 0\nv 2 0 0\nv 1 1.7 0\nv 4 0 1\nv 4 0.001 1\nv 1 0.0005 0\nv 3 0 0\n"
                                  "f 1 2 3\nf 1 4 5\nf 1 2 6\nf 1 2 7\n");
  CliRun r = probeforge_cli("--json slivers " + (dir / "m.obj").string() + " --report " + (dir / "r.json").string(), false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["summary"]["triangles"], 4);
  EXPECT_EQ(j["summary"]["fine"], 1);
  EXPECT_EQ(j["summary"]["needles"], 1);
  EXPECT_EQ(j["summary"]["caps"], 1);
  EXPECT_EQ(j["summary"]["degenerate"], 1);
  ASSERT_EQ(j["flagged"].size(), 3u);
  EXPECT_EQ(j["flagged"][0]["class"], "degenerate");  // worst first
  EXPECT_TRUE(j["flagged"][0]["waste_factor"].is_null());
  EXPECT_GT(j["summary"]["sliver_share_of_vertices_at_ramp_in"].get<double>(), 0.0);
  EXPECT_EQ(nlohmann::json::parse(probeforge::testing::read_text(dir / "r.json")), j);
  r = probeforge_cli("slivers " + (dir / "m.obj").string());
  EXPECT_NE(r.out.find("1 needles, 1 caps, 1 degenerate"), std::string::npos) << r.out;
  r = probeforge_cli("slivers " + (dir / "missing.obj").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("missing.obj"), std::string::npos) << r.out;
}

// slivers -o: a grid with a fan of needles around a vertex pulled 1 mm from its neighbour,
// as OFF; the fixed file, in the same format, has none, and the report says what was done.
TEST(Cli, SliversFixWritesTheFixedMeshInTheInputsFormat) {
  TempDir dir;
  std::string off = "OFF\n64 98 0\n";
  for (int z = 0; z < 8; ++z)
    for (int x = 0; x < 8; ++x)
      off += (z == 3 && x == 3 ? std::string("3.999") : std::to_string(x)) + " 0 " + std::to_string(z) + "\n";
  for (int z = 0; z < 7; ++z)
    for (int x = 0; x < 7; ++x) {
      const int a = z * 8 + x, b = a + 1, c = a + 8, d = c + 1;
      off += "3 " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(b) + "\n";
      off += "3 " + std::to_string(b) + " " + std::to_string(c) + " " + std::to_string(d) + "\n";
    }
  probeforge::testing::write_text(dir / "grid.off", off);
  CliRun r = probeforge_cli("--json slivers " + (dir / "grid.off").string() + " -o " + (dir / "fixed.off").string() +
                                " --image " + (dir / "view").string() + " --obj-flags " + (dir / "flags.obj").string(),
                            false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // Pictures a person can open, before and after, and a coloured OBJ: 3 vertices a triangle.
  for (const char* name : {"view_before.png", "view_after.png"}) {
    const std::vector<std::byte> png = probeforge::testing::read_bytes(dir / name);
    ASSERT_GT(png.size(), 8u) << name;
    EXPECT_EQ(std::memcmp(png.data(), "\x89PNG\r\n\x1a\n", 8), 0) << name;
  }
  const std::string flags = probeforge::testing::read_text(dir / "flags.obj");
  std::size_t vertices = 0;
  for (std::size_t at = flags.find("\nv "); at != std::string::npos; at = flags.find("\nv ", at + 1)) ++vertices;
  EXPECT_EQ(vertices, 3u * 98u);
  EXPECT_NE(flags.find(" 0.95 0.2 0.15\n"), std::string::npos);  // needles are red
  EXPECT_GT(j["histograms"]["waste_factor"][0]["triangles"].get<int>(), 0);
  const auto slivers = [](const nlohmann::json& s) { return s["needles"].get<int>() + s["caps"].get<int>() + s["degenerate"].get<int>(); };
  EXPECT_GT(slivers(j["fix"]["before"]), 0);
  EXPECT_EQ(slivers(j["fix"]["after"]), 0);
  EXPECT_GE(j["fix"]["collapses"].get<int>(), 1);
  EXPECT_LT(j["fix"]["after"]["sliver_vertices_at_ramp_in"].get<double>(), j["fix"]["before"]["sliver_vertices_at_ramp_in"].get<double>());
  r = probeforge_cli("--json slivers " + (dir / "fixed.off").string(), false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(slivers(nlohmann::json::parse(r.out)["summary"]), 0);
  EXPECT_EQ(probeforge::testing::read_text(dir / "fixed.off").rfind("OFF", 0), 0u);
  // Another format than the input's, and glTF output: clear errors, nothing written.
  r = probeforge_cli("slivers " + (dir / "grid.off").string() + " -o " + (dir / "fixed.obj").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("the input's format (.off)"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "fixed.obj"));
  probeforge::bake::write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  r = probeforge_cli("slivers " + (dir / "scene.glb").string() + " -o " + (dir / "fixed.obj").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("(.glb or .gltf)"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "fixed.obj"));
}

// glTF in, glTF out: the slivers are fixed in both instances of a mesh two nodes draw, and
// the rest of the file (nodes, transforms, materials and their extras, COLOR_0) comes through.
TEST(Cli, SliversFixAGltfKeepingNodesMaterialsAndAttributes) {
  namespace bk = probeforge::bake;
  TempDir dir;
  bk::GltfDocument doc = bk::make_gltf_document();
  // An 8 x 8 grid of 1 m quads with a vertex pulled 1 mm from its neighbour: a fan of needles.
  std::vector<bk::Vec3f> p;
  std::vector<std::uint32_t> idx;
  std::vector<float> colors;
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i) {
      p.push_back({float(i), 0, float(j)});
      colors.insert(colors.end(), {j == 7 ? 0.25f : 1.0f, 0.5f, float(i) / 8});
    }
  p[3 * 8 + 3] = {3.999f, 0, 3};
  for (std::uint32_t j = 0; j + 1 < 8; ++j)
    for (std::uint32_t i = 0; i + 1 < 8; ++i) {
      const std::uint32_t a = j * 8 + i, b = a + 1, c = a + 8, d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});
    }
  const int material = bk::add_material(doc, "stone", {0.3f, 0.4f, 0.5f, 1}, {{"water", false}, {"note", "kept"}});
  const int mesh = bk::add_triangle_mesh(doc, "grid", p, idx, material);
  bk::add_float_attribute(doc, mesh, "COLOR_0", colors, 3);
  bk::add_node(doc, "first", mesh, {0, 0, 0});
  bk::add_node(doc, "second", mesh, {100, 5, 0});
  bk::add_node(doc, "kill", -1, {4, 4, 4}, -1, {{"kill_volume", true}});
  bk::write_glb(doc, dir / "in.glb");
  const std::string out = (dir / "out.glb").string();
  CliRun r = probeforge_cli("--json slivers " + (dir / "in.glb").string() + " -o " + out, false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const bk::Scene before = bk::import_gltf(dir / "in.glb");
  const bk::Scene after = bk::import_gltf(out);
  EXPECT_GT(j["fix"]["collapses"].get<int>(), 0);
  EXPECT_LT(after.triangles.size(), before.triangles.size());
  // Both instances were fixed: the pulled vertex is gone from each.
  for (const bk::Vec3d& q : after.positions) {
    EXPECT_FALSE(std::fabs(q[0] - 3.999) < 1e-4 && std::fabs(q[2] - 3) < 1e-6) << q[0];
    EXPECT_FALSE(std::fabs(q[0] - 103.999) < 1e-4 && std::fabs(q[2] - 3) < 1e-6) << q[0];
  }
  ASSERT_EQ(after.primitives.size(), 2u);
  EXPECT_NE(after.primitives[0].mesh, after.primitives[1].mesh);  // the second node got its own copy
  // Nodes, transforms and extras, materials and extras.
  ASSERT_EQ(after.nodes.size(), before.nodes.size());
  for (std::size_t n = 0; n < after.nodes.size(); ++n) {
    EXPECT_EQ(after.nodes[n].name, before.nodes[n].name);
    EXPECT_EQ(after.nodes[n].world_from_node, before.nodes[n].world_from_node);
    EXPECT_EQ(after.nodes[n].extras, before.nodes[n].extras);
  }
  ASSERT_GE(after.materials.size(), 1u);
  EXPECT_EQ(after.materials[0].name, "stone");
  EXPECT_EQ(after.materials[0].extras["note"], "kept");
  EXPECT_EQ(after.materials[0].base_color, before.materials[0].base_color);
  // COLOR_0 came through: the row painted 0.25 still is, wherever it is.
  std::size_t painted = 0;
  for (std::size_t v = 0; v < after.positions.size(); ++v)
    if (after.positions[v][2] == 7.0) {
      EXPECT_FLOAT_EQ(after.color_red[v], 0.25f);
      ++painted;
    } else {
      EXPECT_FLOAT_EQ(after.color_red[v], 1.0f);
    }
  EXPECT_EQ(painted, 16u);  // 8 per instance
  // The replaced geometry is gone from the file, not carried along: one extra mesh copy at most.
  EXPECT_LT(std::filesystem::file_size(out), 2.2 * double(std::filesystem::file_size(dir / "in.glb")));
  // The same scene bakes.
  EXPECT_EQ(probeforge_cli("bake -q --quality draft " + out + " -o " + (dir / "baked").string()).exit_code, 0);
}

TEST(Cli, TessellateRunsThePassesAndReportsWhatDidNotFit) {
  TempDir dir;
  std::string obj;  // a 4 x 4 m floor of 1 m quads
  for (int j = 0; j <= 4; ++j)
    for (int i = 0; i <= 4; ++i) obj += "v " + std::to_string(i) + " 0 " + std::to_string(j) + "\n";
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const int a = j * 5 + i + 1, b = a + 1, c = a + 5, d = c + 1;
      obj += "f " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(b) + "\n";
      obj += "f " + std::to_string(b) + " " + std::to_string(c) + " " + std::to_string(d) + "\n";
    }
  probeforge::testing::write_text(dir / "floor.obj", obj);
  const std::string in = (dir / "floor.obj").string();
  CliRun r = probeforge_cli("--json tessellate " + in + " --camera 2 1.5 2 --obj " + (dir / "out.obj").string(), false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  nlohmann::json j = nlohmann::json::parse(r.out);
  const nlohmann::json j0 = j;
  EXPECT_FALSE(j0["pn_triangles"].get<bool>());
  EXPECT_EQ(j["triangles"], 32);
  EXPECT_EQ(j["visible"], 32);
  EXPECT_EQ(j["dropped"], 0);
  EXPECT_GT(j["output_triangles"].get<int>(), 32);
  // The OBJ holds every pool vertex and triangle.
  const std::string out = probeforge::testing::read_text(dir / "out.obj");
  std::size_t v = 0, f = 0;
  for (std::size_t pos = 0; pos < out.size(); pos = out.find('\n', pos) + 1) {
    v += out.compare(pos, 2, "v ") == 0;
    f += out.compare(pos, 2, "f ") == 0;
  }
  EXPECT_EQ(v, j["vertices_used"].get<std::size_t>());
  EXPECT_EQ(f, j["output_triangles"].get<std::size_t>());
  // From below, everything is back-facing; with a tiny pool, whole triangles are dropped.
  j = nlohmann::json::parse(probeforge_cli("--json tessellate " + in + " --camera 2 -5 2", false).out);
  EXPECT_EQ(j["culled_backface"], 32);
  j = nlohmann::json::parse(probeforge_cli("--json tessellate " + in + " --camera 2 1.5 2 --pool-vertices 200", false).out);
  EXPECT_GT(j["dropped"].get<int>(), 0);
  EXPECT_LE(j["vertices_used"].get<int>(), 200);
  EXPECT_EQ(probeforge_cli("tessellate " + (dir / "none.obj").string()).exit_code, 1);
  // PN triangles on a flat floor (its normals are the face's) change nothing but the flag.
  const nlohmann::json pn =
      nlohmann::json::parse(probeforge_cli("--json tessellate " + in + " --camera 2 1.5 2 --pn", false).out);
  EXPECT_TRUE(pn["pn_triangles"].get<bool>());
  EXPECT_EQ(pn["output_triangles"], j0["output_triangles"]);
}

TEST(Cli, InspectImageWritesPicturesAPersonCanOpen) {
  TempDir dir;
  probeforge::bake::write_glb(probeforge::testing::box_scene({1, 1, 1}, {5, 3, 4}), dir / "scene.glb");
  probeforge::testing::write_text(dir / "s.json", R"({"scene": "scene.glb", "quality": "draft"})");
  ASSERT_EQ(probeforge_cli("bake -q " + (dir / "s.json").string() + " -o " + (dir / "out").string()).exit_code, 0);
  const std::string prefix = (dir / "pic").string();
  CliRun r = probeforge_cli("--json inspect " + (dir / "out").string() + " --image " + prefix + " --scene " +
                                (dir / "scene.glb").string() + " --probe 0 --near 3,5,3",
                            false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["files"].size(), 5u);
  EXPECT_EQ(j["probes"].size(), 2u);
  for (const char* view : {"_top.png", "_front.png", "_side.png"}) {
    const std::vector<std::byte> png = probeforge::testing::read_bytes(prefix + view);
    ASSERT_GT(png.size(), 33u) << view;
    EXPECT_EQ(std::memcmp(png.data(), "\x89PNG\r\n\x1a\n", 8), 0) << view;
  }
  // The atlas holds the first chosen probe's sky visibility in its first tile.
  Imf::InputFile exr((prefix + "_gbuffer.exr").c_str());
  const Imath::Box2i win = exr.header().dataWindow();
  const int w = win.max.x - win.min.x + 1, h = win.max.y - win.min.y + 1;
  EXPECT_EQ(w, 32);
  EXPECT_EQ(h, 16);
  EXPECT_NE(exr.header().channels().findChannel("sky.Y"), nullptr);
  EXPECT_NE(exr.header().channels().findChannel("albedo.R"), nullptr);
  std::vector<float> sky(std::size_t(w) * std::size_t(h));
  Imf::FrameBuffer fb;
  fb.insert("sky.Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(sky.data()), sizeof(float), sizeof(float) * w));
  exr.setFrameBuffer(fb);
  exr.readPixels(win.min.y, win.max.y);
  probeforge::runtime::BakedFolder folder;
  ASSERT_TRUE(probeforge::runtime::open_baked_folder(dir / "out", folder));
  probeforge::runtime::LoadedChunk chunk;
  ASSERT_TRUE(probeforge::runtime::load_chunk(folder, folder.manifest.chunks[0].coord, {}, chunk));
  for (int t = 0; t < 256; t += 17)
    EXPECT_FLOAT_EQ(sky[std::size_t((t / 16) * w + t % 16)], chunk.view.gbuffers[0].texel[t].sky_visibility / 255.0f);
  // A bad probe index is an error, not a crash.
  EXPECT_EQ(probeforge_cli("inspect " + (dir / "out").string() + " --image " + prefix + " --probe 99999").exit_code, 1);
}
