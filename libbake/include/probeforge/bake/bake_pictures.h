// Pictures of a bake for a person to look at rather than read:
//  - an OpenEXR atlas of chosen probes' G-buffer channels (albedo, normal, sky and sun
//    visibility, depth) and one of their bordered weighting depth maps;
//  - orthographic views (top, front, side) of cells and probes over the scene's
//    silhouette, as PNG: cell outlines coloured by depth, probes green (kept), orange
//    (relocated) or red (pruned);
//  - a top-down view of a mesh's slivers.
// Files are written atomically; errors throw bake::Error naming the file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/sliver_metrics.h"
#include "probeforge/formats/chunk.h"

namespace probeforge::bake {

struct AtlasProbe {
  const formats::ProbeGBuffer* gbuffer = nullptr;
  const formats::ProbeDepth* depth = nullptr;
};

// PREFIX_gbuffer.exr (16 x 16 tiles side by side; layers albedo.RGB, normal.XYZ, sky.Y,
// sun.Y, depth.Y) and PREFIX_depth.exr (26 x 26 tiles, depth.Y). Returns the paths written.
std::vector<std::filesystem::path> write_probe_atlas(const std::string& prefix, const std::vector<AtlasProbe>& probes);

struct PictureCell {
  Vec3d lo, hi;
  int level = 0;
};

enum class ProbeState { kept, relocated, pruned };

struct PictureProbe {
  Vec3d position;
  ProbeState state = ProbeState::kept;
};

// PREFIX_top.png, PREFIX_front.png, PREFIX_side.png, framed on [bounds_min, bounds_max]
// with the longest side `pixels` wide. `silhouette` may be null. Returns the paths.
std::vector<std::filesystem::path> write_orthographic_views(const std::string& prefix, const Scene* silhouette,
                                                            const std::vector<PictureCell>& cells,
                                                            const std::vector<PictureProbe>& probes,
                                                            const Vec3d& bounds_min, const Vec3d& bounds_max,
                                                            int pixels = 1024);

// A top-down view (PNG) of a mesh with its slivers drawn over it: outlines and a dot at
// each flagged triangle's centroid, red needles, yellow caps, magenta degenerate triangles.
std::filesystem::path write_sliver_picture(const std::filesystem::path& path, const std::vector<Vec3d>& positions,
                                           const std::vector<std::array<std::uint32_t, 3>>& triangles,
                                           const std::vector<SliverClass>& classes, int pixels = 1024);

}  // namespace probeforge::bake
