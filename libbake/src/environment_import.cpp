#include "probeforge/bake/environment_import.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <cmath>
#include <string>
#include <vector>

#include "probeforge/bake/error.h"

namespace probeforge::bake {

runtime::EnvironmentMap load_environment_exr(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(name + ": sky.exr: no such file");
  std::vector<float> rgb;
  int width = 0, height = 0;
  try {
    Imf::InputFile file(name.c_str());
    const Imath::Box2i window = file.header().dataWindow();
    const long long w = (long long)window.max.x - window.min.x + 1, h = (long long)window.max.y - window.min.y + 1;
    if (w <= 0 || h <= 0) throw Error(name + ": sky.exr: empty image");
    if (w * h > kMaxEnvironmentPixels)
      throw Error(name + ": sky.exr: " + std::to_string(w) + " x " + std::to_string(h) + " pixels is more than the " +
                  std::to_string(kMaxEnvironmentPixels) + " an environment map may have");
    width = int(w);
    height = int(h);
    const Imf::ChannelList& channels = file.header().channels();
    const bool has_rgb = channels.findChannel("R") && channels.findChannel("G") && channels.findChannel("B");
    const bool has_y = channels.findChannel("Y") != nullptr;
    if (!has_rgb && !has_y) throw Error(name + ": sky.exr: needs channels R, G and B (or Y)");
    rgb.assign(std::size_t(w * h) * 3, 0.0f);
    Imf::FrameBuffer fb;
    const std::size_t xs = sizeof(float) * 3, ys = xs * std::size_t(w);
    char* base = reinterpret_cast<char*>(rgb.data());
    if (has_rgb) {
      fb.insert("R", Imf::Slice::Make(Imf::FLOAT, base, window, xs, ys));
      fb.insert("G", Imf::Slice::Make(Imf::FLOAT, base + sizeof(float), window, xs, ys));
      fb.insert("B", Imf::Slice::Make(Imf::FLOAT, base + 2 * sizeof(float), window, xs, ys));
    } else {
      fb.insert("Y", Imf::Slice::Make(Imf::FLOAT, base, window, xs, ys));
    }
    file.setFrameBuffer(fb);
    file.readPixels(window.min.y, window.max.y);
    if (!has_rgb)
      for (std::size_t i = 0; i < rgb.size(); i += 3) rgb[i + 1] = rgb[i + 2] = rgb[i];
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(name + ": sky.exr: not a readable OpenEXR file (" + e.what() + ")");
  }
  for (std::size_t i = 0; i < rgb.size(); ++i)
    if (!std::isfinite(rgb[i]) || rgb[i] < 0) {
      const std::size_t px = i / 3;
      throw Error(name + ": sky.exr: pixel (" + std::to_string(px % std::size_t(width)) + ", " +
                  std::to_string(px / std::size_t(width)) + ") is " + (std::isfinite(rgb[i]) ? "negative" : "not finite"));
    }
  runtime::EnvironmentMap map;
  if (!runtime::make_environment_map(width, height, std::move(rgb), map)) throw Error(name + ": sky.exr: unusable image");
  return map;
}

}  // namespace probeforge::bake
