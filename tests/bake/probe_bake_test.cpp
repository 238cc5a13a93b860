// The probe bake end to end on small generated scenes: pruning, kill volumes, effects,
// border probes and determinism across thread counts.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "../support/bake_report.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/formats/validate.h"

using namespace probeforge;
using namespace probeforge::bake;
using probeforge::testing::TempDir;
using probeforge::testing::pass;

namespace {

struct Baked {
  BakeResult result;
  std::vector<std::vector<std::byte>> files;  // chunk files, manifest order
  std::vector<formats::ChunkView> chunks;
};

Baked bake_doc(const GltfDocument& doc, const TempDir& dir, nlohmann::json settings = nlohmann::json::object()) {
  write_glb(doc, dir / "scene.glb");
  settings["scene"] = (dir / "scene.glb").string();
  std::vector<std::string> warnings;
  const BakeSettings s = parse_settings(settings, "test", dir.path(), warnings);
  Baked b;
  b.result = run_bake(s, BakeOptions{dir / "out", {}, {}});
  std::vector<std::byte> mbytes;
  EXPECT_TRUE(formats::read_file(dir / "out" / formats::kManifestFileName, mbytes));
  formats::Manifest m;
  EXPECT_TRUE(formats::read_manifest(mbytes, m));
  b.files.resize(m.chunks.size());
  b.chunks.resize(m.chunks.size());
  for (std::size_t i = 0; i < m.chunks.size(); ++i) {
    EXPECT_TRUE(formats::read_file(dir / "out" / m.chunks[i].file_name, b.files[i]));
    EXPECT_TRUE(formats::read_chunk(b.files[i], {true}, b.chunks[i]));
  }
  formats::ValidationReport v;
  formats::validate_folder(dir / "out", v);
  EXPECT_TRUE(v.ok()) << v.problems.front().file << ": " << v.problems.front().section << ": "
                      << v.problems.front().element << ": " << v.problems.front().message;
  return b;
}


Vec3d probe_world(const formats::ChunkView& c, const formats::Probe& p) {
  const double cell = 64.0 / double(1u << c.info.lattice_depth);
  return {double(p.lattice[0]) * cell + p.offset_m[0], double(p.lattice[1]) * cell + p.offset_m[1],
          double(p.lattice[2]) * cell + p.offset_m[2]};
}

bool strictly_inside(const Vec3d& p, const Vec3f& lo, const Vec3f& hi) {
  for (int a = 0; a < 3; ++a)
    if (!(p[a] > lo[a] && p[a] < hi[a])) return false;
  return true;
}

// A closed room of six 1.5 m thick walls (each a closed box) around [1.5, 10.5]^3.
GltfDocument thick_room(std::vector<std::pair<Vec3f, Vec3f>>& walls) {
  walls = {{{0, 0, 0}, {1.5f, 12, 12}}, {{10.5f, 0, 0}, {12, 12, 12}}, {{1.5f, 0, 0}, {10.5f, 1.5f, 12}},
           {{1.5f, 10.5f, 0}, {10.5f, 12, 12}}, {{1.5f, 1.5f, 0}, {10.5f, 10.5f, 1.5f}},
           {{1.5f, 1.5f, 10.5f}, {10.5f, 10.5f, 12}}};
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  for (const auto& w : walls) append_box(p, idx, w.first, w.second);
  add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx, add_material(doc, "stone", {0.5f, 0.5f, 0.5f, 1})));
  return doc;
}

}  // namespace

TEST(ProbeBake, ClosedBoxHasNoProbeInsideItsWalls) {
  TempDir dir;
  std::vector<std::pair<Vec3f, Vec3f>> walls;
  const Baked b = bake_doc(thick_room(walls), dir, {{"quality", "draft"}});
  std::size_t probes = 0;
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::Probe& p : c.probes) {
      ++probes;
      const Vec3d w = probe_world(c, p);
      for (const auto& wall : walls) EXPECT_FALSE(strictly_inside(w, wall.first, wall.second)) << w[0] << " " << w[1] << " " << w[2];
    }
  EXPECT_GT(probes, 0u);
  EXPECT_GT(b.result.report["probes"]["removed_inside_geometry"].get<int>(), 0);
  // Lattice points inside the room survive.
  bool interior = false;
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::Probe& p : c.probes) interior |= strictly_inside(probe_world(c, p), {2, 2, 2}, {10, 10, 10});
  EXPECT_TRUE(interior);
}

TEST(ProbeBake, KillVolumesRemoveProbes) {
  TempDir dir;
  std::vector<std::pair<Vec3f, Vec3f>> walls;
  GltfDocument doc = thick_room(walls);
  add_node(doc, "kill_node", -1, {8, 8, 8}, -1, {{"kill_volume", true}});  // cube [7, 9]^3
  // Filler cells of 1 m put a probe on every lattice point, so the count below is exact.
  const Baked b = bake_doc(doc, dir,
                           {{"quality", "draft"},
                            {"probes", {{"filler_spacing", 1.0}}},
                            {"bounds", {{"min", {0, 0, 0}}, {"max", {12, 12, 12}}}},
                            {"kill_volumes", {{{"min", {2.5, 2.5, 2.5}}, {"max", {5.5, 5.5, 5.5}}}}}});
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::Probe& p : c.probes) {
      const Vec3d w = probe_world(c, p);
      EXPECT_FALSE(strictly_inside(w, {2.4f, 2.4f, 2.4f}, {5.6f, 5.6f, 5.6f}));
      EXPECT_FALSE(strictly_inside(w, {6.9f, 6.9f, 6.9f}, {9.1f, 9.1f, 9.1f}));
    }
  // [2.5, 5.5]^3 holds the 1 m lattice points 3..5 (27), [7, 9]^3 the points 7..9 (27).
  EXPECT_EQ(b.result.report["probes"]["removed_kill_volume"], 54);
}

TEST(ProbeBake, NoSunMeansNoSunRaysAndNoSunChannel) {
  TempDir dir;
  std::vector<std::pair<Vec3f, Vec3f>> walls;
  const Baked none = bake_doc(thick_room(walls), dir, {{"quality", "draft"}});
  const auto& capture = pass(none.result, "capture");
  EXPECT_EQ(capture["sun_rays"], 0);
  EXPECT_GT(capture["gbuffer_rays"].get<std::uint64_t>(), 0u);
  for (const formats::ChunkView& c : none.chunks) EXPECT_EQ(c.header.channel_mask & formats::kChannelSun, 0u);

  TempDir dir2;
  const Baked sun = bake_doc(thick_room(walls), dir2,
                             {{"quality", "draft"}, {"sun", {{"direction", {0.3, 1, 0.2}}, {"illuminance", 3}}}});
  EXPECT_GT(pass(sun.result, "capture")["sun_rays"].get<std::uint64_t>(), 0u);
  for (const formats::ChunkView& c : sun.chunks) EXPECT_NE(c.header.channel_mask & formats::kChannelSun, 0u);
}

TEST(ProbeBake, OutsideOfAnOpenSceneSeesTheSky) {
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p = {{0, 0, 0}, {8, 0, 0}, {0, 0, 8}, {8, 0, 8}};
  add_node(doc, "ground", add_triangle_mesh(doc, "ground", p, {0, 2, 1, 1, 2, 3}));
  const Baked b = bake_doc(doc, dir, {{"quality", "draft"}, {"bounds", {{"min", {0, 0, 0}}, {"max", {8, 4, 8}}}}});
  // A probe 1 m above the middle of the ground: the upper hemisphere escapes, the lower hits.
  for (const formats::ChunkView& c : b.chunks)
    for (std::size_t i = 0; i < c.probes.size(); ++i) {
      const formats::Probe& pr = c.probes[i];
      if (pr.lattice[0] != 4 || pr.lattice[1] != 1 || pr.lattice[2] != 4) continue;
      const formats::GBufferTexel& up = c.gbuffers[i].texel[8 * 16 + 8];  // near the centre: +Y
      const formats::GBufferTexel& down = c.gbuffers[i].texel[0];         // a corner: -Y
      EXPECT_EQ(up.sky_visibility, 255);
      EXPECT_EQ(down.sky_visibility, 0);
      // The corner texel looks almost straight down: the ground is about 1 m away.
      EXPECT_NEAR(formats::half_to_float(down.depth_half), 1.0f, 0.05f);
      return;
    }
  FAIL() << "probe at (4, 1, 4) not found";
}

// Hard case: a probe exactly on a surface. The lattice sits on whole metres and so does this
// single-sided ground, so the probes at y = 0 lie on it; half their rays would start under
// the ground, which is invisible from there, and see the sky below it. Each is lifted to the
// front side instead (by the relocation's first step, 0.45 / 3 of its 1 m cell), and sees the
// ground below as every other probe does.
TEST(ProbeBake, ProbeOnASingleSidedFloorIsLiftedAndDoesNotSeeTheSkyBelowIt) {
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p = {{0, 0, 0}, {8, 0, 0}, {0, 0, 8}, {8, 0, 8}};
  add_node(doc, "ground", add_triangle_mesh(doc, "ground", p, {0, 2, 1, 1, 2, 3}));
  const Baked b = bake_doc(doc, dir, {{"quality", "draft"}, {"bounds", {{"min", {0, 0, 0}}, {"max", {8, 4, 8}}}}});
  int on_ground = 0;
  for (const formats::ChunkView& c : b.chunks)
    for (std::size_t i = 0; i < c.probes.size(); ++i) {
      const formats::Probe& pr = c.probes[i];
      if (pr.lattice[1] != 0 || pr.lattice[0] <= 0 || pr.lattice[0] >= 8 || pr.lattice[2] <= 0 || pr.lattice[2] >= 8)
        continue;
      on_ground += 1;
      EXPECT_NEAR(pr.offset_m[1], 0.15f, 1e-4f);
      EXPECT_EQ(pr.offset_m[0], 0.0f);
      EXPECT_EQ(pr.offset_m[2], 0.0f);
      EXPECT_TRUE(pr.flags & formats::kProbeRelocated);
      const formats::GBufferTexel& up = c.gbuffers[i].texel[8 * 16 + 8];
      const formats::GBufferTexel& down = c.gbuffers[i].texel[0];
      EXPECT_EQ(up.sky_visibility, 255);
      EXPECT_EQ(down.sky_visibility, 0) << "a probe on the ground sees the sky under it";
      EXPECT_NEAR(formats::half_to_float(down.depth_half), 0.15f, 0.01f);
    }
  EXPECT_EQ(on_ground, 49);  // the 7 x 7 inner lattice corners of the ground
}

// Hard case: a relocation step back onto a wall. The lattice corner (0, 1, 0) lies inside a
// closed pillar, so it is relocated; its first candidate, 0.45 / 3 m along +X, is (0.15, 1, 0),
// which is on the single-sided wall at x = 0.15. From there half the probe's rays look out
// past the wall (no back faces: it passes the inside test) and half into the room, so the
// room's bounce lookups beside the wall blended in light from outside (found on aggressor,
// whose walls sit on whole metres: 106 probes on surfaces, bounce lookups on a floor there
// 5.4 x the reference). A candidate within the lift's 1 cm window of a surface is skipped.
TEST(ProbeBake, RelocationNeverPutsAProbeOnASurface) {
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p = {{-3, 0, -2}, {0.15f, 0, -2}, {-3, 0, 2}, {0.15f, 0, 2}};  // floor, up
  std::vector<std::uint32_t> idx = {0, 2, 1, 1, 2, 3};
  const std::uint32_t w = std::uint32_t(p.size());
  for (const Vec3f& v : {Vec3f{0.15f, 0, -2}, Vec3f{0.15f, 0, 2}, Vec3f{0.15f, 3, -2}, Vec3f{0.15f, 3, 2}})
    p.push_back(v);
  for (std::uint32_t i : {0u, 1u, 2u, 1u, 3u, 2u}) idx.push_back(w + i);  // the wall, facing -X
  append_box(p, idx, {-0.1f, 0, -0.1f}, {0.1f, 3, 0.1f});                 // the pillar
  add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx));
  const Baked b = bake_doc(doc, dir, {{"quality", "draft"}, {"bounds", {{"min", {-3, 0, -2}}, {"max", {1, 3, 2}}}}});
  const Scene scene = import_scene_file(dir / "scene.glb");
  const RayScene rays(scene);
  ASSERT_LT(rays.normal(2)[0], -0.99f) << "the wall must face the room";
  bool pillar_probe = false;
  int checked = 0;
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::Probe& pr : c.probes) {
      const Vec3d at = probe_world(c, pr);
      if (pr.lattice[0] == 0 && pr.lattice[1] == 1 && pr.lattice[2] == 0) {
        pillar_probe = true;
        EXPECT_TRUE(pr.flags & formats::kProbeRelocated);
      }
      for (int a = 0; a < 3; ++a) {
        Vec3d from = at;
        from[a] -= 0.01;
        Vec3f d{0, 0, 0};
        d[a] = 1;
        const RayScene::Hit h = rays.intersect(from, d);
        EXPECT_FALSE(h.hit && h.t < 0.02f)
            << "probe at (" << at[0] << ", " << at[1] << ", " << at[2] << ") lies on triangle " << h.triangle;
      }
      ++checked;
    }
  EXPECT_TRUE(pillar_probe) << "the pillar's lattice corner was pruned, not relocated";
  EXPECT_GT(checked, 20);
}

TEST(ProbeBake, BorderProbesAreIdenticalInBothChunks) {
  TempDir dir;
  GltfDocument doc = probeforge::testing::box_scene({60, 1, 1}, {70, 3, 4});
  const Baked b = bake_doc(doc, dir, {{"quality", "draft"}});
  ASSERT_EQ(b.chunks.size(), 2u);
  std::map<std::array<std::int32_t, 3>, std::size_t> in_first;
  for (std::size_t i = 0; i < b.chunks[0].probes.size(); ++i) {
    const auto& l = b.chunks[0].probes[i].lattice;
    in_first[{l[0], l[1], l[2]}] = i;
  }
  std::size_t shared = 0;
  for (std::size_t j = 0; j < b.chunks[1].probes.size(); ++j) {
    const auto& l = b.chunks[1].probes[j].lattice;
    auto it = in_first.find({l[0], l[1], l[2]});
    if (it == in_first.end()) continue;
    ++shared;
    EXPECT_EQ(l[0], 64);  // only probes on the border plane x = 64 m are shared
    EXPECT_EQ(std::memcmp(&b.chunks[0].probes[it->second], &b.chunks[1].probes[j], sizeof(formats::Probe)), 0);
    EXPECT_EQ(std::memcmp(&b.chunks[0].gbuffers[it->second], &b.chunks[1].gbuffers[j], sizeof(formats::ProbeGBuffer)), 0);
    EXPECT_EQ(std::memcmp(&b.chunks[0].depths[it->second], &b.chunks[1].depths[j], sizeof(formats::ProbeDepth)), 0);
  }
  EXPECT_GT(shared, 10u);
}

TEST(ProbeBake, ByteIdenticalWhateverTheThreadCount) {
  std::vector<std::vector<std::byte>> files[2];
  for (int run = 0; run < 2; ++run) {
    tbb::global_control threads(tbb::global_control::max_allowed_parallelism, std::size_t(run + 1));
    TempDir dir;
    std::vector<std::pair<Vec3f, Vec3f>> walls;
    GltfDocument doc = thick_room(walls);
    add_light(doc, "lamp", "point", {1, 1, 1}, 10, {6, 6, 6});
    files[run] = bake_doc(doc, dir, {{"quality", "draft"}, {"sun", {{"direction", {0.3, 1, 0.2}}}}}).files;
  }
  ASSERT_EQ(files[0].size(), files[1].size());
  for (std::size_t i = 0; i < files[0].size(); ++i) EXPECT_EQ(files[0][i], files[1][i]) << "chunk " << i;
}

TEST(ProbeBake, PrunedProbesAreRecordedWithTheirReason) {
  TempDir dir;
  std::vector<std::pair<Vec3f, Vec3f>> walls;
  const Baked b = bake_doc(thick_room(walls), dir,
                           {{"quality", "draft"}, {"kill_volumes", {{{"min", {1.6, 1.6, 1.6}}, {"max", {3.5, 3.5, 3.5}}}}}});
  std::size_t inside = 0, killed = 0;
  std::set<std::array<std::int32_t, 3>> kept;
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::Probe& p : c.probes) kept.insert({p.lattice[0], p.lattice[1], p.lattice[2]});
  for (const formats::ChunkView& c : b.chunks)
    for (const formats::PrunedProbe& p : c.pruned) {
      EXPECT_FALSE(kept.count({p.lattice[0], p.lattice[1], p.lattice[2]}));
      inside += p.reason == formats::kPrunedInsideGeometry;
      killed += p.reason == formats::kPrunedKillVolume;
    }
  EXPECT_EQ(inside, b.result.report["probes"]["removed_inside_geometry"].get<std::size_t>());
  EXPECT_EQ(killed, b.result.report["probes"]["removed_kill_volume"].get<std::size_t>());
  EXPECT_GT(killed, 0u);
}

TEST(ProbeBake, TenKilometresOutBakesTheSameChunksShifted) {
  // 156 chunks of 64 m = 9,984 m on x and z. The structure must match exactly (cells, LUT,
  // probes, relocation offsets); the captured data matches up to ray jitter, which is seeded
  // by the (shifted) lattice key.
  const float shift = 156 * 64.0f;
  TempDir near_dir, far_dir;
  const Baked near = bake_doc(probeforge::testing::box_scene({60, 1, 1}, {70, 3, 4}), near_dir, {{"quality", "draft"}});
  const Baked far = bake_doc(probeforge::testing::box_scene({60 + shift, 1, 1 + shift}, {70 + shift, 3, 4 + shift}),
                             far_dir, {{"quality", "draft"}});
  ASSERT_EQ(near.chunks.size(), far.chunks.size());
  for (std::size_t c = 0; c < near.chunks.size(); ++c) {
    const formats::ChunkView &a = near.chunks[c], &b = far.chunks[c];
    EXPECT_EQ(a.info.coord[0] + 156, b.info.coord[0]);
    EXPECT_EQ(a.info.coord[2] + 156, b.info.coord[2]);
    ASSERT_EQ(a.cells.size(), b.cells.size());
    EXPECT_EQ(std::memcmp(a.cells.data(), b.cells.data(), a.cells.size() * sizeof(formats::Cell)), 0);
    EXPECT_EQ(std::memcmp(a.cell_lut.data(), b.cell_lut.data(), a.cell_lut.size() * 4), 0);
    ASSERT_EQ(a.probes.size(), b.probes.size());
    for (std::size_t i = 0; i < a.probes.size(); ++i) {
      EXPECT_EQ(a.probes[i].lattice[0] + 156 * 64, b.probes[i].lattice[0]);
      EXPECT_EQ(std::memcmp(a.probes[i].offset_m, b.probes[i].offset_m, 12), 0);
    }
    for (std::size_t i = 0; i < a.probes.size(); ++i) {
      double sky_a = 0, sky_b = 0, depth_a = 0, depth_b = 0;
      for (int t = 0; t < 256; ++t) {
        sky_a += a.gbuffers[i].texel[t].sky_visibility / 255.0 / 256;
        sky_b += b.gbuffers[i].texel[t].sky_visibility / 255.0 / 256;
      }
      for (int t = 0; t < 26 * 26; ++t) {
        depth_a += std::min(formats::half_to_float(a.depths[i].depth_half[t]), 100.0f) / (26 * 26);
        depth_b += std::min(formats::half_to_float(b.depths[i].depth_half[t]), 100.0f) / (26 * 26);
      }
      EXPECT_NEAR(sky_a, sky_b, 0.03) << "probe " << i;
      EXPECT_NEAR(depth_a, depth_b, 0.03 * depth_a + 0.05) << "probe " << i;
    }
  }
}

TEST(ProbeBake, WaterStopsTheLightingDepthButNotTheWeightingDepth) {
  // Ground at y = 0, a water plane at y = 2.5; the probe at (4, 3, 4) looks straight down.
  for (bool water : {true, false}) {
    TempDir dir;
    GltfDocument doc = make_gltf_document();
    const int ground_mat = add_material(doc, "ground", {0.5f, 0.5f, 0.5f, 1});
    const int water_mat = add_material(doc, "lake", {0.1f, 0.2f, 0.3f, 1});
    add_node(doc, "ground",
             add_triangle_mesh(doc, "ground", {{0, 0, 0}, {8, 0, 0}, {0, 0, 8}, {8, 0, 8}}, {0, 2, 1, 1, 2, 3}, ground_mat));
    add_node(doc, "water",
             add_triangle_mesh(doc, "water", {{0, 2.5f, 0}, {8, 2.5f, 0}, {0, 2.5f, 8}, {8, 2.5f, 8}}, {0, 2, 1, 1, 2, 3},
                               water_mat));
    nlohmann::json settings = {{"quality", "draft"}, {"bounds", {{"min", {0, 0, 0}}, {"max", {8, 4, 8}}}}};
    if (water) settings["water_materials"] = {"lake"};
    const Baked b = bake_doc(doc, dir, settings);
    bool found = false;
    for (const formats::ChunkView& c : b.chunks) {
      EXPECT_EQ((c.header.channel_mask & formats::kChannelWater) != 0, water);
      for (std::size_t i = 0; i < c.probes.size(); ++i) {
        const formats::Probe& p = c.probes[i];
        if (p.lattice[0] != 4 || p.lattice[1] != 3 || p.lattice[2] != 4) continue;
        found = true;
        const float lighting = formats::half_to_float(c.gbuffers[i].texel[0].depth_half);  // corner: -Y
        const float weighting = formats::half_to_float(c.depths[i].depth_half[1 * 26 + 1]);
        EXPECT_NEAR(lighting, 0.5f, 0.05f);  // the water surface, 0.5 m below
        EXPECT_NEAR(weighting, water ? 3.0f : 0.5f, 0.1f) << "water " << water;
      }
    }
    EXPECT_TRUE(found);
  }
}

TEST(ProbeBake, GBufferDepthPutsATexelsHitOnTheSurfaceItSees) {
  // A probe 0.3 m above a 40 m floor: its downward texels see the floor at every slant, out
  // to the horizon. Readers place a texel's hit at its centre direction times the stored
  // depth (probe_relight.h); that point is where bounce light and lamps are evaluated, so it
  // must lie on the floor. The mean of the texel's hit distances does not put it there where
  // the texel meets the floor at a slant (towards the horizon, off by up to 0.28 m here,
  // below the floor, where bounce lookups read the light of whatever lies under it).
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  add_node(doc, "floor",
           add_triangle_mesh(doc, "floor", {{-20, 0, -20}, {20, 0, -20}, {-20, 0, 20}, {20, 0, 20}}, {0, 2, 1, 1, 2, 3},
                             add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1})));
  write_glb(doc, dir / "floor.glb");
  const Scene scene = import_scene_file(dir / "floor.glb");
  const RayScene rays(scene);
  CaptureOptions options;
  options.quality = capture_quality(Quality::standard);
  const Vec3d probe{0.25, 0.3, 0.5};
  const std::vector<ProbeToCapture> probes{{probe, {0, 0, 0}, 0.0}};
  std::vector<CapturedProbe> out(1);
  CaptureStats stats;
  capture_probes(rays, scene, probes, options, out, stats);
  int checked = 0;
  double worst = 0;
  for (int t = 0; t < 256; ++t) {
    const formats::GBufferTexel& tex = out[0].gbuffer.texel[t];
    if (tex.sky_visibility != 0) continue;  // only texels whose every ray meets the floor
    const formats::OctDirection c =
        formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
    const float depth = formats::half_to_float(tex.depth_half);
    const double y = probe[1] + double(c[1]) * depth;  // the floor is y = 0
    // binary16 keeps 11 bits: the height is good to the depth's rounding times the slant
    worst = std::max(worst, std::fabs(y));
    EXPECT_LT(std::fabs(y), 1e-3 * depth + 1e-4) << "texel " << t << " depth " << depth;
    ++checked;
  }
  std::printf("%d floor texels, farthest hit from the floor %.5f m\n", checked, worst);
  EXPECT_GT(checked, 60);
}
