// Streaming, cell lookup and probe weights on real bakes of small generated scenes.
#include "probeforge/runtime/probe_world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <thread>

#include "../support/baked_files.h"
#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/bake.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/half.h"
#include "probeforge/runtime/probe_weights.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::TempDir;

namespace {

void bake_scene(const bake::GltfDocument& doc, const TempDir& dir, nlohmann::json settings = nlohmann::json::object()) {
  bake::write_glb(doc, dir / "scene.glb");
  settings["scene"] = (dir / "scene.glb").string();
  if (!settings.contains("quality")) settings["quality"] = "draft";
  std::vector<std::string> warnings;
  bake::run_bake(bake::parse_settings(settings, "test", dir.path(), warnings), bake::BakeOptions{dir / "out", {}, {}});
}

// Two rooms side by side, split by a wall 20 cm thick at x = [4.9, 5.1]; floor, ceiling and
// outer walls closed.
bake::GltfDocument two_rooms() {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {-0.5f, -0.5f, -0.5f}, {10.5f, 0.0f, 4.5f});   // floor
  bake::append_box(p, idx, {-0.5f, 4.0f, -0.5f}, {10.5f, 4.5f, 4.5f});    // ceiling
  bake::append_box(p, idx, {-0.5f, 0.0f, -0.5f}, {0.0f, 4.0f, 4.5f});     // -x
  bake::append_box(p, idx, {10.0f, 0.0f, -0.5f}, {10.5f, 4.0f, 4.5f});    // +x
  bake::append_box(p, idx, {0.0f, 0.0f, -0.5f}, {10.0f, 4.0f, 0.0f});     // -z
  bake::append_box(p, idx, {0.0f, 0.0f, 4.0f}, {10.0f, 4.0f, 4.5f});      // +z
  bake::append_box(p, idx, {4.9f, 0.0f, 0.0f}, {5.1f, 4.0f, 4.0f});       // the dividing wall
  bake::add_node(doc, "rooms", bake::add_triangle_mesh(doc, "rooms", p, idx, bake::add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1})));
  return doc;
}

// A box (60, 1, 1) .. (70, 3, 4) baked at draft, every chunk streamed in; snap is null when
// the folder does not open.
struct BakedBox {
  TempDir dir;
  ProbeWorld world;
  std::shared_ptr<const WorldSnapshot> snap;
  BakedBox() {
    bake_scene(probeforge::testing::box_scene({60, 1, 1}, {70, 3, 4}), dir);
    if (!world.open(dir / "out")) return;
    world.stream_around({64, 2, 2}, 100);
    snap = world.snapshot();
  }
};

ProbeWeightSettings trilinear_only() {
  ProbeWeightSettings s;
  s.pcf = false;
  s.direction_weight = false;
  return s;
}

}  // namespace

TEST(ProbeWorld, StreamsChunksAroundAPosition) {
  TempDir dir;
  bake_scene(probeforge::testing::box_scene({-70, 1, 1}, {70, 3, 4}), dir);  // chunks x = -2 .. 1
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  EXPECT_EQ(world.snapshot()->chunks.size(), 0u);
  StreamResult r = world.stream_around({32, 2, 2}, 20);  // reaches chunk 0 only
  EXPECT_EQ(r.loaded, 1u);
  EXPECT_EQ(r.resident, 1u);
  EXPECT_TRUE(world.snapshot()->find({0, 0, 0}));
  r = world.stream_around({-32, 2, 2}, 10);  // chunk -1 in, chunk 0 out
  EXPECT_EQ(r.loaded, 1u);
  EXPECT_EQ(r.unloaded, 1u);
  EXPECT_TRUE(world.snapshot()->find({-1, 0, 0}));
  EXPECT_FALSE(world.snapshot()->find({0, 0, 0}));
  r = world.stream_around({0, 2, 2}, 1000);
  EXPECT_EQ(r.resident, 4u);
  world.unload({1, 0, 0});
  EXPECT_EQ(world.snapshot()->chunks.size(), 3u);
  EXPECT_TRUE(world.load({1, 0, 0}));
  EXPECT_FALSE(world.load({7, 0, 0}).ok());  // not in the manifest: an error, nothing changes
  EXPECT_EQ(world.snapshot()->chunks.size(), 4u);
}

TEST(ProbeWorld, ACorruptChunkFailsAloneAndTheRestKeepsWorking) {
  TempDir dir;
  bake_scene(probeforge::testing::box_scene({-70, 1, 1}, {70, 3, 4}), dir);
  const std::filesystem::path chunk = probeforge::testing::chunk_file(dir / "out", {0, 0, 0});
  std::vector<std::byte> bytes = probeforge::testing::read_bytes(chunk);
  bytes[bytes.size() / 3] ^= std::byte{8};
  ASSERT_TRUE(formats::write_file_atomic(chunk, bytes));
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  const StreamResult r = world.stream_around({0, 2, 2}, 1000);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_EQ(r.resident, 3u);
  EXPECT_NE(r.first_error.message.find(chunk.filename().string()), std::string::npos) << r.first_error.message;
  const ProbeWeights w = probe_weights(*world.snapshot(), {-10, 2, 2}, {0, 1, 0}, {});
  EXPECT_GT(w.count, 0);
}

TEST(ProbeWeights, EveryPositionFindsTheCellThatContainsIt) {
  const BakedBox box;
  ASSERT_TRUE(box.snap);
  const auto& snap = box.snap;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ux(0.0, 128.0), uy(0.0, 64.0);
  std::vector<std::array<double, 3>> points;
  for (int i = 0; i < 3000; ++i) points.push_back({ux(rng), uy(rng), uy(rng)});
  // Hard cases: chunk borders, cell faces and corners, probe positions, the far faces.
  for (double x : {0.0, 1.0, 60.0, 64.0, 65.0, 127.0, 128.0})
    for (double y : {0.0, 1.0, 2.0, 64.0}) points.push_back({x, y, 1.0});
  for (const auto& p : points) {
    CellLocation loc;
    // Inside the closed box every corner probe is pruned, and so are the cells there.
    const bool in_box = p[0] > 59 && p[0] < 71 && p[1] > 0 && p[1] < 4 && p[2] > 0 && p[2] < 5;
    if (!locate_cell(*snap, p, loc)) {
      EXPECT_TRUE(in_box) << p[0] << " " << p[1] << " " << p[2];
      continue;
    }
    const formats::ChunkView& v = loc.chunk->view;
    const formats::Cell& c = v.cells[loc.cell];
    const double cell_m = 64.0 / (1 << v.info.lattice_depth), edge = cell_m * (1 << (v.info.lattice_depth - c.level));
    for (int a = 0; a < 3; ++a) {
      const double lo = 64.0 * v.info.coord[a] + cell_m * c.lattice_min[a];
      EXPECT_GE(p[a], lo - 1e-9);
      EXPECT_LE(p[a], lo + edge + 1e-9);
    }
    const ProbeWeights w = probe_weights(*snap, p, {0, 0, 0}, trilinear_only());
    float sum = 0;
    for (int i = 0; i < w.count; ++i) {
      ASSERT_TRUE(std::isfinite(w.taps[std::size_t(i)].weight));
      sum += w.taps[std::size_t(i)].weight;
    }
    EXPECT_NEAR(sum, 1.0f, 1e-5f);
  }
}

TEST(ProbeWeights, TrilinearWeightsReproduceLinearFunctions) {
  const BakedBox box;
  ASSERT_TRUE(box.snap);
  const auto& snap = box.snap;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (int i = 0; i < 3000; ++i) {
    const std::array<double, 3> p{40 + 50 * u(rng), 10 * u(rng), 10 * u(rng)};
    const ProbeWeights w = probe_weights(*snap, p, {0, 0, 0}, trilinear_only());
    if (w.count != 8) continue;  // linear precision needs all eight corners
    std::array<double, 3> sum{0, 0, 0};
    for (int k = 0; k < 8; ++k) {
      const auto& tap = w.taps[std::size_t(k)];
      const formats::Probe& pr = tap.chunk->view.probes[tap.probe];
      const double cell_m = 64.0 / (1 << tap.chunk->view.info.lattice_depth);
      for (int a = 0; a < 3; ++a) sum[std::size_t(a)] += tap.weight * cell_m * pr.lattice[a];
    }
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(sum[std::size_t(a)], p[std::size_t(a)], 1e-4);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

// The direction weight is 1 + cos / 2 of the angle between the normal and the way to the
// probe (probe_weights.h), whatever the normal's length: each tap's weight over its
// trilinear weight is that factor times one constant, and never negative. (McGuire's
// ((cos + 1) / 2)^2 + 0.2 fails the first check, and before the normal was made unit for it a
// normal three units long gave taps negative weights: tried.)
TEST(ProbeWeights, DirectionWeightIsOnePlusHalfTheCosineForAnyNormalLength) {
  const BakedBox box;
  ASSERT_TRUE(box.snap);
  const auto& snap = box.snap;
  ProbeWeightSettings directed = trilinear_only();
  directed.direction_weight = true;
  directed.normal_bias_m = 0;  // the cosine from the point itself
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<float> g(0.0f, 1.0f);
  int checked = 0;
  for (int i = 0; i < 2000; ++i) {
    const std::array<double, 3> p{40 + 50 * u(rng), 10 * u(rng), 10 * u(rng)};
    std::array<float, 3> n{g(rng), g(rng), g(rng)};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 1e-3f)) continue;
    const float scale = float(0.3 + 4.7 * u(rng)) / len;  // lengths 0.3 .. 5
    for (float& c : n) c *= scale;
    const ProbeWeights plain = probe_weights(*snap, p, n, trilinear_only());
    const ProbeWeights w = probe_weights(*snap, p, n, directed);
    if (w.count != 8 || plain.count != 8) continue;
    double lo = 1e30, hi = 0;
    for (int k = 0; k < 8; ++k) {
      const ProbeTap& tap = w.taps[std::size_t(k)];
      ASSERT_GE(tap.weight, 0.0f) << "point " << i;
      ASSERT_EQ(tap.probe, plain.taps[std::size_t(k)].probe);
      if (plain.taps[std::size_t(k)].weight < 1e-3f) continue;  // too small for a ratio
      const auto q = probe_position(*tap.chunk, tap.probe);
      double to[3], tl = 0, nl = 0, dot = 0;
      for (int a = 0; a < 3; ++a) {
        to[a] = q[std::size_t(a)] - p[std::size_t(a)];
        tl += to[a] * to[a];
        nl += double(n[std::size_t(a)]) * n[std::size_t(a)];
      }
      for (int a = 0; a < 3; ++a) dot += to[a] * n[std::size_t(a)];
      const double cosine = dot / std::sqrt(tl * nl);
      const double r = tap.weight / (plain.taps[std::size_t(k)].weight * (1 + cosine / 2));
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    EXPECT_LT(hi / lo - 1, 2e-3) << "point " << i;
    ++checked;
  }
  EXPECT_GT(checked, 500);
}

TEST(ProbeWeights, PcfDropsProbesBehindAWall) {
  TempDir dir;
  bake_scene(two_rooms(), dir, {{"quality", "default"}});
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({5, 2, 2}, 100);
  const auto snap = world.snapshot();
  // Points 10 cm from the dividing wall on either side, on cells whose corners straddle it
  // (the corners at x = 5 lie inside the wall and are relocated to one side or the other).
  int straddling = 0;
  for (const double side : {1.0, -1.0})
    for (double y = 0.55; y < 3.5; y += 0.5)
      for (double z = 0.55; z < 3.5; z += 0.5) {
        const ProbeWeights w = probe_weights(*snap, {5 + 0.2 * side, y, z}, {float(side), 0, 0}, {});
        ASSERT_GT(w.count, 0);
        bool other_side = false;
        for (int i = 0; i < w.count; ++i) {
          const auto pos = probe_position(*w.taps[std::size_t(i)].chunk, w.taps[std::size_t(i)].probe);
          if ((pos[0] - 5) * side < -0.1) {
            other_side = true;
            EXPECT_LT(w.taps[std::size_t(i)].weight, 0.02f) << "a probe behind the wall at x = " << pos[0];
          }
        }
        straddling += other_side;
      }
  EXPECT_GT(straddling, 0);
}

// PCF compares a distance with stored binary16 depths in the half domain (the smallest half
// at least the distance, against the depth's bits). Exhaustive over every finite
// non-negative half depth: a point exactly at the depth is visible, the next float beyond it
// is not, and the float just below it is, exactly as the float comparison says.
TEST(ProbeWeights, PcfAgreesWithTheFloatComparisonForEveryHalfDepth) {
  formats::ProbeDepth depth{};
  const std::array<float, 3> dir{0.3f, 0.8f, -0.52f};
  int checked = 0;
  for (std::uint32_t h = 0; h <= 0x7BFFu; ++h) {
    for (std::uint16_t& v : depth.depth_half) v = std::uint16_t(h);
    const float d = formats::half_to_float(std::uint16_t(h));
    for (const float at : {std::nextafter(d, 0.0f), d, std::nextafter(d, 1e30f)}) {
      const float expected = at <= d ? 1.0f : 0.0f;
      ASSERT_EQ(pcf_visibility(depth, dir, at, 0.0f), expected) << "depth bits " << h << ", distance " << at;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 3 * 0x7C00);
  // Past the largest half (65504, "no hit") nothing is visible; at or before zero, all is.
  for (std::uint16_t& v : depth.depth_half) v = 0x7BFFu;
  EXPECT_EQ(pcf_visibility(depth, dir, 65520.0f, 0.0f), 0.0f);
  EXPECT_EQ(pcf_visibility(depth, dir, 1e30f, 0.0f), 0.0f);
  for (std::uint16_t& v : depth.depth_half) v = 0;
  EXPECT_EQ(pcf_visibility(depth, dir, 0.0f, 0.0f), 1.0f);
  EXPECT_EQ(pcf_visibility(depth, dir, 0.01f, 0.02f), 1.0f);
}

TEST(ProbeWeights, Fallbacks) {
  TempDir dir;
  bake_scene(two_rooms(), dir);
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  world.stream_around({5, 2, 2}, 100);
  const auto snap = world.snapshot();
  // Deep inside the dividing wall no probe sees the point: trilinear fallback.
  const ProbeWeights inside = probe_weights(*snap, {5.0, 2.0, 2.0}, {0, 0, 0}, {});
  ASSERT_GT(inside.count, 0);
  EXPECT_EQ(inside.status, SampleStatus::visibility_fallback);
  float sum = 0;
  for (int i = 0; i < inside.count; ++i) sum += inside.taps[std::size_t(i)].weight;
  EXPECT_NEAR(sum, 1.0f, 1e-5f);
  // Outside every resident chunk, and non-finite positions: no taps, no crash.
  for (const std::array<double, 3>& p : {std::array<double, 3>{500, 2, 2}, std::array<double, 3>{-1e300, 0, 0},
                                         std::array<double, 3>{NAN, 1, 1}, std::array<double, 3>{INFINITY, 1, 1}}) {
    const ProbeWeights w = probe_weights(*snap, p, {0, 1, 0}, {});
    EXPECT_EQ(w.status, SampleStatus::outside);
    EXPECT_EQ(w.count, 0);
  }
  // Exactly on a probe: finite weights summing to one.
  const ProbeWeights on = probe_weights(*snap, {2.0, 2.0, 2.0}, {0, 1, 0}, {});
  sum = 0;
  for (int i = 0; i < on.count; ++i) {
    ASSERT_TRUE(std::isfinite(on.taps[std::size_t(i)].weight));
    sum += on.taps[std::size_t(i)].weight;
  }
  EXPECT_NEAR(sum, 1.0f, 1e-5f);
}

TEST(ProbeWorld, SamplingWhileAnotherThreadStreams) {
  TempDir dir;
  bake_scene(probeforge::testing::box_scene({-70, 1, 1}, {70, 3, 4}), dir);
  ProbeWorld world;
  ASSERT_TRUE(world.open(dir / "out"));
  std::atomic<bool> stop{false};
  std::thread streamer([&] {
    for (int i = 0; i < 16 && !stop; ++i) world.stream_around({i % 2 ? -60.0 : 60.0, 2, 2}, 30);
    stop = true;
  });
  std::atomic<int> sampled{0};
  auto sampler = [&] {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(-128, 128);
    while (!stop) {
      const auto snap = world.snapshot();  // held while sampling: chunks cannot vanish under us
      const ProbeWeights w = probe_weights(*snap, {ux(rng), 2, 2}, {0, 1, 0}, {});
      for (int i = 0; i < w.count; ++i)
        if (!std::isfinite(w.taps[std::size_t(i)].weight)) std::abort();
      ++sampled;
    }
  };
  std::thread a(sampler), b(sampler);
  streamer.join();
  a.join();
  b.join();
  EXPECT_GT(sampled.load(), 100);
}
