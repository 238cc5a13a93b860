// The sampler's fused paths (AVX2, AVX-512: each this processor has) against the portable
// path through probe_weights(), and batch calls against single calls, on a real bake: two
// lit rooms whose dividing wall sits on a chunk border, so batches cross chunks.
#include "probeforge/runtime/irradiance_sampler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "../support/temp_dir.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/runtime/probe_world.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::TempDir;

namespace {

// Rooms x = [59, 64) and (64, 69], split by a wall at x = 63.9 .. 64.1, a lamp in each.
void bake_rooms(const TempDir& dir, bool irradiance_map = false, bool sh_band4 = false) {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {58.5f, -0.5f, -0.5f}, {69.5f, 0.0f, 4.5f});  // floor
  bake::append_box(p, idx, {58.5f, 4.0f, -0.5f}, {69.5f, 4.5f, 4.5f});   // ceiling
  bake::append_box(p, idx, {58.5f, 0.0f, -0.5f}, {59.0f, 4.0f, 4.5f});
  bake::append_box(p, idx, {69.0f, 0.0f, -0.5f}, {69.5f, 4.0f, 4.5f});
  bake::append_box(p, idx, {59.0f, 0.0f, -0.5f}, {69.0f, 4.0f, 0.0f});
  bake::append_box(p, idx, {59.0f, 0.0f, 4.0f}, {69.0f, 4.0f, 4.5f});
  bake::append_box(p, idx, {63.9f, 0.0f, 0.0f}, {64.1f, 4.0f, 4.0f});
  bake::add_node(doc, "rooms", bake::add_triangle_mesh(doc, "rooms", p, idx, bake::add_material(doc, "m", {0.6f, 0.5f, 0.4f, 1})));
  bake::add_light(doc, "left", "point", {1, 0.8f, 0.6f}, 30, {61.5, 2.5, 2});
  bake::add_light(doc, "right", "point", {0.5f, 0.7f, 1}, 10, {66.5, 1.5, 3});
  bake::write_glb(doc, dir / "scene.glb");
  std::vector<std::string> warnings;
  const nlohmann::json settings{
      {"scene", (dir / "scene.glb").string()}, {"quality", "draft"}, {"bounces", 1}, {"irradiance_map", irradiance_map},
      {"sh_band4", sh_band4}};
  bake::run_bake(bake::parse_settings(settings, "test", dir.path(), warnings), bake::BakeOptions{dir / "out", {}, {}});
}

// The rooms baked, both chunks resident.
struct BakedRooms {
  TempDir dir;
  ProbeWorld world;
  std::shared_ptr<const WorldSnapshot> snap;
  explicit BakedRooms(bool irradiance_map = false, bool sh_band4 = false) {
    bake_rooms(dir, irradiance_map, sh_band4);
    EXPECT_TRUE(world.open(dir / "out"));
    world.stream_around({64, 2, 2}, 100);
    snap = world.snapshot();
  }
};

struct Points {
  std::vector<std::array<double, 3>> positions;
  std::vector<std::array<float, 3>> normals;
};

// Random points in and around the rooms, with random (some zero, some unnormalised)
// normals, and the hard cases: on the chunk border, on cell faces, on probes, in the wall,
// outside every chunk, non-finite.
Points test_points(const WorldSnapshot& world) {
  Points pts;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<float> g;
  auto normal = [&](int i) -> std::array<float, 3> {
    if (i % 7 == 0) return {0, 0, 0};
    const float scale = i % 5 == 0 ? 3.0f : 1.0f;  // the sampler normalises
    std::array<float, 3> n{g(rng), g(rng), g(rng)};
    const float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) + 1e-9f;
    return {scale * n[0] / l, scale * n[1] / l, scale * n[2] / l};
  };
  for (int i = 0; i < 3000; ++i) {
    pts.positions.push_back({58 + 12 * u(rng), -0.5 + 5 * u(rng), -0.5 + 5 * u(rng)});
    pts.normals.push_back(normal(i));
  }
  for (int i = 0; i < 200; ++i) {
    pts.positions.push_back({64.0, 4 * u(rng), 4 * u(rng)});  // the chunk border
    pts.positions.push_back({std::floor(58 + 12 * u(rng)), 4 * u(rng), std::floor(4 * u(rng))});  // cell faces
    pts.normals.push_back(normal(i));
    pts.normals.push_back(normal(i + 1));
  }
  for (const auto& [key, chunk] : world.chunks)
    for (std::uint32_t i = 0; i < chunk->view.probes.size(); i += 7) {
      auto p = probe_position(*chunk, i);
      for (int a = 0; a < 3; ++a) p[std::size_t(a)] += 64.0 * key[std::size_t(a)];
      pts.positions.push_back(p);  // exactly on a probe
      pts.normals.push_back(normal(int(i)));
    }
  for (const std::array<double, 3>& p : {std::array<double, 3>{64.0, 2.0, 2.0}, std::array<double, 3>{500, 2, 2},
                                         std::array<double, 3>{-1e300, 0, 0}, std::array<double, 3>{NAN, 1, 1},
                                         std::array<double, 3>{62, INFINITY, 1}}) {
    pts.positions.push_back(p);
    pts.normals.push_back({0, 1, 0});
  }
  return pts;
}

std::vector<ProbeWeightSettings> variants(SamplerPath path = SamplerPath::fastest, bool sh_band4 = false) {
  std::vector<ProbeWeightSettings> v;
  for (bool pcf : {true, false})
    for (bool direction : {true, false}) {
      ProbeWeightSettings s;
      s.pcf = pcf;
      s.direction_weight = direction;
      s.sh_band4 = sh_band4;
      s.path = path;
      v.push_back(s);
    }
  return v;
}

// The fused paths this processor runs (none off x86-64, or without AVX2 and FMA).
std::vector<SamplerPath> fused_paths() {
  std::vector<SamplerPath> paths;
  for (SamplerPath p : {SamplerPath::avx2, SamplerPath::avx512}) {
    ProbeWeightSettings s;
    s.path = p;
    if (sampler_path_used(s) == p) paths.push_back(p);
  }
  return paths;
}

}  // namespace

TEST(IrradianceSampler, BatchAndSingleCallsAgreeBitForBit) {
  const BakedRooms rooms;
  const auto& snap = rooms.snap;
  ASSERT_GE(snap->chunks.size(), 2u);
  const Points pts = test_points(*snap);
  std::vector<SamplerPath> paths = fused_paths();
  paths.push_back(SamplerPath::portable);
  for (SamplerPath path : paths)
  for (const ProbeWeightSettings& s : variants(path)) {
    SCOPED_TRACE(sampler_path_name(path));
    std::vector<IrradianceSample> batch(pts.positions.size());
    sample_irradiance_batch(*snap, pts.positions.data(), pts.normals.data(), pts.positions.size(), batch.data(), s);
    int lit = 0;
    for (std::size_t i = 0; i < pts.positions.size(); ++i) {
      const IrradianceSample one = sample_irradiance(*snap, pts.positions[i], pts.normals[i], s);
      ASSERT_EQ(one.status, batch[i].status) << "point " << i;
      ASSERT_EQ(std::memcmp(one.rgb.data(), batch[i].rgb.data(), sizeof one.rgb), 0) << "point " << i;
      lit += one.rgb[0] > 0;
    }
    EXPECT_GT(lit, 1000);
  }
}

namespace {

// The fast path computes the same weights as probe_weights() in another order of sums and
// with fused multiply-adds in the blend: the same status everywhere and irradiance equal to
// float rounding. With sh_band4, on rooms baked with band 4, read with it.
void expect_fused_paths_agree_with_the_portable_one(bool sh_band4) {
  const BakedRooms rooms(false, sh_band4);
  const auto& snap = rooms.snap;
  const Points pts = test_points(*snap);
  float brightest = 0;
  for (std::size_t i = 0; i < pts.positions.size(); ++i)
    brightest = std::max(brightest, sample_irradiance_portable(*snap, pts.positions[i], pts.normals[i]).rgb[0]);
  ASSERT_GT(brightest, 0.0f);
#if defined(__x86_64__)
  EXPECT_FALSE(fused_paths().empty()) << "an x86-64 processor without AVX2 and FMA: only the portable path ran";
#endif
  for (SamplerPath path : fused_paths())
  for (const ProbeWeightSettings& s : variants(path, sh_band4)) {
    SCOPED_TRACE(sampler_path_name(path));
    int counts[3] = {0, 0, 0};
    for (std::size_t i = 0; i < pts.positions.size(); ++i) {
      const IrradianceSample fast = sample_irradiance(*snap, pts.positions[i], pts.normals[i], s);
      const IrradianceSample slow = sample_irradiance_portable(*snap, pts.positions[i], pts.normals[i], s);
      ASSERT_EQ(fast.status, slow.status) << "point " << i << " pcf " << s.pcf << " direction " << s.direction_weight;
      ++counts[int(fast.status)];
      for (int k = 0; k < 3; ++k) {
        ASSERT_TRUE(std::isfinite(fast.rgb[std::size_t(k)]));
        EXPECT_NEAR(fast.rgb[std::size_t(k)], slow.rgb[std::size_t(k)],
                    2e-5f * std::fabs(slow.rgb[std::size_t(k)]) + 1e-6f * brightest)
            << "point " << i << " channel " << k;
      }
    }
    EXPECT_GT(counts[int(SampleStatus::ok)], 1000);
    EXPECT_GT(counts[int(SampleStatus::outside)], 3);
    if (s.pcf) {
      EXPECT_GT(counts[int(SampleStatus::visibility_fallback)], 0);  // points inside the wall
    }
  }
}

}  // namespace

TEST(IrradianceSampler, FastPathAgreesWithTheProbeWeightsPath) { expect_fused_paths_agree_with_the_portable_one(false); }

// Band 4 is read by the fused paths too, to the same rounding; and it changes the result.
TEST(IrradianceSampler, FastPathAgreesWithTheProbeWeightsPathWithBandFour) {
  expect_fused_paths_agree_with_the_portable_one(true);
  const BakedRooms rooms(false, true);
  const Points pts = test_points(*rooms.snap);
  ProbeWeightSettings without4;
  without4.sh_band4 = false;
  int differ = 0;
  for (std::size_t i = 0; i < pts.positions.size(); ++i)
    differ += sample_irradiance(*rooms.snap, pts.positions[i], pts.normals[i]).rgb !=
              sample_irradiance(*rooms.snap, pts.positions[i], pts.normals[i], without4).rgb;
  EXPECT_GT(differ, int(pts.positions.size()) / 2);
}

// Asking for a path picks it where the processor has it, else the next slower one it has;
// the portable path is sample_irradiance_portable() bit for bit, and irradiance maps are
// read by it alone.
TEST(IrradianceSampler, AskingForAPathGivesItOrTheNextSlowerOne) {
  ProbeWeightSettings s;
  const SamplerPath fastest = sampler_path_used(s);
  EXPECT_NE(fastest, SamplerPath::fastest);
  for (SamplerPath asked : {SamplerPath::portable, SamplerPath::avx2, SamplerPath::avx512}) {
    s.path = asked;
    EXPECT_EQ(sampler_path_used(s), std::uint8_t(asked) <= std::uint8_t(fastest) ? asked : fastest)
        << sampler_path_name(asked);
  }
  s.path = SamplerPath::avx512;
  s.irradiance_map = true;
  EXPECT_EQ(sampler_path_used(s), SamplerPath::portable);

  const BakedRooms rooms;
  const Points pts = test_points(*rooms.snap);
  ProbeWeightSettings portable;
  portable.path = SamplerPath::portable;
  std::vector<IrradianceSample> batch(pts.positions.size());
  sample_irradiance_batch(*rooms.snap, pts.positions.data(), pts.normals.data(), pts.positions.size(), batch.data(),
                          portable);
  for (std::size_t i = 0; i < pts.positions.size(); ++i) {
    const IrradianceSample slow = sample_irradiance_portable(*rooms.snap, pts.positions[i], pts.normals[i]);
    ASSERT_EQ(slow.status, batch[i].status) << "point " << i;
    ASSERT_EQ(std::memcmp(slow.rgb.data(), batch[i].rgb.data(), sizeof slow.rgb), 0) << "point " << i;
  }
}

// With irradiance maps baked and asked for, the sampler reads them (same weights, so the
// same statuses, and values near the SH's for these lamp-lit rooms); once a relighter has
// published SH for a chunk, its maps are stale and the sampler reads the SH again.
TEST(IrradianceSampler, ReadsIrradianceMapsWhenAskedUntilTheChunkIsRelit) {
  BakedRooms rooms(true);
  ProbeWorld& world = rooms.world;
  auto snap = rooms.snap;
  const Points pts = test_points(*snap);
  ProbeWeightSettings maps;
  maps.irradiance_map = true;
  int differ = 0, compared = 0;
  std::vector<double> ratio;
  for (std::size_t i = 0; i < pts.positions.size(); ++i) {
    const IrradianceSample a = sample_irradiance(*snap, pts.positions[i], pts.normals[i], maps);
    const IrradianceSample b = sample_irradiance(*snap, pts.positions[i], pts.normals[i]);
    ASSERT_EQ(a.status, b.status) << "point " << i;
    for (float v : a.rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0);
    if (b.rgb[0] > 1e-3f) {
      ++compared;
      differ += a.rgb[0] != b.rgb[0];
      ratio.push_back(a.rgb[0] / b.rgb[0]);
    }
  }
  ASSERT_GT(compared, 1000);
  EXPECT_GT(differ, compared / 2);  // the maps, not the SH
  std::sort(ratio.begin(), ratio.end());
  EXPECT_NEAR(ratio[ratio.size() / 2], 1.0, 0.1);  // the same light, represented two ways
  // Relit SH (here: the baked SH doubled) for one chunk: the map path reads them there.
  const LoadedChunk* relit = snap->find({0, 0, 0});  // the left room
  ASSERT_NE(relit, nullptr);
  auto doubled = std::make_shared<std::vector<formats::ProbeSh>>(relit->view.sh.begin(), relit->view.sh.end());
  for (formats::ProbeSh& sh : *doubled)
    for (float& c : sh.coeff) c *= 2;
  world.publish_relit_sh({{relit, doubled}});
  snap = world.snapshot();
  int in_relit = 0;
  for (std::size_t i = 0; i < pts.positions.size(); ++i) {
    const IrradianceSample a = sample_irradiance(*snap, pts.positions[i], pts.normals[i], maps);
    const IrradianceSample b = sample_irradiance(*snap, pts.positions[i], pts.normals[i]);
    CellLocation loc;
    if (!locate_cell(*snap, pts.positions[i], loc) || loc.chunk != relit || a.status == SampleStatus::outside) continue;
    ++in_relit;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(a.rgb[std::size_t(k)], b.rgb[std::size_t(k)], 1e-5f * std::fabs(b.rgb[std::size_t(k)]) + 1e-7f);
  }
  EXPECT_GT(in_relit, 100);
}
