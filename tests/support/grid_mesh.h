// A flat grid of 1 m quads for tessellator tests: small, closed-form, every LOD reachable
// with a camera close above it.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/runtime/tessellation_lod.h"

namespace probeforge::testing {

// A w x h grid of 1 m quads in the XZ plane (two triangles each), facing +Y, at height y0.
struct GridMesh {
  std::vector<std::array<float, 3>> positions;
  std::vector<std::uint32_t> indices;
  runtime::TessellationMesh view() const {
    return {positions.data(), positions.size(), indices.data(), indices.size() / 3};
  }
};

inline GridMesh grid_mesh(int w, int h, float y0 = 0) {
  GridMesh m;
  for (int j = 0; j <= h; ++j)
    for (int i = 0; i <= w; ++i) m.positions.push_back({float(i), y0, float(j)});
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::uint32_t a = std::uint32_t(j * (w + 1) + i), b = a + 1, c = a + std::uint32_t(w + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});  // counter-clockwise seen from +Y
    }
  return m;
}

}  // namespace probeforge::testing
