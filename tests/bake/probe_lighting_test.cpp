// Bake-time lighting: energy linearity, light culling by range, only the effects a scene
// calls for, and an open sky seen from free space.
#include "probeforge/bake/probe_lighting.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "../support/bake_report.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/reference_irradiance.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/octahedral_projection.h"
#include "probeforge/runtime/probe_relight.h"
#include "probeforge/runtime/probe_slots.h"
#include "probeforge/runtime/probe_weights.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/spherical_harmonics.h"

using namespace probeforge;
using namespace probeforge::bake;
using probeforge::testing::TempDir;
using probeforge::testing::pass;

namespace {

BakeResult bake_in(const GltfDocument& doc, const TempDir& dir, nlohmann::json settings) {
  write_glb(doc, dir / "scene.glb");
  settings["scene"] = (dir / "scene.glb").string();
  if (!settings.contains("quality")) settings["quality"] = "draft";
  std::vector<std::string> warnings;
  return run_bake(parse_settings(settings, "test", dir.path(), warnings), BakeOptions{dir / "out", {}, {}});
}


// A room open to the sky on top: floor, four walls, a box inside, and a lamp unless 0.
GltfDocument lit_room(float lamp_intensity, float lamp_range = 0) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {0, -0.5f, 0}, {8, 0, 8});
  append_box(p, idx, {-0.5f, 0, 0}, {0, 4, 8});
  append_box(p, idx, {8, 0, 0}, {8.5f, 4, 8});
  append_box(p, idx, {0, 0, -0.5f}, {8, 4, 0});
  append_box(p, idx, {0, 0, 8}, {8, 4, 8.5f});
  append_box(p, idx, {3, 0, 3}, {4, 1, 4});
  add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx, add_material(doc, "m", {0.6f, 0.5f, 0.4f, 1})));
  if (lamp_intensity > 0)
    add_light(doc, "lamp", "point", {1, 0.8f, 0.6f}, lamp_intensity, {5, 2.5, 5}, {0, 0, 0, 1}, lamp_range);
  return doc;
}

std::vector<std::vector<std::byte>> chunk_files(const TempDir& dir) {
  std::vector<std::byte> mb;
  EXPECT_TRUE(formats::read_file(dir / "out" / formats::kManifestFileName, mb));
  formats::Manifest m;
  EXPECT_TRUE(formats::read_manifest(mb, m));
  std::vector<std::vector<std::byte>> files;
  for (const auto& e : m.chunks) {
    files.emplace_back();
    EXPECT_TRUE(formats::read_file(dir / "out" / e.file_name, files.back()));
  }
  return files;
}

// The largest difference between two bakes' stored SH coefficients, relative to each probe's
// constant term (plus 1e-3); both bakes must store the same probes.
double max_sh_difference(const TempDir& a, const TempDir& b) {
  const auto fa = chunk_files(a), fb = chunk_files(b);
  EXPECT_EQ(fa.size(), fb.size());
  double worst = 0;
  std::size_t probes = 0;
  for (std::size_t c = 0; c < std::min(fa.size(), fb.size()); ++c) {
    formats::ChunkView va, vb;
    EXPECT_TRUE(formats::read_chunk(fa[c], {}, va));
    EXPECT_TRUE(formats::read_chunk(fb[c], {}, vb));
    EXPECT_EQ(va.sh.size(), vb.sh.size());
    for (std::size_t i = 0; i < std::min(va.sh.size(), vb.sh.size()); ++i, ++probes)
      for (int k = 0; k < 27; ++k)
        worst = std::max(worst, double(std::fabs(va.sh[i].coeff[k] - vb.sh[i].coeff[k])) /
                                    (1e-3 + std::fabs(va.sh[i].coeff[k % 3])));
  }
  EXPECT_GT(probes, 0u);
  return worst;
}

}  // namespace

TEST(ProbeLighting, DoublingEveryLightDoublesEveryStoredCoefficientExactly) {
  TempDir a, b;
  const nlohmann::json base = {{"bounces", 2}, {"sh_band4", true}};
  nlohmann::json sa = base, sb = base;
  sa["sky"] = {{"zenith", {0.3, 0.5, 1.0}}, {"horizon", {1.0, 0.9, 0.8}}};
  sb["sky"] = {{"zenith", {0.6, 1.0, 2.0}}, {"horizon", {2.0, 1.8, 1.6}}};
  sa["sun"] = {{"direction", {0.3, 1, 0.2}}, {"illuminance", 3.0}};
  sb["sun"] = {{"direction", {0.3, 1, 0.2}}, {"illuminance", 6.0}};
  bake_in(lit_room(20), a, sa);
  bake_in(lit_room(40), b, sb);
  const auto fa = chunk_files(a), fb = chunk_files(b);
  ASSERT_EQ(fa.size(), fb.size());
  std::size_t compared = 0;
  for (std::size_t c = 0; c < fa.size(); ++c) {
    formats::ChunkView va, vb;
    ASSERT_TRUE(formats::read_chunk(fa[c], {true}, va));
    ASSERT_TRUE(formats::read_chunk(fb[c], {true}, vb));
    ASSERT_EQ(va.sh.size(), vb.sh.size());
    ASSERT_EQ(va.sh.size(), va.probes.size());
    for (std::size_t i = 0; i < va.sh.size(); ++i)
      for (int k = 0; k < 27; ++k) {
        ASSERT_EQ(2.0f * va.sh[i].coeff[k], vb.sh[i].coeff[k])
            << "chunk " << c << " probe " << i << " coefficient " << k;
        ++compared;
      }
    ASSERT_EQ(va.sh_band4.size(), va.probes.size());  // band 4 too, windowed alike
    ASSERT_EQ(vb.sh_band4.size(), vb.probes.size());
    for (std::size_t i = 0; i < va.sh_band4.size(); ++i)
      for (int k = 0; k < 9; ++k)
        ASSERT_EQ(2.0f * va.sh_band4[i].luminance_coeff[k], vb.sh_band4[i].luminance_coeff[k])
            << "chunk " << c << " probe " << i << " band 4 coefficient " << k;
  }
  EXPECT_GT(compared, 1000u);
}

TEST(ProbeLighting, ALightOutOfEveryProbesRangeTouchesNoTexel) {
  TempDir dir;
  GltfDocument doc = lit_room(0);
  add_light(doc, "far", "point", {1, 1, 1}, 100, {200, 2, 200}, {0, 0, 0, 1}, 5);  // 5 m range, far away
  const BakeResult r = bake_in(doc, dir, {{"bounces", 1}, {"probes", {{"refine_near_lights", false}}},
                                          {"bounds", {{"min", {-1, -1, -1}}, {"max", {9, 5, 9}}}}});
  const auto& lighting = pass(r, "lighting");
  EXPECT_EQ(lighting["local_lights"], 1);
  EXPECT_EQ(lighting["texels_lit_by_local_lights"], 0);
  // Culled for every probe in the one pass that lights surfaces.
  EXPECT_EQ(lighting["local_lights_culled"].get<std::size_t>(), r.report["probes"]["kept"].get<std::size_t>());
}

TEST(ProbeLighting, ASceneWithoutLightsRunsNoLightingWork) {
  TempDir dir;
  const BakeResult r = bake_in(probeforge::testing::box_scene(), dir, nlohmann::json::object());
  EXPECT_EQ(pass(r, "capture")["sun_rays"], 0);
  EXPECT_EQ(pass(r, "lighting")["passes"], 0);
  EXPECT_EQ(pass(r, "lighting")["gi_samples"], 0);
  for (const auto& file : chunk_files(dir)) {
    formats::ChunkView v;
    ASSERT_TRUE(formats::read_chunk(file, {true}, v));
    EXPECT_TRUE(v.sh.empty());  // no PROBE_SH section at all
    EXPECT_EQ(v.header.channel_mask & (formats::kChannelSun | formats::kChannelWater | formats::kChannelLocalLights |
                                       formats::kChannelBounces | formats::kChannelSky),
              0u);
  }
}

TEST(ProbeLighting, OpenSkySeenFromFreeSpaceGivesPiL) {
  // A small box and a constant sky: far from the box every probe sees the sky alone, so the
  // sampled irradiance is pi L for any normal (bounces 0: only the sky seen directly).
  TempDir dir;
  bake_in(probeforge::testing::box_scene({30, 30, 30}, {31, 31, 31}), dir,
          {{"sky", {{"color", {0.5, 1.0, 2.0}}}}, {"bounces", 0}, {"bounds", {{"min", {0, 0, 0}}, {"max", {64, 64, 64}}}}});
  runtime::ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({32, 32, 32}, 100);
  const auto snap = world.snapshot();
  const float L[3] = {0.5f, 1.0f, 2.0f};
  for (const std::array<double, 3>& p : {std::array<double, 3>{5, 5, 5}, std::array<double, 3>{60, 10, 50}})
    for (const std::array<float, 3>& n : {std::array<float, 3>{0, 1, 0}, std::array<float, 3>{0, -1, 0},
                                          std::array<float, 3>{0.6f, 0, 0.8f}}) {
      const runtime::IrradianceSample s = runtime::sample_irradiance(*snap, p, n);
      ASSERT_EQ(s.status, runtime::SampleStatus::ok);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.rgb[std::size_t(k)], 3.14159265f * L[k], 0.02f * 3.14159265f * L[k]);
    }
}

// An equirectangular OpenEXR sky, written with OpenEXR the way an artist's tool would.
void write_sky_exr(const std::filesystem::path& path, int w, int h, const std::array<float, 3>& rgb, float bad = 1) {
  std::vector<float> r(std::size_t(w * h), rgb[0]), g(std::size_t(w * h), rgb[1]), b(std::size_t(w * h), rgb[2]);
  r[std::size_t(w * h / 2 + 3)] *= bad;
  Imf::Header header(w, h);
  for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
  Imf::FrameBuffer fb;
  for (auto [name, v] : {std::pair{"R", &r}, std::pair{"G", &g}, std::pair{"B", &b}})
    fb.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v->data()), sizeof(float), sizeof(float) * std::size_t(w)));
  Imf::OutputFile file(path.c_str(), header);
  file.setFrameBuffer(fb);
  file.writePixels(h);
}

TEST(ProbeLighting, ExrSkyOfOneColourBakesLikeThatConstantSky) {
  TempDir a, b;
  write_sky_exr(b / "sky.exr", 64, 32, {0.4f, 0.6f, 1.0f});
  const GltfDocument doc = lit_room(0);
  bake_in(doc, a, {{"sky", {{"color", {0.4, 0.6, 1.0}}}}, {"bounces", 1}});
  bake_in(doc, b, {{"sky", {{"exr", "sky.exr"}}}, {"bounces", 1}});
  EXPECT_LT(max_sh_difference(a, b), 2e-4);
}

TEST(ProbeLighting, BadExrSkiesAreClearErrorsBeforeAnythingIsWritten) {
  TempDir dir;
  write_glb(probeforge::testing::box_scene(), dir / "scene.glb");
  write_sky_exr(dir / "nan.exr", 16, 8, {1, 1, 1}, std::numeric_limits<float>::quiet_NaN());
  write_sky_exr(dir / "negative.exr", 16, 8, {1, 1, 1}, -1);
  formats::write_text_atomic(dir / "text.exr", "not an image\n");
  for (auto [file, message] : {std::pair{"missing.exr", "missing.exr: sky.exr: no such file"},
                               std::pair{"nan.exr", "nan.exr: sky.exr: pixel (3, 4) is not finite"},
                               std::pair{"negative.exr", "negative.exr: sky.exr: pixel (3, 4) is negative"},
                               std::pair{"text.exr", "text.exr: sky.exr: not a readable OpenEXR file"}}) {
    std::vector<std::string> warnings;
    const BakeSettings s =
        parse_settings({{"scene", "scene.glb"}, {"sky", {{"exr", file}}}}, "t.json", dir.path(), warnings);
    try {
      run_bake(s, BakeOptions{dir / "out", {}, {}});
      ADD_FAILURE() << file;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  }
}

TEST(ProbeLighting, IrradianceIsContinuousAcrossLevelTransitionsAndChunkBorders) {
  // A small box on the chunk border at x = 64, in open air: cells refine around it and
  // coarsen away from it (2:1 steps), on both sides of the border. Walking a point across in
  // 1 mm steps, through every transition, irradiance never jumps by more than 1%.
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {63, 0, 63}, {65, 1, 65});
  add_node(doc, "ground", add_triangle_mesh(doc, "ground", p, idx, add_material(doc, "g", {0.5f, 0.5f, 0.5f, 1})));
  const BakeResult r = bake_in(doc, dir,
                               {{"sky", {{"zenith", {0.4, 0.6, 1.0}}, {"horizon", {1.0, 0.9, 0.8}}}},
                                {"sun", {{"direction", {0.4, 1.0, 0.3}}, {"illuminance", 4.0}}},
                                {"bounces", 1},
                                {"bounds", {{"min", {40, -1, 40}}, {"max", {90, 20, 90}}}}});
  EXPECT_GT(pass(r, "lighting")["hanging_probes"].get<int>(), 0);
  runtime::ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({64, 5, 64}, 200);
  const auto snap = world.snapshot();
  for (const std::array<double, 2>& yz : {std::array<double, 2>{1.5, 64.2}, std::array<double, 2>{2.7, 64.9},
                                          std::array<double, 2>{1.3, 66.3}}) {
    double previous = -1, worst = 0;
    std::set<const void*> chunks_crossed;
    std::set<int> levels_crossed;
    for (int step = 0; step <= 36000; ++step) {
      const std::array<double, 3> x{46.0 + step * 0.001, yz[0], yz[1]};
      runtime::ProbeWeightSettings no_visibility;  // free space: PCF would not change a thing
      no_visibility.pcf = false;
      no_visibility.direction_weight = false;
      const runtime::IrradianceSample s = runtime::sample_irradiance(*snap, x, {0, 1, 0}, no_visibility);
      ASSERT_EQ(s.status, runtime::SampleStatus::ok) << x[0];
      if (step % 50 == 0) {
        const runtime::ProbeWeights w = runtime::probe_weights(*snap, x, {0, 0, 0}, no_visibility);
        chunks_crossed.insert(w.chunk);
        levels_crossed.insert(w.chunk->view.cells[w.cell].level);
      }
      const double e = 0.2126 * s.rgb[0] + 0.7152 * s.rgb[1] + 0.0722 * s.rgb[2];
      if (previous > 0) worst = std::max(worst, std::fabs(e - previous) / previous);
      previous = e;
    }
    EXPECT_EQ(chunks_crossed.size(), 2u);  // the walk crossed the chunk border...
    EXPECT_GE(levels_crossed.size(), 2u);  // ...and cells of different sizes
    EXPECT_LT(worst, 0.01) << "at height " << yz[0];
  }
}

TEST(ProbeLighting, HangingProbesTakeNoLightFromCornersBehindAWall) {
  // A closed room as game levels build them (single-sided faces toward the inside, nothing
  // beneath the floor) under an open sky: no light reaches the inside, at any bounce. The
  // floor lies in the upper half of a row of 1 m cells, so the cells under it are 2 m, and
  // the lattice points on their top faces hang on them; being under the floor they are
  // relocated up into the room. The corners of those faces outside the walls stay where they
  // are and see the sky: averaged in, they lit the room (by aggressor's floors, 7 times the
  // reference at bounce 0). Weighted by visibility, they drop out.
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {64.25f, 32.75f, 64.25f}, {69.75f, 35.75f, 69.75f});
  for (std::size_t t = 0; t < idx.size(); t += 3) std::swap(idx[t + 1], idx[t + 2]);  // faces inward
  add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx, add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  const BakeResult r = bake_in(doc, dir,
                               {{"sky", {{"color", {1.0, 1.0, 1.0}}}},
                                {"bounces", 2},
                                {"probes", {{"geometry_margin", 0}}},  // 2 m cells right under the floor
                                {"bounds", {{"min", {56, 24, 56}}, {"max", {78, 44, 78}}}}});
  EXPECT_GT(pass(r, "lighting")["hanging_probes"].get<int>(), 0);
  runtime::ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({67, 34, 67}, 200);
  const auto snap = world.snapshot();
  auto inside = [](const runtime::Vec3& x) {
    return x[0] > 64.25 && x[0] < 69.75 && x[1] > 32.75 && x[1] < 35.75 && x[2] > 64.25 && x[2] < 69.75;
  };
  // The case arises: relocated probes in the room hang on faces with corners outside it,
  // which get no weight.
  const runtime::ProbeSlots slots = runtime::build_probe_slots(*snap);
  int hanging_inside = 0, outside_corners_dropped = 0;
  for (const runtime::HangingProbe& h : slots.hanging) {
    if (!inside(slots.slots[h.slot].position)) continue;
    ++hanging_inside;
    for (std::size_t i = 0; i < h.from.size(); ++i)
      if (!inside(slots.slots[h.from[i]].position)) {
        EXPECT_EQ(h.weight[i], 0.0f);
        ++outside_corners_dropped;
      }
  }
  EXPECT_GT(hanging_inside, 0);
  EXPECT_GT(outside_corners_dropped, 0);
  // Outside, the sky: irradiance pi for a normal facing up.
  const runtime::IrradianceSample out = runtime::sample_irradiance(*snap, {60.5, 38.5, 60.5}, {0, 1, 0}, {});
  ASSERT_GT(out.rgb[1], 1.0f);
  // So the hanging probes in the room read no brighter than the room's other probes (a
  // weighted mean of them), where the outside corners' sky made them three quarters as
  // bright as the outside. Those others the sky reaches only through bounce lookups at the
  // room's edges, at 1% of the outside (5% while lookups also asked the probes under the
  // floor, behind the surface: probe_slots.h).
  std::vector<bool> hangs(slots.slots.size(), false);
  for (const runtime::HangingProbe& h : slots.hanging) hangs[h.slot] = true;
  float brightest[2] = {0, 0};  // not hanging, hanging
  for (const auto& [chunk, of] : slots.slot_of_probe)
    for (std::size_t i = 0; i < of.size(); ++i) {
      if (!inside(slots.slots[of[i]].position)) continue;
      const runtime::Sh9Rgb sh = runtime::decode_sh(chunk->view.sh[i]);
      for (const std::array<float, 3>& n :
           {std::array<float, 3>{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}) {
        const std::array<float, 3> e = runtime::sh_irradiance(sh, n);
        float& b = brightest[hangs[of[i]] ? 1 : 0];
        b = std::max({b, e[0], e[1], e[2]});
      }
    }
  std::printf("brightest probe in the room: %.4f hanging, %.4f not; outside %.4f\n", brightest[1], brightest[0],
              out.rgb[1]);
  EXPECT_LT(brightest[0], 0.02f * out.rgb[1]);
  EXPECT_LE(brightest[1], brightest[0] * 1.0001f);  // float rounding of the mean
}

TEST(ProbeLighting, IrradianceMapAndDominantLightOnlyWhenAskedFor) {
  for (bool asked : {false, true}) {
    TempDir dir;
    nlohmann::json s = {{"sky", {{"color", {0.2, 0.3, 0.4}}}}, {"sun", {{"direction", {0.2, 1, 0.1}}, {"illuminance", 3}}}};
    if (asked) {
      s["irradiance_map"] = true;
      s["dominant_light"] = true;
    }
    bake_in(lit_room(10), dir, s);
    std::size_t checked = 0;
    for (const auto& file : chunk_files(dir)) {
      formats::ChunkView v;
      ASSERT_TRUE(formats::read_chunk(file, {true}, v));
      EXPECT_EQ(v.irradiance.size(), asked ? v.probes.size() : 0u);
      EXPECT_EQ(v.dominant_light.size(), asked ? v.probes.size() : 0u);
      EXPECT_EQ((v.header.channel_mask & formats::kChannelIrradianceMap) != 0, asked);
      EXPECT_EQ((v.header.channel_mask & formats::kChannelDominantLight) != 0, asked);
      // The maps are convolved from the texels, the SH projected from the same texels. Over
      // all normals, E integrates to pi times the radiance's integral, which the SH's first
      // coefficient holds exactly (L00 / Y00): they agree to the map's quadrature (< 1%).
      // Texel by texel they differ by L2's truncation (a few % with this room's lamp).
      const runtime::OctahedralProjection& proj = runtime::octahedral_projection(16);
      for (std::size_t i = 0; i < v.irradiance.size(); i += 7) {
        const runtime::Sh9Rgb sh = runtime::decode_sh(v.sh[i]);
        std::array<double, 3> integral{0, 0, 0};
        for (int t = 0; t < 256; ++t)
          for (int k = 0; k < 3; ++k)
            integral[std::size_t(k)] += formats::half_to_float(v.irradiance[i].rgb_half[t * 3 + k]) * proj.solid_angle[std::size_t(t)];
        for (int k = 0; k < 3; ++k) {
          const double expected = runtime::kPi * sh.c[0][std::size_t(k)] / 0.282094792;
          EXPECT_NEAR(integral[std::size_t(k)], expected, 0.01 * expected + 1e-6);
        }
        for (int t = 0; t < 256; t += 13) {
          const auto d = formats::octahedral_decode(formats::octahedral_coord(float(t % 16) + 0.5f, float(t / 16) + 0.5f, 16));
          const auto e = runtime::sh_irradiance(sh, d);
          for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(formats::half_to_float(v.irradiance[i].rgb_half[t * 3 + k]), e[std::size_t(k)],
                        0.06f * e[std::size_t(k)] + 1e-4f);
          ++checked;
        }
        const auto& dl = v.dominant_light[i];
        EXPECT_NEAR(dl.direction[0] * dl.direction[0] + dl.direction[1] * dl.direction[1] + dl.direction[2] * dl.direction[2], 1.0f, 1e-4f);
      }
    }
    if (asked) {
      EXPECT_GT(checked, 0u);
    }
  }
}

// Band 4 (settings sh_band4): written only when asked for, one element a probe, and read by
// the sampler only when its settings ask (on every path), never negative. (That it
// brings the irradiance closer to the texels' exact convolution is
// ShBand4.BringsTheIrradianceOfTexelsCloserToTheirExactConvolution; that it doubles with
// the light, DoublingEveryLightDoublesEveryStoredCoefficientExactly.)
TEST(ProbeLighting, BandFourOnlyWhenAskedForAndReadOnlyWhenAsked) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-8, -0.2f, -8}, {8, 0, 8});
  append_box(p, idx, {7.8f, 0, 7.8f}, {8, 4, 8});  // a post: the scene, and its probes, 4 m tall
  add_node(doc, "floor", add_triangle_mesh(doc, "floor", p, idx, add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  add_light(doc, "lamp", "point", {1, 0.9f, 0.8f}, 10.0f, {0, 0.4f, 0});
  for (bool asked : {false, true}) {
    TempDir dir;
    const BakeResult r = bake_in(doc, dir, {{"bounces", 1}, {"sh_band4", asked}});
    EXPECT_EQ(r.report["output"]["sampling_bytes_per_probe"].get<std::size_t>(),
              sizeof(formats::Probe) + sizeof(formats::ProbeDepth) + sizeof(formats::ProbeSh) +
                  (asked ? sizeof(formats::ProbeShBand4) : 0));
    std::size_t probes = 0, nonzero = 0;
    for (const auto& file : chunk_files(dir)) {
      formats::ChunkView v;
      ASSERT_TRUE(formats::read_chunk(file, {true}, v));
      EXPECT_EQ(v.sh_band4.size(), asked ? v.probes.size() : 0u);
      probes += v.probes.size();
      for (const formats::ProbeShBand4& b : v.sh_band4)
        nonzero +=
            std::any_of(std::begin(b.luminance_coeff), std::end(b.luminance_coeff), [](float c) { return c != 0; });
    }
    if (asked) {
      EXPECT_GT(nonzero, probes / 4);
    }
    runtime::ProbeWorld world;
    ASSERT_TRUE(world.open(dir / "out"));
    world.stream_around({0, 1, 0}, 100);
    const auto snap = world.snapshot();
    runtime::ProbeWeightSettings with4, without4;
    without4.sh_band4 = false;
    EXPECT_TRUE(with4.sh_band4);  // read by default where the bake wrote it
    EXPECT_EQ(runtime::sampler_path_used(with4), runtime::sampler_path_used(without4));  // the fused paths read it too
    int differ = 0;
    for (double x : {-3.0, -1.0, 1.5, 3.5})
      for (const std::array<float, 3>& n :
           {std::array<float, 3>{0, 1, 0}, std::array<float, 3>{1, 0, 0}, std::array<float, 3>{0, -1, 0}}) {
        const auto a = runtime::sample_irradiance(*snap, {x, 1.3, 0.7}, n, without4);
        const auto b = runtime::sample_irradiance(*snap, {x, 1.3, 0.7}, n, with4);
        EXPECT_EQ(a.status, b.status);
        for (float c : b.rgb) EXPECT_GE(c, 0.0f);
        differ += a.rgb != b.rgb;
      }
    if (asked) {
      EXPECT_GT(differ, 6);
    } else {
      EXPECT_EQ(differ, 0);  // without the section, the SH alone, bit for bit
    }
  }
}

TEST(ProbeLighting, FurnaceBouncesConvergeAsAGeometricSeries) {
  // A closed room (inner faces towards the room) of albedo a with a small skylight: light
  // enters once, then every bounce returns about a times the previous one (minus what leaves
  // through the skylight). So the increments E(N) - E(N - 1) shrink by a factor close to a.
  // That holds for the room, not exactly at one point: the reference path tracer's own
  // ratios at this point are 0.37 and 0.71 (4M paths), as the first bounces' light spreads
  // out from under the skylight. The bound tests the bounce loop at mean hits; bounce
  // factors (bounce_gather.h), measured once at the last pass, move these ratios to 0.51
  // and 0.57, so they are off here.
  const float a = 0.5f;
  std::vector<double> e;
  for (int bounces = 0; bounces <= 3; ++bounces) {
    TempDir dir;
    GltfDocument doc = make_gltf_document();
    std::vector<Vec3f> p;
    std::vector<std::uint32_t> idx;
    append_box(p, idx, {-1, -1, -1}, {9, 0, 9});   // floor
    append_box(p, idx, {-1, 8, -1}, {3.5f, 9, 9}); // ceiling around a 1 x 1 m skylight
    append_box(p, idx, {4.5f, 8, -1}, {9, 9, 9});
    append_box(p, idx, {3.5f, 8, -1}, {4.5f, 9, 3.5f});
    append_box(p, idx, {3.5f, 8, 4.5f}, {4.5f, 9, 9});
    append_box(p, idx, {-1, 0, -1}, {0, 8, 9});    // walls
    append_box(p, idx, {8, 0, -1}, {9, 8, 9});
    append_box(p, idx, {0, 0, -1}, {8, 8, 0});
    append_box(p, idx, {0, 0, 8}, {8, 8, 9});
    add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx, add_material(doc, "grey", {a, a, a, 1})));
    bake_in(doc, dir,
            {{"sky", {{"color", {1, 1, 1}}}},
             {"bounces", bounces},
             {"quality", "default"},
             {"bounce_gather_rays_per_texel", 0}});
    runtime::ProbeWorld world;
    ASSERT_TRUE(world.open(dir / "out"));
    world.stream_around({4, 4, 4}, 100);
    // Irradiance on the floor's upward side near a corner, away from the skylight's direct view.
    const runtime::IrradianceSample s = runtime::sample_irradiance(*world.snapshot(), {1.5, 0.3, 1.5}, {1, 0, 0});
    ASSERT_NE(s.status, runtime::SampleStatus::outside);
    e.push_back(0.2126 * s.rgb[0] + 0.7152 * s.rgb[1] + 0.0722 * s.rgb[2]);
  }
  for (std::size_t k = 1; k < e.size(); ++k) EXPECT_GT(e[k], e[k - 1]) << "bounce " << k;
  for (std::size_t k = 0; k < e.size(); ++k) std::printf("furnace: bounces %zu irradiance %.5f\n", k, e[k]);
  for (std::size_t k = 2; k < e.size(); ++k) {
    const double ratio = (e[k] - e[k - 1]) / (e[k - 1] - e[k - 2]);
    EXPECT_GT(ratio, 0.5 * a) << "bounce " << k;
    EXPECT_LT(ratio, 1.1 * a) << "bounce " << k;
  }
}

TEST(ProbeLighting, LightDoesNotLeakThroughAFiveCentimetreWall) {
  // A closed 10 x 3 x 6 m room split at x = 5 by a 5 cm wall, a lamp in the -X half. Ten
  // centimetres from the wall on the dark side, with every normal (the wall-facing one
  // included), irradiance stays under 5% of the lit side's at the mirror point, with either
  // shadow method. Unshadowed, the lamp lights the dark room's walls and the test fails.
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-0.2f, -0.2f, -0.2f}, {10.2f, 0, 6.2f});  // floor
  append_box(p, idx, {-0.2f, 3, -0.2f}, {10.2f, 3.2f, 6.2f});   // ceiling
  append_box(p, idx, {-0.2f, 0, -0.2f}, {0, 3, 6.2f});
  append_box(p, idx, {10, 0, -0.2f}, {10.2f, 3, 6.2f});
  append_box(p, idx, {0, 0, -0.2f}, {10, 3, 0});
  append_box(p, idx, {0, 0, 6}, {10, 3, 6.2f});
  append_box(p, idx, {5, 0, 0}, {5.05f, 3, 6});  // the thin wall
  add_node(doc, "rooms", add_triangle_mesh(doc, "rooms", p, idx, add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 40.0f, {2, 2.5, 3});
  auto dark_over_lit = [&](const std::string& shadows) {
    TempDir dir;
    const BakeResult r = bake_in(doc, dir, {{"bounces", 2}, {"local_light_shadows", shadows}});
    EXPECT_EQ(pass(r, "lighting")["texels_shadowed_from_local_lights"].get<std::uint64_t>() > 0, shadows != "none");
    EXPECT_EQ(pass(r, "capture")["light_shadow_rays"].get<std::uint64_t>() > 0, shadows == "rays");
    runtime::ProbeWorld world;
    EXPECT_TRUE(world.open(dir / "out"));
    world.stream_around({5, 1.5, 3}, 100);
    const auto snap = world.snapshot();
    double worst = 0;
    for (double y : {0.5, 1.5, 2.5})
      for (double z : {1.0, 3.0, 5.0})
        for (const std::array<float, 3>& n : {std::array<float, 3>{-1, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0},
                                               {0, 0, 1}, {0, 0, -1}}) {
          const auto lit = runtime::sample_irradiance(*snap, {4.9, y, z}, n);
          const auto dark = runtime::sample_irradiance(*snap, {5.15, y, z}, n);
          const double l = lit.rgb[0] + lit.rgb[1] + lit.rgb[2], d = dark.rgb[0] + dark.rgb[1] + dark.rgb[2];
          EXPECT_GT(l, 0) << y << " " << z;
          if (l > 0) worst = std::max(worst, d / l);
        }
    return worst;
  };
  const double rays = dark_over_lit("rays"), depth = dark_over_lit("depth"), none = dark_over_lit("none");
  std::printf("dark side / lit side, worst: rays %.4f, depth %.4f, none %.4f\n", rays, depth, none);
  EXPECT_LT(rays, 0.05);
  EXPECT_LT(depth, 0.05);
  EXPECT_GT(none, 0.05);
}

namespace {

using PointsWithNormals = std::vector<std::pair<Vec3d, Vec3f>>;

// The path-traced reference (red channel) at each point of the scene in doc.
// `light_keys`: settings for lights that are not in the scene (a sun, a sky).
std::vector<double> reference_at(const GltfDocument& doc, const PointsWithNormals& points, int bounces, int paths,
                                 const nlohmann::json& light_keys = nlohmann::json::object()) {
  TempDir scene_dir;
  write_glb(doc, scene_dir / "scene.glb");
  std::vector<std::string> warnings;
  nlohmann::json keys = light_keys;
  keys["scene"] = (scene_dir / "scene.glb").string();
  keys["bounces"] = bounces;
  const BakeSettings settings = parse_settings(keys, "test", scene_dir.path(), warnings);
  const Scene scene = import_scene_file(settings.scene);
  const RayScene rays(scene);
  const runtime::LightSet lights = collect_lights(scene, settings);
  ReferenceOptions ro;
  ro.paths = paths;
  ro.bounces = bounces;
  std::vector<double> reference;
  for (std::size_t i = 0; i < points.size(); ++i) {
    ro.seed = i + 1;
    reference.push_back(reference_irradiance(rays, lights, points[i].first, points[i].second, ro)[0]);
  }
  return reference;
}

// The median relative error against `reference` of a bake of doc with `settings`, sampled
// at the points through libruntime.
double median_sampled_error(const GltfDocument& doc, const nlohmann::json& settings, const PointsWithNormals& points,
                            const std::vector<double>& reference, const runtime::Vec3& stream_at) {
  TempDir dir;
  bake_in(doc, dir, settings);
  runtime::ProbeWorld world;
  EXPECT_TRUE(world.open(dir / "out"));
  world.stream_around(stream_at, 100);
  const auto snap = world.snapshot();
  std::vector<double> errors;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& [x, n] = points[i];
    const double e = runtime::sample_irradiance(*snap, x, {n[0], n[1], n[2]}).rgb[0];
    errors.push_back(std::fabs(e - reference[i]) / reference[i]);
  }
  std::nth_element(errors.begin(), errors.begin() + std::ptrdiff_t(errors.size() / 2), errors.end());
  return errors[errors.size() / 2];
}

// Bounces 1, default quality, against the path-traced reference at the points: the median
// error with the default 256 photons a lamp is small and at most half that without them.
void expect_lamp_photons_cut_the_error(const GltfDocument& doc, const PointsWithNormals& points,
                                       const runtime::Vec3& stream_at) {
  const std::vector<double> reference = reference_at(doc, points, 1, 4096);
  auto median_error = [&](int photons) {
    return median_sampled_error(doc, {{"bounces", 1}, {"quality", "default"}, {"capture", {{"lamp_photons", photons}}}}, points,
                                reference, stream_at);
  };
  const double without = median_error(0), with = median_error(256);
  std::printf("median relative error: G-buffer rays only %.3f, with lamp photons %.3f\n", without, with);
  EXPECT_LT(with, 0.5 * without);
  EXPECT_LT(with, 0.3);
}

}  // namespace

TEST(ProbeLighting, ALampAroundACornerLightsTheWallsTheProbesSee) {
  // A closed 8 x 3 x 8 m room, half split by a wall at x = 4 from z = 0 to 5; the lamp is
  // in the -X half by the opening. Probes in the +X half see walls the lamp lights through
  // the opening, but not the lamp: their depth maps count what they cannot see as solid and
  // read too dark, the bake's shadow rays do not. Against the path-traced reference at
  // points in the +X half, the rays' error is at most half the depth test's, and small.
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-0.2f, -0.2f, -0.2f}, {8.2f, 0, 8.2f});
  append_box(p, idx, {-0.2f, 3, -0.2f}, {8.2f, 3.2f, 8.2f});
  append_box(p, idx, {-0.2f, 0, -0.2f}, {0, 3, 8.2f});
  append_box(p, idx, {8, 0, -0.2f}, {8.2f, 3, 8.2f});
  append_box(p, idx, {0, 0, -0.2f}, {8, 3, 0});
  append_box(p, idx, {0, 0, 8}, {8, 3, 8.2f});
  append_box(p, idx, {4, 0, 0}, {4.1f, 3, 5});
  add_node(doc, "rooms", add_triangle_mesh(doc, "rooms", p, idx, add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 40.0f, {2, 2.5, 6.5});
  PointsWithNormals points;
  for (double x : {5.0, 6.5})
    for (double z : {1.0, 2.5, 4.0})
      for (const Vec3f& n : {Vec3f{0, 1, 0}, Vec3f{1, 0, 0}, Vec3f{-1, 0, 0}, Vec3f{0, 0, 1}}) points.push_back({{x, 1.5, z}, n});
  const std::vector<double> reference = reference_at(doc, points, 1, 16384);
  auto median_error = [&](const std::string& shadows) {
    return median_sampled_error(doc, {{"bounces", 1}, {"local_light_shadows", shadows}, {"quality", "default"}}, points,
                                reference, {4, 1.5, 4});
  };
  const double by_rays = median_error("rays"), by_depth = median_error("depth");
  std::printf("median relative error: rays %.3f, depth %.3f\n", by_rays, by_depth);
  EXPECT_LT(by_rays, 0.5 * by_depth);
  EXPECT_LT(by_rays, 0.2);
}

namespace {

// A 24 x 24 m floor in the open, nothing above it.
GltfDocument open_floor() {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-12, -0.5f, -12}, {12, 0, 12});
  add_node(doc, "floor", add_triangle_mesh(doc, "floor", p, idx, add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1})));
  return doc;
}

// A box-light node: [-1, 1]^3 scaled by `half`, at `center`, light travelling along -Z
// turned to straight down (a quarter turn about X), with a proxy mesh that must not be baked.
int add_box_light(GltfDocument& doc, const Vec3d& center, const Vec3d& half, const nlohmann::json& box_light) {
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-1, -1, -1}, {1, 1, 1});
  const int node = add_node(doc, "box_light", add_triangle_mesh(doc, "proxy", p, idx), center, -1,
                            {{"box_light", box_light}});
  const double s = std::sqrt(0.5);
  doc.json["nodes"][std::size_t(node)]["rotation"] = {-s, 0, 0, s};  // -Z -> -Y
  doc.json["nodes"][std::size_t(node)]["scale"] = {half[0], half[2], half[1]};  // local Z becomes world Y
  return node;
}

}  // namespace

TEST(ProbeLighting, ABoxLightOverTheWholeSceneBakesLikeTheSameSun) {
  // On an open floor nothing shadows anything: a box light filling the scene, shining
  // straight down with irradiance 3, gives the probes what a sun overhead of 3 gives.
  // Probes that see the floor's sides are removed: a texel holding hits on its top and a
  // side is lit by the sun at its hits' own cosines (the capture's sun visibility), by a box
  // light at the texel's mean normal, and the two differ there by design.
  TempDir a, b;
  const GltfDocument sun_doc = open_floor();
  GltfDocument box_doc = open_floor();
  add_box_light(box_doc, {0, 5, 0}, {30, 30, 30}, {{"irradiance", 3.0}, {"color", {1.0, 0.5, 0.25}}});
  const nlohmann::json off_the_sides = {{{"min", {-99, -99, -99}}, {"max", {-11.5, 99, 99}}},
                                        {{"min", {11.5, -99, -99}}, {"max", {99, 99, 99}}},
                                        {{"min", {-99, -99, -99}}, {"max", {99, 99, -11.5}}},
                                        {{"min", {-99, -99, 11.5}}, {"max", {99, 99, 99}}},
                                        {{"min", {-99, -99, -99}}, {"max", {99, -0.01, 99}}}};
  const BakeResult rs = bake_in(sun_doc, a, {{"sun", {{"direction", {0, 1, 0}}, {"illuminance", 3.0}, {"color", {1.0, 0.5, 0.25}}}},
                                             {"bounces", 1}, {"kill_volumes", off_the_sides}});
  const BakeResult rb = bake_in(box_doc, b, {{"bounces", 1}, {"kill_volumes", off_the_sides}});
  // The proxy cube was not baked: both scenes have the floor's 12 triangles only.
  EXPECT_EQ(rs.report["scene"]["triangles"], rb.report["scene"]["triangles"]);
  EXPECT_LT(max_sh_difference(a, b), 2e-4);
  EXPECT_GT(pass(rb, "lighting")["texels_lit_by_local_lights"].get<std::uint64_t>(), 0u);
}

// A 2 m block on the open floor under a low sun from +X: its top takes the sun at cos 0.36,
// its +X face at 0.93, the floor at 0.36, the other faces none. A texel whose hits lie on two
// of those surfaces was lit at its mean normal's cosine (between them, so wrong for both)
// times the fraction of hits that see the sun; now by its hits' own mean (the capture's
// sun visibility, FORMAT.md). Points around the block facing it, bounces 1, against the
// path-traced reference: median error 0.12 before, 0.07 now.
TEST(ProbeLighting, TheSunLightsATexelAtItsHitsOwnCosines) {
  GltfDocument doc = open_floor();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-1, 0, -1}, {1, 2, 1});
  add_node(doc, "block", add_triangle_mesh(doc, "block", p, idx, add_material(doc, "b", {0.7f, 0.7f, 0.7f, 1})));
  const nlohmann::json settings = {{"sun", {{"direction", {2.6, 1, 0}}, {"illuminance", 3.0}}}, {"bounces", 1}, {"quality", "default"}};
  PointsWithNormals points;
  for (double y : {0.6, 1.4, 2.6})
    for (double a = 0.2; a < 6.2; a += 0.7) {
      const Vec3d x{2.3 * std::cos(a), y, 2.3 * std::sin(a)};
      const double len = std::hypot(x[0], x[2]);
      points.push_back({x, Vec3f{float(-x[0] / len), 0, float(-x[2] / len)}});
    }
  const std::vector<double> reference = reference_at(doc, points, 1, 4096, {{"sun", settings["sun"]}});
  const double error = median_sampled_error(doc, settings, points, reference, {0, 1, 0});
  std::printf("median relative error %.3f\n", error);
  EXPECT_LT(error, 0.1);
}

TEST(ProbeLighting, BadBoxLightExtrasNameTheNode) {
  for (const auto& [extras, message] :
       {std::pair{nlohmann::json{{"color", {1, 1, 1}}}, "node 1 'box_light': extras.box_light: needs a number \"irradiance\""},
        std::pair{nlohmann::json{{"irradiance", -2}}, "node 1 'box_light': extras.box_light: irradiance must be a number"},
        std::pair{nlohmann::json{{"irradiance", 1}, {"color", {1, "red", 1}}}, "node 1 'box_light': extras.box_light: color must be"}}) {
    TempDir dir;
    GltfDocument doc = open_floor();
    add_box_light(doc, {0, 5, 0}, {3, 3, 3}, extras);
    try {
      bake_in(doc, dir, {});
      ADD_FAILURE() << message;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  }
}

TEST(ProbeLighting, AGiOnlyAreaLightReachesTheProbesButNoSurfaceDirectly) {
  // A 4 x 4 m ceiling panel at y = 6 over the open floor, facing down. With bounces 0 the
  // probes under its centre hold the panel's SH as a dense quadrature gives it (then de-ringed, as
  // every probe is): within 2% facing up. No surface is lit by the panel directly, so
  // facing down the probes see only the panel's own L2 tail; with bounces 1 the floor is
  // lit through the probes and they see it.
  auto bake_with = [&](int bounces, TempDir& dir) {
    return bake_in(open_floor(), dir,
                   {{"bounces", bounces},
                    {"bounds", {{"min", {-12, -1, -12}}, {"max", {12, 8, 12}}}},
                    {"area_lights", {{{"center", {0, 6, 0}}, {"size", {4, 4}}, {"radiance", {5, 5, 5}},
                                      {"rotation", {-std::sqrt(0.5), 0, 0, std::sqrt(0.5)}}}}}});
  };
  auto quadrature_sh = [](const std::array<double, 3>& x) {
    runtime::Sh9Rgb sh;
    const int n = 256;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double d[3] = {-2 + 4.0 * (i + 0.5) / n - x[0], 6 - x[1], -2 + 4.0 * (j + 0.5) / n - x[2]};
        const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2], r = std::sqrt(r2);
        const float e = float(5.0 * (16.0 / (n * n)) * (d[1] / r) / r2);
        runtime::sh_add_directional(sh, {float(d[0] / r), float(d[1] / r), float(d[2] / r)}, {e, e, e});
      }
    runtime::sh_dering(sh);
    return sh;
  };
  TempDir d0, d1;
  const BakeResult r0 = bake_with(0, d0);
  bake_with(1, d1);
  EXPECT_NE(r0.report["plan"].dump().find("1 GI-only area light in the settings"), std::string::npos);
  std::map<std::array<std::int32_t, 3>, double> down0;
  for (TempDir* dir : {&d0, &d1}) {
    int checked = 0;
    for (const auto& file : chunk_files(*dir)) {
      formats::ChunkView v;
      ASSERT_TRUE(formats::read_chunk(file, {}, v));
      const double cell_m = 64.0 / double(1u << v.info.lattice_depth);
      for (std::size_t i = 0; i < v.probes.size(); ++i) {
        const formats::Probe& p = v.probes[i];
        const std::array<double, 3> x{cell_m * p.lattice[0] + p.offset_m[0], cell_m * p.lattice[1] + p.offset_m[1],
                                      cell_m * p.lattice[2] + p.offset_m[2]};
        // The column under the panel's centre: off it, a probe on the face of a coarser cell
        // takes the mean of that face's corners (the seam-free constraint), not its own light.
        if (std::fabs(x[0]) > 1e-3 || std::fabs(x[2]) > 1e-3 || x[1] < 0.5 || x[1] > 5) continue;
        const runtime::Sh9Rgb sh = runtime::decode_sh(v.sh[i]);
        const double down = runtime::sh_irradiance(sh, {0, -1, 0})[0];
        if (dir == &d0) {
          const double expect = runtime::sh_irradiance(quadrature_sh(x), {0, 1, 0})[0];
          EXPECT_NEAR(runtime::sh_irradiance(sh, {0, 1, 0})[0], expect, 0.02 * expect) << x[0] << "," << x[1] << "," << x[2];
          down0[{p.lattice[0], p.lattice[1], p.lattice[2]}] = down;
        } else {
          EXPECT_GT(down, 3 * down0.at({p.lattice[0], p.lattice[1], p.lattice[2]}) + 0.1);
        }
        ++checked;
      }
    }
    EXPECT_GT(checked, 2);
  }
}

TEST(ProbeLighting, AreaLightSettingsAreChecked) {
  TempDir dir;
  std::vector<std::string> warnings;
  for (const auto& [v, message] :
       {std::pair{nlohmann::json::array({{{"center", {0, 1, 0}}, {"size", {1, 1}}}}), "area_lights[0]: needs \"center\", \"size\" and \"radiance\""},
        std::pair{nlohmann::json::array({{{"center", {0, 1, 0}}, {"size", {0, 1}}, {"radiance", {1, 1, 1}}}}), "area_lights[0].size: must be two positive numbers"},
        std::pair{nlohmann::json::array({{{"center", {0, 1, 0}}, {"size", {1, 1}}, {"radiance", {1, -1, 1}}}}), "area_lights[0].radiance: must be an array of 3 non-negative"},
        std::pair{nlohmann::json{{"center", {0, 1, 0}}}, "area_lights: must be an array"}}) {
    try {
      parse_settings({{"scene", "s.glb"}, {"area_lights", v}}, "t.json", dir.path(), warnings);
      ADD_FAILURE() << message;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

// A lamp 3 cm above a floor lights a hot spot that a probe a few metres away meets with a
// ray or two of its G-buffer, if at all: without photons most probes read the lamp's light
// too dark and a few far too bright (median error 57% here). With photons (lamp_photons.h)
// the baked irradiance at free-space points 3 to 6 m from the lamp reads 0.76 to 0.93 of the
// path-traced reference (median error 21%), at every point and both at the default and the
// reference quality: what remains is steady, not noise (README, "Accuracy against time").
TEST(ProbeLighting, LampPhotonsFindTheHotSpotOfALampByAFloor) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-12, -0.2f, -12}, {12, 0, 12});
  append_box(p, idx, {11.8f, 0, 11.8f}, {12, 4, 12});  // a post in a corner: the scene (and its probes) 4 m tall
  add_node(doc, "floor", add_triangle_mesh(doc, "floor", p, idx, add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 5.0f, {0, 0.03f, 0});
  PointsWithNormals points;
  for (double angle = 0.3; angle < 6.2; angle += 0.75)
    for (double r : {3.3, 4.7, 6.1})
      points.push_back({{r * std::cos(angle), 1.6, r * std::sin(angle)}, Vec3f{0, -1, 0}});
  expect_lamp_photons_cut_the_error(doc, points, {0, 1, 0});
}

// A screen 8 m away with a 5 cm slit, and 22 m behind it a wall with a lamp 30 cm in front:
// points facing the screen in line with the slit (and the probes there) see the lamp's hot
// spot through it and little else (bounces 1; the screen's near side is unlit). A G-buffer
// texel spans about 1.8 m of the screen, so most texels' 16 rays all hit the screen and
// none the far wall; the photons on the hot spot still reach the probes through the slit by
// their shadow rays (median error 0.65 without photons, 0.17 with). With the photons cut at
// 1.25 x the farthest hit of their texel, as the capture once did, this test fails.
TEST(ProbeLighting, LampPhotonsReachAHotSpotSeenThroughAGap) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-2, -0.2f, -6}, {32, 0, 6});
  append_box(p, idx, {8, 0, -6}, {8.2f, 4, -0.025f});
  append_box(p, idx, {8, 0, 0.025f}, {8.2f, 4, 6});
  append_box(p, idx, {30, 0, -6}, {30.2f, 4, 6});
  add_node(doc, "walls", add_triangle_mesh(doc, "walls", p, idx, add_material(doc, "m", {0.8f, 0.8f, 0.8f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 20.0f, {29.7f, 1.5f, 0});
  PointsWithNormals points;
  for (double x : {1.5, 3.0, 4.5})  // in line with the slit: a point 0.3 m aside sees the far wall 1 m off the spot
    for (double y : {1.0, 1.5, 2.0, 2.5}) points.push_back({{x, y, 0.0}, Vec3f{1, 0, 0}});
  expect_lamp_photons_cut_the_error(doc, points, {3, 1.5, 0});
}

TEST(ProbeLighting, BounceGatherReadsTheLightOfFarSurfacesAtTheirOwnHits) {
  // A closed hall 32 m long, 4 m wide and 3 m tall with a lamp by a side wall at its far end.
  // Seen from the near end, a G-buffer texel of the far end spans metres of wall and floor
  // whose second bounce comes mostly from the patch by the lamp: read at the texel's mean hit
  // it is the light of a typical point of that end, not their mean. Points at the near end
  // facing the far one, bounces 2, against the path-traced reference.
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-0.2f, -0.2f, -0.2f}, {32.2f, 0, 4.2f});
  append_box(p, idx, {-0.2f, 3, -0.2f}, {32.2f, 3.2f, 4.2f});
  append_box(p, idx, {-0.2f, 0, -0.2f}, {0, 3, 4.2f});
  append_box(p, idx, {32, 0, -0.2f}, {32.2f, 3, 4.2f});
  append_box(p, idx, {0, 0, -0.2f}, {32, 3, 0});
  append_box(p, idx, {0, 0, 4}, {32, 3, 4.2f});
  add_node(doc, "hall", add_triangle_mesh(doc, "hall", p, idx, add_material(doc, "m", {0.8f, 0.8f, 0.8f, 1})));
  add_light(doc, "lamp", "point", {1, 1, 1}, 20.0f, {30.5, 1.5, 0.15});
  PointsWithNormals points;
  for (double x : {1.5, 3.5})
    for (double y : {1.0, 2.0})
      for (double z : {1.0, 2.0, 3.0}) points.push_back({{x, y, z}, Vec3f{1, 0, 0}});
  const std::vector<double> reference = reference_at(doc, points, 2, 16384);
  auto median_error = [&](int gather) {
    return median_sampled_error(doc, {{"bounces", 2}, {"quality", "default"}, {"bounce_gather_rays_per_texel", gather}},
                                points, reference, {16, 1.5, 2});
  };
  const double mean_hit = median_error(0), gathered = median_error(9);
  std::printf("median relative error: mean hit %.3f, gathered at 9 hits %.3f\n", mean_hit, gathered);
  EXPECT_LT(gathered, 0.5 * mean_hit);
  EXPECT_LT(gathered, 0.15);
}

// A roof ridge 8 m below the points, its two faces at 45 degrees, the sun low (15 degrees)
// on one side: a G-buffer texel across the crest spans a lit face and a face turned away,
// and its mean normal points up, at a cosine of 0.26 to the sun where the lit face's is 0.87.
// Lit through that mean normal (the G-buffer's sun_visibility, clamped at 1) the texel got
// 0.26 where its hits' own mean is 0.43; PROBE_SUN_LIGHT keeps the mean. Bounces 1, read
// through the irradiance maps (no L2 truncation) at probes of a uniform lattice (no
// interpolation, no hanging probes), the high preset (64 rays a texel: a crest texel's
// share of each face is its rays'), against the path-traced reference.
TEST(ProbeLighting, SunLightOfATexelAcrossARidgeIsItsHitsOwnMean) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  auto quad = [&](Vec3f a, Vec3f b, Vec3f c, Vec3f d, Vec3f outward) {
    const Vec3f u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3f n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const bool flip = n[0] * outward[0] + n[1] * outward[1] + n[2] * outward[2] < 0;
    const std::uint32_t base = std::uint32_t(p.size());
    for (const Vec3f& q : {a, b, c, d}) p.push_back(q);
    const std::uint32_t keep[6] = {0, 1, 2, 0, 2, 3}, flipped[6] = {0, 2, 1, 0, 3, 2};
    for (int k = 0; k < 6; ++k) idx.push_back(base + (flip ? flipped : keep)[k]);
  };
  // The crest at x = 1.3 m, off the probes' lattice: a probe right above a crest sees each
  // face in texels of its own (the octahedral map's texel edges run along that plane).
  quad({1.8f, 0, -10}, {1.3f, 0.5f, -10}, {1.3f, 0.5f, 10}, {1.8f, 0, 10}, {1, 1, 0});   // lit face
  quad({0.8f, 0, -10}, {1.3f, 0.5f, -10}, {1.3f, 0.5f, 10}, {0.8f, 0, 10}, {-1, 1, 0});  // turned away
  add_node(doc, "ridge", add_triangle_mesh(doc, "ridge", p, idx, add_material(doc, "m", {0.8f, 0.8f, 0.8f, 1})));
  const nlohmann::json sun = {{"sun", {{"direction", {0.966, 0.259, 0.0}}, {"illuminance", 3.0}}}};
  PointsWithNormals points;
  for (double x : {-2.0, 0.0, 2.0, 4.0})  // at probes of a uniform 2 m lattice: read alone
    for (double z : {-4.0, 0.0, 4.0}) points.push_back({{x, 8.0, z}, Vec3f{0, -1, 0}});
  const std::vector<double> reference = reference_at(doc, points, 1, 16384, sun);
  TempDir dir;
  nlohmann::json settings = sun;
  settings["bounces"] = 1;
  settings["quality"] = "high";
  settings["irradiance_map"] = true;
  settings["bounds"] = {{"min", {-10, -1, -10}}, {"max", {10, 9, 10}}};
  settings["probes"] = {{"min_spacing", 2.0}, {"filler_spacing", 2.0}};
  bake_in(doc, dir, settings);
  runtime::ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({0, 4, 0}, 100);
  const auto snap = world.snapshot();
  for (const auto& [key, chunk] : snap->chunks) EXPECT_EQ(chunk->view.sun_light.size(), chunk->view.probes.size());
  runtime::ProbeWeightSettings maps;
  maps.irradiance_map = true;
  std::vector<double> ratios;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& [x, n] = points[i];
    ratios.push_back(runtime::sample_irradiance(*snap, x, {n[0], n[1], n[2]}, maps).rgb[0] / reference[i]);
  }
  std::sort(ratios.begin(), ratios.end());
  std::printf("baked over reference: %.3f .. %.3f, median %.3f\n", ratios.front(), ratios.back(),
              ratios[ratios.size() / 2]);
  // Lit through the mean normal instead: 0.18 .. 1.03, median 0.80 (tried).
  EXPECT_GT(ratios[ratios.size() / 2], 0.93);
  EXPECT_LT(ratios[ratios.size() / 2], 1.07);
  EXPECT_GT(ratios.front(), 0.8);
  EXPECT_LT(ratios.back(), 1.2);
}
