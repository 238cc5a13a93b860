// Sound queries on a baked two-room scene: earpoint distances against the exact distances
// to the walls, point-to-point visibility within a room and through a wall, and the clear
// errors (no sound in the bake, a point outside every chunk).
#include "probeforge/runtime/sound_occlusion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "../support/temp_dir.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/settings.h"

using namespace probeforge;
using probeforge::testing::TempDir;

namespace {

// Two rooms, x in [0, 6] and [6.2, 10], y in [0, 3], z in [0, 4], 20 cm walls all round.
void bake_rooms(const TempDir& dir, bool sound) {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {-0.2f, -0.2f, -0.2f}, {10.2f, 0, 4.2f});
  bake::append_box(p, idx, {-0.2f, 3, -0.2f}, {10.2f, 3.2f, 4.2f});
  bake::append_box(p, idx, {-0.2f, 0, -0.2f}, {0, 3, 4.2f});
  bake::append_box(p, idx, {10, 0, -0.2f}, {10.2f, 3, 4.2f});
  bake::append_box(p, idx, {0, 0, -0.2f}, {10, 3, 0});
  bake::append_box(p, idx, {0, 0, 4}, {10, 3, 4.2f});
  bake::append_box(p, idx, {6, 0, 0}, {6.2f, 3, 4});
  bake::add_node(doc, "rooms", bake::add_triangle_mesh(doc, "rooms", p, idx, bake::add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1})));
  bake::write_glb(doc, dir / "rooms.glb");
  std::vector<std::string> warnings;
  const bake::BakeSettings s = bake::parse_settings(
      {{"scene", "rooms.glb"}, {"sound", sound}, {"quality", "draft"}, {"sky", {{"color", {1, 1, 1}}}}}, "t.json",
      dir.path(), warnings);
  bake::run_bake(s, bake::BakeOptions{dir / "out", {}, {}});
}

// Distance from x along d to the inside of the box [lo, hi].
double to_walls(const std::array<double, 3>& x, const std::array<float, 3>& d, const std::array<double, 3>& lo,
                const std::array<double, 3>& hi) {
  double t = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (d[std::size_t(a)] > 1e-6f) t = std::min(t, (hi[std::size_t(a)] - x[std::size_t(a)]) / d[std::size_t(a)]);
    if (d[std::size_t(a)] < -1e-6f) t = std::min(t, (lo[std::size_t(a)] - x[std::size_t(a)]) / d[std::size_t(a)]);
  }
  return t;
}

// Bakes the rooms into dir/out and makes every chunk resident.
std::shared_ptr<const runtime::WorldSnapshot> baked_rooms(const TempDir& dir, bool sound, runtime::ProbeWorld& world) {
  bake_rooms(dir, sound);
  EXPECT_TRUE(world.open(dir / "out"));
  world.stream_around({5, 1.5, 2}, 100);
  return world.snapshot();
}

}  // namespace

TEST(SoundOcclusion, EarpointDistancesAreTheDistancesToTheWalls) {
  TempDir dir;
  runtime::ProbeWorld world;
  const auto snap = baked_rooms(dir, true, world);
  for (const std::array<double, 3>& x : {std::array<double, 3>{2.3, 1.4, 1.7}, {4.6, 2.2, 3.1}, {8.1, 0.9, 1.2}}) {
    std::vector<float> dist;
    const formats::Status es = runtime::earpoint_distances(*snap, x, {}, dist);
    ASSERT_TRUE(es) << es.message;
    const auto dirs = runtime::earpoint_directions(32);
    ASSERT_EQ(dist.size(), 32u);
    const bool left = x[0] < 6;
    std::vector<double> errors;
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const double exact = to_walls(x, dirs[i], {left ? 0.0 : 6.2, 0, 0}, {left ? 6.0 : 10.0, 3, 4});
      errors.push_back(std::fabs(dist[i] - exact) / exact);
    }
    std::sort(errors.begin(), errors.end());
    EXPECT_LT(errors[errors.size() / 2], 0.03) << x[0];  // median
    EXPECT_LT(errors.back(), 0.2) << x[0];              // worst: rays into a room corner
  }
}

TEST(SoundOcclusion, PointToPointHearsWithinARoomNotThroughAWall) {
  TempDir dir;
  runtime::ProbeWorld world;
  const auto snap = baked_rooms(dir, true, world);
  float v = -1;
  ASSERT_TRUE(runtime::sound_visibility(*snap, {1.3, 1.5, 1.1}, {5.1, 2.0, 3.2}, v));
  EXPECT_GT(v, 0.95f);
  ASSERT_TRUE(runtime::sound_visibility(*snap, {4.8, 1.5, 2.1}, {7.4, 1.5, 2.1}, v));
  EXPECT_LT(v, 0.05f);
  ASSERT_TRUE(runtime::sound_visibility(*snap, {7.4, 1.5, 2.1}, {4.8, 1.5, 2.1}, v));  // and back
  EXPECT_LT(v, 0.05f);
  // A start outside every chunk, a NaN end: errors, not guesses.
  EXPECT_EQ(runtime::sound_visibility(*snap, {500, 1, 1}, {1, 1, 1}, v).code, formats::ErrorCode::not_resident);
  EXPECT_EQ(runtime::sound_visibility(*snap, {1, 1, 1}, {std::nan(""), 1, 1}, v).code, formats::ErrorCode::bad_value);
  std::vector<float> dist;
  EXPECT_EQ(runtime::earpoint_distances(*snap, {1, 1, 1}, {0, 32}, dist).code, formats::ErrorCode::bad_value);
}

TEST(SoundOcclusion, WithoutSoundInTheBakeQueriesAreAClearError) {
  TempDir dir;
  runtime::ProbeWorld world;
  const auto snap = baked_rooms(dir, false, world);
  float v = 0;
  const formats::Status s = runtime::sound_visibility(*snap, {1.3, 1.5, 1.1}, {5.1, 2.0, 3.2}, v);
  EXPECT_EQ(s.code, formats::ErrorCode::missing_channel);
  EXPECT_NE(s.message.find("\"sound\": true"), std::string::npos) << s.message;
  std::vector<float> dist;
  EXPECT_EQ(runtime::earpoint_distances(*snap, {1.3, 1.5, 1.1}, {}, dist).code,
            formats::ErrorCode::missing_channel);
}
