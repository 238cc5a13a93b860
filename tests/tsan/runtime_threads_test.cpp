// The runtime's threading model under ThreadSanitizer (tests/tsan/CMakeLists.txt): samplers
// on several threads while another thread streams chunks in and out, and while the
// relighter (itself on two threads) publishes relit SH; and the tessellator's passes split
// across threads. Runs on the example scene baked beforehand; the folder is the first
// argument.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "probeforge/runtime/baked_folder.h"
#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_relighter.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/tessellation_chunks.h"
#include "probeforge/runtime/tessellation_morph.h"
#include "probeforge/runtime/tessellation_split.h"

namespace rt = probeforge::runtime;

namespace {

std::string g_folder;

// Samples a line through both rooms of the example scene until told to stop; counts samples
// that are not finite and non-negative.
void sample_until(const rt::ProbeWorld& world, const std::atomic<bool>& stop, std::atomic<int>& bad,
                  std::atomic<long>& count) {
  long n = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    const auto snap = world.snapshot();
    for (int i = 0; i < 64; ++i) {
      const rt::IrradianceSample s = rt::sample_irradiance(*snap, {58.5 + 11.0 * i / 64.0, 1.3, 5.2}, {0, 1, 0});
      for (float v : s.rgb)
        if (!std::isfinite(v) || v < 0) bad.fetch_add(1);
      ++n;
    }
  }
  count.fetch_add(n);
}

}  // namespace

TEST(RuntimeThreads, SamplersWhileAnotherThreadStreams) {
  rt::ProbeWorld world;
  ASSERT_TRUE(world.open(g_folder));
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0};
  std::atomic<long> count{0};
  std::vector<std::thread> samplers;
  for (int t = 0; t < 2; ++t) samplers.emplace_back([&] { sample_until(world, stop, bad, count); });
  for (int round = 0; round < 8; ++round) {
    world.stream_around({64, 2, 6}, 100);
    world.unload({0, 0, 0});
    world.load({0, 0, 0});
    world.stream_around({5000, 0, 0}, 1);
  }
  world.stream_around({64, 2, 6}, 100);
  stop = true;
  for (std::thread& t : samplers) t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(count.load(), 0);
}

TEST(RuntimeThreads, SamplersWhileRelightingAndStreaming) {
  rt::ProbeWorld world;
  ASSERT_TRUE(world.open(g_folder));
  world.stream_around({64, 2, 6}, 100);
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0};
  std::atomic<long> count{0};
  std::thread sampler([&] { sample_until(world, stop, bad, count); });
  std::thread streamer([&] {
    for (int i = 0; i < 20 && !stop.load(); ++i) {
      world.unload({1, 0, 0});
      world.load({1, 0, 0});
    }
  });
  rt::RelighterSettings rs;
  rs.probes_per_update = 64;
  rs.threads = 2;
  rs.blend_seconds = 0.1f;
  rt::ProbeRelighter relighter(world, rs);
  rt::LightSet lights;
  lights.sky.kind = rt::SkyLight::Kind::constant;
  lights.sky.zenith = {2, 1, 0.5f};
  relighter.set_lights(lights);
  std::size_t relit = 0;
  for (int i = 0; i < 10; ++i) relit += relighter.update(0.05).relit;
  streamer.join();
  stop = true;
  sampler.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(relit, 0u);
}

// The example's displaced floor, culled and tallied, tessellated and morphed as four parts on
// four threads at once (tessellation_lod.h, tessellation_split.h), against one thread: the
// same tallies and pools, and no race reported.
TEST(RuntimeThreads, TessellationPartsOnThreadsAtOnce) {
  rt::BakedFolder baked;
  ASSERT_TRUE(rt::open_baked_folder(g_folder, baked));
  std::vector<rt::LoadedChunk> chunks;
  for (const auto& e : baked.manifest.chunks) {
    rt::LoadedChunk c;
    ASSERT_TRUE(rt::load_chunk(baked, e.coord, {}, c));
    if (!c.view.tess_triangles.empty()) chunks.push_back(std::move(c));
  }
  ASSERT_FALSE(chunks.empty());
  std::vector<const probeforge::formats::ChunkView*> views;
  for (const rt::LoadedChunk& c : chunks) views.push_back(&c.view);
  const rt::TessellationBaseMesh base = rt::gather_tessellation_base_mesh(views, {0, 0, 0});
  const rt::TessellationMesh mesh = base.view();
  const rt::Displacement displace = [&](std::uint32_t t, float u, float v, const std::array<float, 3>& p) {
    return rt::material_displacement(base, t, u, v, p);
  };
  rt::LodSettings lod;
  lod.max_displacement_m = rt::max_material_displacement(base);
  const rt::TessellationCamera camera = rt::perspective_camera({63, 1.7, 5}, {1, -0.3, 0.1}, 70, 16.0 / 9.0, 1080);
  std::vector<rt::TriangleTally> tallies;
  const rt::TallyTotals totals = rt::cull_and_tally(mesh, camera, lod, tallies);
  // Cull and tally as four ranges at once: the same tallies.
  {
    std::vector<rt::TriangleTally> four_tallies(tallies.size());
    std::vector<rt::TallyTotals> part_totals(4);
    std::vector<std::thread> threads;
    const std::size_t n = tallies.size();
    for (std::size_t k = 0; k < 4; ++k)
      threads.emplace_back([&, k] {
        part_totals[k] = rt::cull_and_tally_triangles(mesh, camera, lod, four_tallies, n * k / 4, n * (k + 1) / 4);
      });
    for (std::thread& t : threads) t.join();
    rt::TallyTotals sum;
    for (const rt::TallyTotals& t : part_totals) sum += t;
    EXPECT_EQ(sum.visible, totals.visible);
    EXPECT_EQ(sum.indices, totals.indices);
    for (std::size_t t = 0; t < n; ++t) {
      ASSERT_EQ(four_tallies[t].lod, tallies[t].lod) << t;
      ASSERT_EQ(four_tallies[t].edge_lods, tallies[t].edge_lods) << t;
    }
  }
  const rt::PoolAllocation allocation = rt::allocate_pools(tallies, {});
  const std::vector<rt::TessellationWork> work = rt::setup_work(tallies, allocation);
  ASSERT_GT(allocation.allocated, 0u);
  std::vector<probeforge::formats::SubdVertex> one(allocation.vertices_used), four(allocation.vertices_used);
  std::vector<std::uint32_t> one_indices(allocation.indices_used), four_indices(allocation.indices_used);
  rt::tessellate(mesh, tallies, allocation, work, displace, one, one_indices);
  const std::uint64_t morphed = rt::morph(mesh, tallies, allocation, displace, one);
  const std::vector<rt::TessellationPart> parts =
      rt::split_tessellation(work, allocation, std::uint32_t(tallies.size()), 4);
  std::vector<std::uint64_t> written(parts.size(), 0);
  {
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < parts.size(); ++k)
      threads.emplace_back([&, k] {
        const rt::TessellationPart& p = parts[k];
        rt::tessellate_items(
            mesh, tallies, allocation,
            std::span<const rt::TessellationWork>(work).subspan(p.first_item, p.end_item - p.first_item), displace,
            four, four_indices);
        written[k] = rt::morph_triangles(mesh, tallies, allocation, displace, four, p.first_triangle, p.end_triangle);
      });
    for (std::thread& t : threads) t.join();
  }
  std::uint64_t sum = 0;
  for (const std::uint64_t w : written) sum += w;
  EXPECT_EQ(sum, morphed);
  EXPECT_GT(morphed, 0u);
  EXPECT_EQ(one_indices, four_indices);
  EXPECT_EQ(std::memcmp(one.data(), four.data(), one.size() * sizeof(probeforge::formats::SubdVertex)), 0);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: runtime_threads_tsan BAKED_DIR\n");
    return 2;
  }
  g_folder = argv[1];
  return RUN_ALL_TESTS();
}
