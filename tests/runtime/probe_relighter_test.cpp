// The runtime relighter: after a light change and enough updates it reproduces a fresh bake
// with the new lights; areas of interest decide what is relit first; blending is linear in
// time; thread count does not change a bit; sampling while relighting is safe.
#include "probeforge/runtime/probe_relighter.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <thread>

#include "../support/temp_dir.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/probe_lighting.h"
#include "probeforge/bake/settings.h"
#include "probeforge/runtime/irradiance_sampler.h"

using namespace probeforge;
using probeforge::testing::TempDir;

namespace {

// A 6 x 3 x 4 m room with a window in its +Z wall, a box and a lamp.
void write_room(const std::filesystem::path& glb, float lamp, const bake::Vec3f& lamp_color) {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {-0.2f, -0.2f, -0.2f}, {6.2f, 0, 4.2f});
  bake::append_box(p, idx, {-0.2f, 3, -0.2f}, {6.2f, 3.2f, 4.2f});
  bake::append_box(p, idx, {-0.2f, 0, -0.2f}, {0, 3, 4.2f});
  bake::append_box(p, idx, {6, 0, -0.2f}, {6.2f, 3, 4.2f});
  bake::append_box(p, idx, {0, 0, -0.2f}, {6, 3, 0});
  bake::append_box(p, idx, {0, 0, 4}, {2, 3, 4.2f});  // +Z wall around a 2 x 1.5 m window
  bake::append_box(p, idx, {4, 0, 4}, {6, 3, 4.2f});
  bake::append_box(p, idx, {2, 0, 4}, {4, 1, 4.2f});
  bake::append_box(p, idx, {2, 2.5f, 4}, {4, 3, 4.2f});
  bake::append_box(p, idx, {3.5f, 0, 1}, {4.5f, 1, 2});
  bake::add_node(doc, "room", bake::add_triangle_mesh(doc, "room", p, idx, bake::add_material(doc, "m", {0.7f, 0.6f, 0.5f, 1})));
  bake::add_light(doc, "lamp", "point", lamp_color, lamp, {1.5, 2.4, 1.5});
  bake::write_glb(doc, glb);
}

bake::BakeSettings settings_for(const TempDir& dir, const std::string& scene, bool changed, int gather = 0,
                                bool sh_band4 = false) {
  nlohmann::json s = changed ? nlohmann::json{{"sky", {{"color", {1.0, 0.5, 0.2}}}},
                                              {"sun", {{"direction", {0.2, 0.8, 0.6}}, {"illuminance", 5.0}, {"color", {1.0, 0.8, 0.6}}}}}
                             : nlohmann::json{{"sky", {{"color", {0.5, 0.6, 1.0}}}},
                                              {"sun", {{"direction", {0.2, 0.8, 0.6}}, {"illuminance", 2.0}}}};
  s["scene"] = scene;
  s["quality"] = "draft";
  s["bounces"] = 2;
  if (gather > 0) s["bounce_gather_rays_per_texel"] = gather;
  if (sh_band4) s["sh_band4"] = true;
  std::vector<std::string> warnings;
  return bake::parse_settings(s, "t.json", dir.path(), warnings);
}

// Bakes lights A into dir/a and lights B (every light changed, none moved) into dir/b;
// returns B's lights as the runtime takes them.
runtime::LightSet bake_a_and_b(const TempDir& dir, bool sh_band4 = false) {
  write_room(dir / "a.glb", 10.0f, {1, 1, 1});
  write_room(dir / "b.glb", 30.0f, {0.4f, 0.7f, 1.0f});
  bake::run_bake(settings_for(dir, "a.glb", false, 0, sh_band4), bake::BakeOptions{dir / "a", {}, {}});
  const bake::BakeSettings sb = settings_for(dir, "b.glb", true, 0, sh_band4);
  bake::run_bake(sb, bake::BakeOptions{dir / "b", {}, {}});
  return bake::collect_lights(bake::import_scene_file(sb.scene), sb);
}

// Largest |a - b| over every probe's 27 coefficients, relative to the probe's constant term.
double max_relative_difference(const runtime::WorldSnapshot& a, const runtime::WorldSnapshot& b) {
  double worst = 0;
  for (const auto& [coord, chunk] : b.chunks) {
    const runtime::LoadedChunk* other = a.find(coord);
    EXPECT_NE(other, nullptr);
    if (!other) continue;
    for (std::uint32_t i = 0; i < chunk->view.probes.size(); ++i) {
      const formats::ProbeSh* x = a.probe_sh(other, i);
      const formats::ProbeSh* y = b.probe_sh(chunk.get(), i);
      for (int c = 0; c < 27; ++c) {
        const double scale = std::fabs(y->coeff[c % 3]) + 1e-3;
        worst = std::max(worst, std::fabs(double(x->coeff[c]) - double(y->coeff[c])) / scale);
      }
    }
  }
  return worst;
}

// A relighter of `world` with `lights`, updated (0.1 s each) until every probe has been relit
// three times (bounces 2) and nothing is blending; the last update's counts. At most 1000
// updates.
runtime::RelightUpdate relight_until_settled(runtime::ProbeWorld& world, const runtime::LightSet& lights,
                                             int probes_per_update, float blend_seconds) {
  runtime::RelighterSettings rs;
  rs.probes_per_update = probes_per_update;
  rs.blend_seconds = blend_seconds;
  runtime::ProbeRelighter relighter(world, rs);
  relighter.set_lights(lights);
  int updates = 0;
  runtime::RelightUpdate u;
  do {
    u = relighter.update(0.1);
    ++updates;
  } while ((relighter.min_relight_count() < 3 || u.blending > 0) && updates < 1000);
  EXPECT_LT(updates, 1000);
  return u;
}

void open_all(runtime::ProbeWorld& w, const std::filesystem::path& folder) {
  ASSERT_TRUE(w.open(folder));
  ASSERT_EQ(w.stream_around({3, 1.5, 2}, 1000).failed, 0u);
}

}  // namespace

TEST(ProbeRelighter, ConvergesToAFreshBakeWithTheNewLights) {
  TempDir dir;
  const runtime::LightSet b_lights = bake_a_and_b(dir);
  runtime::ProbeWorld world, fresh;
  open_all(world, dir / "a");
  open_all(fresh, dir / "b");
  const double before = max_relative_difference(*world.snapshot(), *fresh.snapshot());
  EXPECT_GT(before, 0.1);  // the change is large
  const runtime::RelightUpdate u = relight_until_settled(world, b_lights, 64, 0.3f);
  EXPECT_GT(u.probes, 64u);  // several updates were needed per round
  EXPECT_LT(max_relative_difference(*world.snapshot(), *fresh.snapshot()), 1e-3);
  // And the sampler reads it: irradiance matches the fresh bake's.
  const auto a = runtime::sample_irradiance(*world.snapshot(), {2.7, 1.3, 2.2}, {0, 1, 0});
  const auto b = runtime::sample_irradiance(*fresh.snapshot(), {2.7, 1.3, 2.2}, {0, 1, 0});
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.rgb[std::size_t(k)], b.rgb[std::size_t(k)], 1e-3 * b.rgb[std::size_t(k)]);
}

// Baked with band 4 (settings sh_band4), the relighter publishes band 4 with the SH, and
// after the change it is the fresh bake's band 4 too; the sampler reading it agrees.
TEST(ProbeRelighter, RelightsBandFourWithTheSh) {
  TempDir dir;
  const runtime::LightSet b_lights = bake_a_and_b(dir, true);
  runtime::ProbeWorld world, fresh;
  open_all(world, dir / "a");
  open_all(fresh, dir / "b");
  // Largest |a - b| of band 4 over the probes, relative to each probe's constant luminance.
  const auto band4_difference = [](const runtime::WorldSnapshot& a, const runtime::WorldSnapshot& b) {
    double worst = 0;
    for (const auto& [coord, chunk] : b.chunks) {
      const runtime::LoadedChunk* other = a.find(coord);
      EXPECT_NE(other, nullptr);
      if (!other) continue;
      const auto x = a.chunk_band4(other), y = b.chunk_band4(chunk.get());
      EXPECT_EQ(x.size(), chunk->view.probes.size());
      EXPECT_EQ(y.size(), chunk->view.probes.size());
      for (std::size_t i = 0; i < std::min(x.size(), y.size()); ++i) {
        const float* l0 = b.probe_sh(chunk.get(), std::uint32_t(i))->coeff;
        const double scale = std::fabs(0.2126 * l0[0] + 0.7152 * l0[1] + 0.0722 * l0[2]) + 1e-3;
        for (int c = 0; c < 9; ++c)
          worst = std::max(worst, std::fabs(double(x[i].luminance_coeff[c]) - double(y[i].luminance_coeff[c])) / scale);
      }
    }
    return worst;
  };
  EXPECT_GT(band4_difference(*world.snapshot(), *fresh.snapshot()), 0.01);
  relight_until_settled(world, b_lights, 128, 0.2f);
  EXPECT_FALSE(world.snapshot()->relit_band4.empty());
  EXPECT_LT(max_relative_difference(*world.snapshot(), *fresh.snapshot()), 1e-3);
  EXPECT_LT(band4_difference(*world.snapshot(), *fresh.snapshot()), 1e-3);
  runtime::ProbeWeightSettings with4, without4;
  without4.sh_band4 = false;
  for (const std::array<float, 3>& n : {std::array<float, 3>{0, 1, 0}, std::array<float, 3>{0, 0, -1}}) {
    const auto a = runtime::sample_irradiance(*world.snapshot(), {2.7, 1.3, 2.2}, n, with4);
    const auto b = runtime::sample_irradiance(*fresh.snapshot(), {2.7, 1.3, 2.2}, n, with4);
    const auto l2 = runtime::sample_irradiance(*fresh.snapshot(), {2.7, 1.3, 2.2}, n, without4);
    EXPECT_NE(b.rgb, l2.rgb);  // band 4 is read
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.rgb[std::size_t(k)], b.rgb[std::size_t(k)], 1e-3 * b.rgb[std::size_t(k)]);
  }
}

// A bake that measured bounce factors (PROBE_BOUNCE_SCALE, from rays gathered in each texel)
// lit its passes with them, as the relighter does: relit under the baked lights, every probe
// comes back to the baked SH, so relighting begins without a jump. (The factors matter here:
// the same bake without them differs by more than 1%.)
TEST(ProbeRelighter, ReproducesABakeWithBounceFactorsUnderItsOwnLights) {
  TempDir dir;
  write_room(dir / "a.glb", 10.0f, {1, 1, 1});
  const bake::BakeSettings gathered = settings_for(dir, "a.glb", false, 4);
  bake::run_bake(gathered, bake::BakeOptions{dir / "g", {}, {}});
  bake::run_bake(settings_for(dir, "a.glb", false), bake::BakeOptions{dir / "m", {}, {}});
  runtime::ProbeWorld world, baked, mean_hit;
  open_all(world, dir / "g");
  open_all(baked, dir / "g");
  open_all(mean_hit, dir / "m");
  int scaled = 0;
  for (const auto& [coord, chunk] : world.snapshot()->chunks) {
    ASSERT_EQ(chunk->view.bounce_scale.size(), chunk->view.probes.size());
    for (const formats::ProbeBounceScale& s : chunk->view.bounce_scale)
      for (std::uint8_t c : s.code) scaled += c != formats::kBounceScaleOne;
  }
  EXPECT_GT(scaled, 100);
  EXPECT_GT(max_relative_difference(*mean_hit.snapshot(), *baked.snapshot()), 0.01);
  runtime::RelighterSettings rs;
  rs.probes_per_update = 128;
  rs.blend_seconds = 0;
  runtime::ProbeRelighter relighter(world, rs);
  relighter.set_lights(bake::collect_lights(bake::import_scene_file(gathered.scene), gathered));
  int updates = 0;
  while (relighter.min_relight_count() < 3 && updates < 1000) {
    relighter.update(0.1);
    ++updates;
  }
  EXPECT_LT(updates, 1000);
  EXPECT_LT(max_relative_difference(*world.snapshot(), *baked.snapshot()), 1e-3);
}

TEST(ProbeRelighter, AreasOfInterestDecideWhatIsRelitFirst) {
  TempDir dir;
  const runtime::LightSet b_lights = bake_a_and_b(dir);
  runtime::ProbeWorld world;
  open_all(world, dir / "a");
  runtime::RelighterSettings rs;
  rs.probes_per_update = 6;
  rs.new_chunk_age = 0;
  runtime::ProbeRelighter relighter(world, rs);
  relighter.set_lights(b_lights);
  const runtime::Vec3 camera{5.0, 2.0, 3.0};
  relighter.set_areas_of_interest({{runtime::AreaOfInterest::Kind::camera, camera, 1.8, 100.0f},
                                   {runtime::AreaOfInterest::Kind::background, {0, 0, 0}, 0, 1.0f}});
  const runtime::RelightUpdate u = relighter.update(0.5);
  ASSERT_EQ(u.relit_positions.size(), 6u);
  for (const runtime::Vec3& p : u.relit_positions) {
    const double d = std::sqrt((p[0] - camera[0]) * (p[0] - camera[0]) + (p[1] - camera[1]) * (p[1] - camera[1]) +
                               (p[2] - camera[2]) * (p[2] - camera[2]));
    EXPECT_LE(d, 1.8 + 1e-9);
  }
  // The next update takes others (the first six were reset to age 0).
  const runtime::RelightUpdate v = relighter.update(0.5);
  for (const runtime::Vec3& p : v.relit_positions)
    for (const runtime::Vec3& q : u.relit_positions) EXPECT_NE(p, q);
}

TEST(ProbeRelighter, BlendingIsLinearInTimeAndThreadsChangeNothing) {
  TempDir dir;
  const runtime::LightSet b_lights = bake_a_and_b(dir);
  std::vector<std::vector<formats::ProbeSh>> runs;
  for (int threads : {1, 2}) {
    runtime::ProbeWorld world;
    open_all(world, dir / "a");
    const auto baked = world.snapshot();
    runtime::RelighterSettings rs;
    rs.probes_per_update = 100000;  // everything at once
    rs.bounces = 0;                 // so one relight is final
    rs.blend_seconds = 1.0f;
    rs.threads = threads;
    runtime::ProbeRelighter relighter(world, rs);
    relighter.set_lights(b_lights);
    relighter.update(0.25);
    const auto quarter = world.snapshot();
    for (int i = 0; i < 3; ++i) relighter.update(0.25);
    const auto done = world.snapshot();
    EXPECT_EQ(relighter.update(0.25).published_chunks, 0u);  // settled: nothing moves
    const auto& [coord, chunk] = *baked->chunks.begin();
    std::vector<formats::ProbeSh> all;
    for (std::uint32_t p = 0; p < chunk->view.probes.size(); ++p) {
      const formats::ProbeSh& b0 = *baked->probe_sh(chunk.get(), p);
      const formats::ProbeSh& q = *quarter->probe_sh(quarter->find(coord), p);
      const formats::ProbeSh& d = *done->probe_sh(done->find(coord), p);
      for (int c = 0; c < 27; ++c)
        EXPECT_NEAR(q.coeff[c], b0.coeff[c] + 0.25f * (d.coeff[c] - b0.coeff[c]), 1e-5f * (1 + std::fabs(d.coeff[c])));
      all.push_back(d);
    }
    runs.push_back(all);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  EXPECT_EQ(std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * sizeof(formats::ProbeSh)), 0);
}

TEST(ProbeRelighter, SamplingFromAnotherThreadWhileRelightingAndStreaming) {
  TempDir dir;
  const runtime::LightSet b_lights = bake_a_and_b(dir);
  runtime::ProbeWorld world;
  open_all(world, dir / "a");
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, samples{0};
  std::thread sampler([&] {
    while (!stop.load()) {
      const auto snap = world.snapshot();
      const auto s = runtime::sample_irradiance(*snap, {2.7, 1.3, 2.2}, {0, 1, 0});
      if (s.status != runtime::SampleStatus::outside && !(std::isfinite(s.rgb[0]) && s.rgb[0] >= 0)) bad.fetch_add(1);
      samples.fetch_add(1);
    }
  });
  runtime::RelighterSettings rs;
  rs.probes_per_update = 32;
  runtime::ProbeRelighter relighter(world, rs);
  relighter.set_lights(b_lights);
  for (int i = 0; i < 12; ++i) {
    relighter.update(0.05);
    if (i == 5) world.stream_around({1000, 0, 0}, 1);  // everything unloaded...
    if (i == 7) world.stream_around({3, 1.5, 2}, 1000);  // ...and back, as baked
  }
  stop = true;
  sampler.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(samples.load(), 0);
}
