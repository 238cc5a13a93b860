// The runtime's threading model under ThreadSanitizer (tests/tsan/CMakeLists.txt): samplers
// on several threads while another thread streams chunks in and out, and while the
// relighter (itself on two threads) publishes relit SH. Runs on the example scene baked
// beforehand; the folder is the first argument.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_relighter.h"
#include "probeforge/runtime/probe_world.h"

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

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: runtime_threads_tsan BAKED_DIR\n");
    return 2;
  }
  g_folder = argv[1];
  return RUN_ALL_TESTS();
}
