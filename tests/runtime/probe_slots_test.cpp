// The bounce lookup the bake and the relighter share (probe_slots.h), on a real bake.
#include "probeforge/runtime/probe_slots.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "../support/temp_dir.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/gltf_builder.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::TempDir;

namespace {

// A lamp-lit room with a low crate and a shelf, whose edges and gaps give G-buffer texels
// that mix surfaces.
bake::BakeSettings write_room(const TempDir& dir) {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {-0.5f, -0.5f, -0.5f}, {6.5f, 0.0f, 6.5f});  // floor
  bake::append_box(p, idx, {-0.5f, 3.0f, -0.5f}, {6.5f, 3.5f, 6.5f});   // ceiling
  bake::append_box(p, idx, {-0.5f, 0.0f, -0.5f}, {0.0f, 3.0f, 6.5f});
  bake::append_box(p, idx, {6.0f, 0.0f, -0.5f}, {6.5f, 3.0f, 6.5f});
  bake::append_box(p, idx, {0.0f, 0.0f, -0.5f}, {6.0f, 3.0f, 0.0f});
  bake::append_box(p, idx, {0.0f, 0.0f, 6.0f}, {6.0f, 3.0f, 6.5f});
  bake::append_box(p, idx, {0.3f, 0.0f, 0.3f}, {1.7f, 0.6f, 1.7f});    // crate
  bake::append_box(p, idx, {0.0f, 1.35f, 2.0f}, {0.6f, 1.45f, 4.0f});  // shelf on the -X wall
  bake::add_node(doc, "room", bake::add_triangle_mesh(doc, "room", p, idx, bake::add_material(doc, "m", {0.7f, 0.7f, 0.7f, 1})));
  bake::add_light(doc, "lamp", "point", {1, 0.9f, 0.8f}, 40, {3.5, 2.2, 3.5});
  bake::write_glb(doc, dir / "scene.glb");
  std::vector<std::string> warnings;
  const nlohmann::json settings{{"scene", (dir / "scene.glb").string()}, {"quality", "draft"}, {"bounces", 1}};
  return bake::parse_settings(settings, "test", dir.path(), warnings);
}

}  // namespace

// A bounce lookup is made at each G-buffer texel's mean hit with its mean normal. Where the
// texel mixes surfaces (a crate's edge, the gap under a shelf) that point can sit behind a
// surface or inside one, hidden from every corner probe of its cell; probe_weights() then
// falls back to trilinear weights, which blend probes behind the occluder. The lookup first
// tries 0.1 m and 0.3 m out along the normal and takes the first point some probe sees.
TEST(ProbeSlots, GiLookupsHiddenFromEveryCornerRetryInFrontOfTheSurface) {
  const TempDir dir;
  bake::run_bake(write_room(dir), bake::BakeOptions{dir / "out", {}, {}});
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({3, 1.5, 3}, 100);
  const auto snap = world.snapshot();
  const ProbeSlots slots = build_probe_slots(*snap);
  std::vector<Sh9Rgb> slot_sh(slots.slots.size());
  for (const auto& [chunk, of] : slots.slot_of_probe)
    for (std::size_t i = 0; i < of.size(); ++i) slot_sh[of[i]] = decode_sh(chunk->view.sh[i]);

  // The points and normals the bake's bounce asks about: each slot's texels, as
  // relight_probe() visits them.
  std::vector<std::pair<Vec3, std::array<float, 3>>> asked;
  const GiIrradiance record = [&](const Vec3& x, const std::array<float, 3>& n) {
    asked.emplace_back(x, n);
    return Rgb{0, 0, 0};
  };
  for (const ProbeSlot& slot : slots.slots) {
    RelightStats stats;
    relight_probe(*slot.gbuffer, slot.position, LightSet{}, record, stats);
  }
  ASSERT_GT(asked.size(), 10000u);

  ProbeWeightSettings surface_side;
  surface_side.surface_side_only = true;
  int hidden = 0, rescued = 0, behind = 0;
  for (const auto& [x, n] : asked) {
    const ProbeWeights plain = probe_weights(*snap, x, n, surface_side);
    const double len = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
    const ProbeWeights lookup = gi_lookup_weights(*snap, x, n);
    const Rgb e = slot_irradiance(*snap, slots, slot_sh, x, n);
    ASSERT_TRUE(std::isfinite(e[0]) && std::isfinite(e[1]) && std::isfinite(e[2]));
    auto same = [](const ProbeWeights& a, const ProbeWeights& b) {
      if (a.status != b.status || a.count != b.count) return false;
      for (int t = 0; t < a.count; ++t)
        if (a.taps[std::size_t(t)].chunk != b.taps[std::size_t(t)].chunk ||
            a.taps[std::size_t(t)].probe != b.taps[std::size_t(t)].probe ||
            a.taps[std::size_t(t)].weight != b.taps[std::size_t(t)].weight)
          return false;
      return true;
    };
    if (plain.status != SampleStatus::visibility_fallback) {
      ASSERT_TRUE(same(lookup, plain));  // everything else as probe_weights() has it
      // Only probes on the surface's side of the biased point carry weight.
      for (int t = 0; t < lookup.count; ++t) {
        const ProbeTap& tap = lookup.taps[std::size_t(t)];
        const std::array<double, 3> q = probe_position(*tap.chunk, tap.probe);
        double side = 0;
        for (int a = 0; a < 3; ++a)
          side += (q[std::size_t(a)] - (x[std::size_t(a)] + surface_side.normal_bias_m * n[std::size_t(a)])) *
                  n[std::size_t(a)];
        if (side < -1e-4 * len) {
          ++behind;
          ASSERT_EQ(tap.weight, 0.0f);
        }
      }
      continue;
    }
    ++hidden;
    // The first retry some corner probe sees, else the fallback at x.
    ProbeWeights expected = plain;
    for (double step : {0.1, 0.3}) {
      const ProbeWeights w = probe_weights(
          *snap, {x[0] + step / len * n[0], x[1] + step / len * n[1], x[2] + step / len * n[2]}, n, surface_side);
      if (w.status == SampleStatus::ok) {
        expected = w;
        break;
      }
    }
    ASSERT_TRUE(same(lookup, expected));
    rescued += lookup.status == SampleStatus::ok;
    // slot_irradiance() blends the slots' SH with these weights.
    Rgb blended{0, 0, 0};
    for (int t = 0; t < lookup.count; ++t) {
      const ProbeTap& tap = lookup.taps[std::size_t(t)];
      const auto v = sh_irradiance_unclamped(slot_sh[slots.slot_of_probe.at(tap.chunk)[tap.probe]], n);
      for (int k = 0; k < 3; ++k) blended[std::size_t(k)] += tap.weight * v[std::size_t(k)];
    }
    for (int k = 0; k < 3; ++k) ASSERT_EQ(e[std::size_t(k)], std::fmax(blended[std::size_t(k)], 0.0f));
  }
  std::printf("bounce lookups %zu: hidden from every corner %d, of them rescued %d; corner probes behind the surface %d\n",
              asked.size(), hidden, rescued, behind);
  EXPECT_GT(behind, 1000);  // the rule has work to do
  EXPECT_GT(hidden, 20);
  EXPECT_GT(rescued, hidden / 4);
}
