// Reading an equirectangular OpenEXR sky (settings "sky": {"exr": "path.exr"}) into the
// runtime's EnvironmentMap (environment_sky.h says how directions map onto the image).
#pragma once

#include <filesystem>

#include "probeforge/runtime/environment_sky.h"

namespace probeforge::bake {

// Channels R, G and B (or Y alone, taken as grey), any pixel type, scanline or tiled; at
// most kMaxEnvironmentPixels pixels. Throws bake::Error naming the file for a missing or
// unreadable file, missing channels, a map that is too large, or a NaN, infinite or
// negative pixel (with its coordinates).
inline constexpr long long kMaxEnvironmentPixels = 16384LL * 8192LL;
runtime::EnvironmentMap load_environment_exr(const std::filesystem::path& path);

}  // namespace probeforge::bake
