#include "probeforge/bake/settings.h"

#include <gtest/gtest.h>

#include "../support/temp_dir.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/probe_capture.h"

using namespace probeforge::bake;
using nlohmann::json;

namespace {

std::string parse_error(const json& j) {
  std::vector<std::string> warnings;
  try {
    parse_settings(j, "level.json", "/base", warnings);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

}  // namespace

TEST(Settings, DefaultsAreTheDocumentedOnes) {
  const BakeSettings s = default_settings("a.glb");
  EXPECT_EQ(s.probes.min_spacing_m, 1.0);
  EXPECT_EQ(s.probes.max_depth, -1);
  EXPECT_EQ(s.probes.filler_spacing_m, 0.0);
  EXPECT_EQ(s.bounces, 2);
  EXPECT_EQ(s.bounce_gather_rays_per_texel, -1);  // the preset's
  EXPECT_EQ(s.quality, Quality::standard);
  // The presets' bounce gather rays: none in a draft, 4 by default.
  EXPECT_EQ(capture_quality(s).bounce_gather_rays_per_texel, 4);
  for (auto [q, rays] : {std::pair{Quality::draft, 0}, std::pair{Quality::standard, 4}, std::pair{Quality::high, 9},
                         std::pair{Quality::reference, 16}})
    EXPECT_EQ(capture_quality(q).bounce_gather_rays_per_texel, rays);
  EXPECT_FALSE(s.sun.has_value());
  EXPECT_EQ(s.sky.kind, SkySettings::Kind::none);
  EXPECT_EQ(lattice_depth(s.probes), 6u);  // 64 m / 2^6 = 1 m
}

TEST(Settings, LatticeDepth) {
  ProbeSettings p;
  for (auto [spacing, depth] : {std::pair{64.0, 0u}, std::pair{63.9, 0u}, std::pair{32.0, 1u}, std::pair{1.5, 5u},
                                std::pair{1.0, 6u}, std::pair{0.25, 8u}, std::pair{0.1, 8u}}) {
    p.min_spacing_m = spacing;
    EXPECT_EQ(lattice_depth(p), depth) << spacing;
  }
  p.min_spacing_m = 1.0;
  p.max_depth = 3;
  EXPECT_EQ(lattice_depth(p), 3u);
}

TEST(Settings, FullFileParses) {
  std::vector<std::string> warnings;
  const json j = {{"scene", "level.glb"},
                  {"bounds", {{"min", {-10, 0, -10}}, {"max", {10, 5, 10}}}},
                  {"probes", {{"min_spacing", 2}, {"max_depth", 4}, {"backface_threshold", 0.1}}},
                  {"kill_volumes", {{{"min", {0, 0, 0}}, {"max", {1, 1, 1}}},
                                    {{"center", {5, 5, 5}}, {"half_extents", {1, 2, 3}}, {"rotation", {0, 0, 0, 2}}}}},
                  {"water_materials", {"lake"}},
                  {"quality", "high"},
                  {"bounces", 3},
                  {"sun", {{"direction", {0, 2, 0}}, {"color", {1, 1, 1}}, {"illuminance", 5}}},
                  {"sky", {{"zenith", {0, 0, 1}}, {"horizon", {1, 1, 1}}}}};
  const BakeSettings s = parse_settings(j, "level.json", "/base", warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(s.scene, std::filesystem::path("/base/level.glb"));
  ASSERT_TRUE(s.bounds);
  EXPECT_EQ((*s.bounds)[1][1], 5.0);
  EXPECT_EQ(s.probes.min_spacing_m, 2.0);
  EXPECT_EQ(lattice_depth(s.probes), 4u);
  ASSERT_EQ(s.kill_volumes.size(), 2u);
  EXPECT_EQ(s.kill_volumes[0].center, (Vec3d{0.5, 0.5, 0.5}));
  EXPECT_EQ(s.kill_volumes[1].rotation[3], 1.0);  // normalised
  EXPECT_EQ(s.quality, Quality::high);
  EXPECT_EQ(s.sun->direction[1], 1.0);
  EXPECT_EQ(s.sky.kind, SkySettings::Kind::gradient);
}

TEST(Settings, WrongTypesAndRangesNameTheKey) {
  EXPECT_NE(parse_error({{"scene", 3}}).find("level.json: scene: must be a string"), std::string::npos);
  EXPECT_NE(parse_error(json::object()).find("level.json: scene: missing"), std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"probes", {{"min_spacing", -1}}}})
                .find("level.json: probes.min_spacing: must be a number"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"probes", {{"min_spacing", "big"}}}}).find("probes.min_spacing"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"probes", {{"max_depth", 30}}}}).find("probes.max_depth"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"bounces", 1.5}}).find("bounces: must be an integer"), std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"quality", "ultra"}}).find("quality"), std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"bounds", {{"min", {0, 0, 0}}, {"max", {1, 0, 1}}}}}).find("bounds"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"sun", {{"direction", {0, 0, 0}}}}}).find("sun.direction"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"kill_volumes", {{{"min", {0, 0, 0}}}}}}).find("kill_volumes[0]"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"sky", {{"color", {1, -1, 1}}}}}).find("sky.color"), std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"max_memory_gib", -4}}).find("max_memory_gib: must be a number"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"slivers", {{"fix", "yes"}}}}).find("slivers.fix"), std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"slivers", {{"cap_angle", 45}}}}).find("slivers.cap_angle"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"local_light_shadows", "maybe"}}).find("local_light_shadows: must be \"rays\""),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"capture", {{"light_shadow_rays_per_texel", 2000}}}})
                .find("capture.light_shadow_rays_per_texel"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"bounce_gather_rays_per_texel", 5}})
                .find("level.json: bounce_gather_rays_per_texel: must be a square number"),
            std::string::npos);
  EXPECT_NE(parse_error({{"scene", "a.glb"}, {"bounce_gather_rays_per_texel", 81}}).find("bounce_gather_rays_per_texel"),
            std::string::npos);
  EXPECT_EQ(parse_error({{"scene", "a.glb"}, {"bounce_gather_rays_per_texel", 9}}), "");
  EXPECT_NE(parse_error(json::array()).find("must be an object"), std::string::npos);
}

TEST(Settings, LocalLightShadowsTakeAMethodOrABool) {
  using LS = BakeSettings::LocalShadows;
  EXPECT_EQ(default_settings("a.glb").local_light_shadows, LS::rays);
  std::vector<std::string> warnings;
  for (auto [value, method] : {std::pair{json("rays"), LS::rays}, std::pair{json("depth"), LS::depth},
                               std::pair{json("none"), LS::none}, std::pair{json(true), LS::rays},
                               std::pair{json(false), LS::none}}) {
    const BakeSettings s = parse_settings({{"scene", "a.glb"}, {"local_light_shadows", value}}, "t.json", "/", warnings);
    EXPECT_EQ(s.local_light_shadows, method) << value;
  }
  EXPECT_TRUE(warnings.empty());
}

TEST(Settings, UnknownKeysAreWarnedNotFatal) {
  std::vector<std::string> warnings;
  parse_settings({{"scene", "a.glb"}, {"colour", 1}, {"probes", {{"spacing", 2}}}}, "level.json", "/", warnings);
  ASSERT_EQ(warnings.size(), 2u);
  std::sort(warnings.begin(), warnings.end());
  EXPECT_EQ(warnings[0], "level.json: colour: unknown key, ignored");
  EXPECT_EQ(warnings[1], "level.json: probes.spacing: unknown key, ignored");
}

TEST(Settings, FileErrors) {
  probeforge::testing::TempDir dir;
  probeforge::testing::write_text(dir / "bad.json", "{ \"scene\": ");
  std::vector<std::string> warnings;
  try {
    load_settings_file(dir / "bad.json", warnings);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: not valid JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_settings_file(dir / "missing.json", warnings), Error);
  probeforge::testing::write_text(dir / "ok.json", "{\"scene\": \"sub/level.glb\"}");
  EXPECT_EQ(load_settings_file(dir / "ok.json", warnings).scene, dir / "sub/level.glb");
}

TEST(Settings, RoundTripThroughReportJson) {
  std::vector<std::string> warnings;
  BakeSettings s = default_settings("/x/a.glb");
  s.probes.min_spacing_m = 4;
  s.bounce_gather_rays_per_texel = 4;
  s.kill_volumes.push_back({{1, 2, 3}, {1, 1, 1}, {0, 0, 0, 1}});
  const BakeSettings back = parse_settings(settings_to_json(s), "report", "/", warnings);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(back.probes.min_spacing_m, 4.0);
  EXPECT_EQ(back.kill_volumes.size(), 1u);
  EXPECT_EQ(back.bounce_gather_rays_per_texel, 4);
  EXPECT_EQ(back.scene, s.scene);
  // Unset (the preset's) and off survive the round trip as themselves.
  for (int gather : {-1, 0}) {
    s.bounce_gather_rays_per_texel = gather;
    EXPECT_EQ(parse_settings(settings_to_json(s), "report", "/", warnings).bounce_gather_rays_per_texel, gather);
  }
}
