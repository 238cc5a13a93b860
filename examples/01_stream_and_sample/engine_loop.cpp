// A small engine loop over libruntime: a camera walks through the example scene; each frame
// it streams the chunks around the camera, relights a budget of probes, and samples a grid
// of points (a horizontal slice through both rooms); halfway through, the lamp changes (3x
// brighter and red) and the relighter brings the probes over. Prints per-frame timings and
// writes the last frame's slice as a PNG.
//
// Usage: engine_loop BAKED_DIR OUT.png
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_relighter.h"
#include "probeforge/runtime/probe_world.h"

namespace rt = probeforge::runtime;

namespace {

// The example scene's lights as the bake saw them (examples/room.json and make_example_scene):
// the sky gradient, the sun through the window and the lamp in the lit room.
rt::LightSet scene_lights(float lamp_scale, const std::array<float, 3>& lamp_tint) {
  rt::LightSet l;
  l.sky.kind = rt::SkyLight::Kind::gradient;
  l.sky.zenith = {0.3f, 0.5f, 1.0f};
  l.sky.horizon = {1.0f, 0.9f, 0.8f};
  l.sun.enabled = true;
  l.sun.to_sun = {0.0f, 0.6f, 0.8f};
  l.sun.irradiance = {3.0f, 2.85f, 2.7f};
  rt::LocalLight lamp;
  lamp.position = {61, 3, 6};
  lamp.intensity = {40 * lamp_scale * lamp_tint[0], 36 * lamp_scale * lamp_tint[1], 28 * lamp_scale * lamp_tint[2]};
  l.locals.push_back(lamp);
  return l;
}

// PNG writing with no library: 8-bit RGB, zlib "stored" (uncompressed) deflate blocks.
std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t c = 0) {
  c = ~c;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

bool write_png(const char* path, int w, int h, const std::vector<std::uint8_t>& rgb) {
  std::vector<std::uint8_t> raw;  // each row: filter byte 0, then the pixels
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgb.begin() + std::ptrdiff_t(y) * w * 3, rgb.begin() + std::ptrdiff_t(y + 1) * w * 3);
  }
  std::vector<std::uint8_t> z{0x78, 0x01};
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t v : raw) a = (a + v) % 65521, b = (b + a) % 65521;
  for (std::size_t off = 0; off < raw.size() || off == 0; off += 65535) {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - off);
    z.push_back(off + len >= raw.size() ? 1 : 0);
    z.insert(z.end(), {std::uint8_t(len), std::uint8_t(len >> 8), std::uint8_t(~len), std::uint8_t(~len >> 8)});
    z.insert(z.end(), raw.begin() + std::ptrdiff_t(off), raw.begin() + std::ptrdiff_t(off + len));
    if (len == 0) break;
  }
  const std::uint32_t adler = (b << 16) | a;
  z.insert(z.end(), {std::uint8_t(adler >> 24), std::uint8_t(adler >> 16), std::uint8_t(adler >> 8), std::uint8_t(adler)});
  std::FILE* f = std::fopen(path, "wb");
  if (!f) return false;
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    const std::uint32_t n = std::uint32_t(data.size());
    const std::uint8_t len[4] = {std::uint8_t(n >> 24), std::uint8_t(n >> 16), std::uint8_t(n >> 8), std::uint8_t(n)};
    std::fwrite(len, 1, 4, f);
    std::vector<std::uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    std::fwrite(body.data(), 1, body.size(), f);
    const std::uint32_t c = crc32(body.data(), body.size());
    const std::uint8_t cb[4] = {std::uint8_t(c >> 24), std::uint8_t(c >> 16), std::uint8_t(c >> 8), std::uint8_t(c)};
    std::fwrite(cb, 1, 4, f);
  };
  static const std::uint8_t signature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::fwrite(signature, 1, 8, f);
  chunk("IHDR", {std::uint8_t(w >> 24), std::uint8_t(w >> 16), std::uint8_t(w >> 8), std::uint8_t(w), std::uint8_t(h >> 24),
                 std::uint8_t(h >> 16), std::uint8_t(h >> 8), std::uint8_t(h), 8, 2, 0, 0, 0});
  chunk("IDAT", z);
  chunk("IEND", {});
  return std::fclose(f) == 0;
}

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: engine_loop BAKED_DIR OUT.png\n");
    return 2;
  }
  rt::ProbeWorld world;
  if (probeforge::formats::Status s = world.open(argv[1]); !s) {
    std::fprintf(stderr, "error: %s\n", s.message.c_str());
    return 1;
  }
  rt::RelighterSettings rs;
  rs.probes_per_update = 256;
  rs.blend_seconds = 0.2f;
  rs.threads = 2;
  rt::ProbeRelighter relighter(world, rs);
  relighter.set_lights(scene_lights(1, {1, 1, 1}));
  // The slice: 96 x 64 points at 1.2 m over the room's floor (x 58 .. 70, z 2 .. 10).
  const int gw = 96, gh = 64;
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<float, 3>> normals(std::size_t(gw * gh), {0, 1, 0});
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) points.push_back({58.1 + 11.8 * (i + 0.5) / gw, 1.2, 2.1 + 7.8 * (j + 0.5) / gh});
  std::vector<rt::IrradianceSample> samples(points.size());
  const int frames = 90, change_at = 30;
  const double dt = 1.0 / 30.0;
  double lit_red_before = 0, lit_red_after = 0;
  for (int frame = 0; frame < frames; ++frame) {
    const double s = double(frame) / (frames - 1);
    const std::array<double, 3> camera{59.0 + 10.0 * s, 1.7, 4.0 + 4.0 * s};
    auto t = std::chrono::steady_clock::now();
    const rt::StreamResult streamed = world.stream_around(camera, 40.0);
    const double stream_ms = ms_since(t);
    if (frame == change_at) relighter.set_lights(scene_lights(3, {1.0f, 0.2f, 0.1f}));
    relighter.set_areas_of_interest({{rt::AreaOfInterest::Kind::camera, camera, 8.0, 10.0f},
                                     {rt::AreaOfInterest::Kind::background, {0, 0, 0}, 0, 1.0f}});
    t = std::chrono::steady_clock::now();
    const rt::RelightUpdate u = relighter.update(dt);
    const double relight_ms = ms_since(t);
    t = std::chrono::steady_clock::now();
    const auto snapshot = world.snapshot();
    rt::sample_irradiance_batch(*snapshot, points.data(), normals.data(), points.size(), samples.data());
    const double sample_ms = ms_since(t);
    double lit_red = 0, lit_green = 0;
    for (std::size_t p = 0; p < points.size(); ++p)
      if (points[p][0] < 65.5) lit_red += samples[p].rgb[0], lit_green += samples[p].rgb[1];
    if (frame == change_at - 1) lit_red_before = lit_red / std::max(1e-9, lit_green);
    lit_red_after = lit_red / std::max(1e-9, lit_green);
    if (frame % 10 == 0 || frame == frames - 1)
      std::printf("frame %2d: camera (%.1f, %.1f, %.1f), %zu chunks (+%zu -%zu) %.2f ms, relit %zu (%zu blending) %.1f ms, "
                  "%zu samples %.2f ms\n",
                  frame, camera[0], camera[1], camera[2], streamed.resident, streamed.loaded, streamed.unloaded, stream_ms,
                  u.relit, u.blending, relight_ms, points.size(), sample_ms);
  }
  // The slice, tone-mapped (x / (1 + x)) and gamma-encoded.
  std::vector<std::uint8_t> rgb;
  for (const rt::IrradianceSample& s : samples)
    for (float v : s.rgb) rgb.push_back(std::uint8_t(std::lround(255.0 * std::pow(v / (1.0 + v), 1 / 2.2))));
  if (!write_png(argv[2], gw, gh, rgb)) {
    std::fprintf(stderr, "error: cannot write %s\n", argv[2]);
    return 1;
  }
  std::printf("red / green in the lit room: %.3f before the lamp changed, %.3f after\n", lit_red_before, lit_red_after);
  const bool redder = lit_red_after > 1.2 * lit_red_before;
  std::printf("wrote %s (%d x %d); engine loop: %s\n", argv[2], gw, gh, redder ? "ok" : "the relight did not show");
  return redder ? 0 : 1;
}
