#include "probeforge/bake/bake_memory.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>

#include "probeforge/bake/error.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::bake {
namespace {

// What one probe record costs in a chunk (the per-probe sections, as encoded).
constexpr std::uint64_t kChunkBytesPerProbe =
    sizeof(formats::Probe) + sizeof(formats::ProbeGBuffer) + sizeof(formats::ProbeDepth) + sizeof(runtime::Sh9Rgb);
// Triangle, three positions' share and Embree's BVH nodes: about 200 bytes a triangle.
constexpr std::uint64_t kSceneBytesPerTriangle = 200;
// The process before it holds any scene: code, libraries, TBB and Embree start-up.
constexpr std::uint64_t kBaselineBytes = 32ull << 20;

std::string gib(std::uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f GiB", double(bytes) / double(1ull << 30));
  return text;
}

}  // namespace

BakeMemoryEstimate estimate_bake_memory(const Scene& scene, const ProbePlacement& placed, bool irradiance_maps) {
  BakeMemoryEstimate e;
  e.probes = placed.to_capture.size();
  std::map<ChunkCoord, std::uint32_t> finest_level;
  for (const OctreeLeaf& leaf : placed.octree.leaves) {
    std::uint32_t& level = finest_level[chunk_of_leaf(leaf, placed.octree.depth)];
    level = std::max<std::uint32_t>(level, leaf.level);
  }
  for (const auto& [coord, level] : finest_level) e.cell_lut_bytes += 4ull << (3 * level);
  e.scene_bytes = std::uint64_t(scene.triangles.size()) * kSceneBytesPerTriangle;
  const std::uint64_t per_probe = kChunkBytesPerProbe + (irradiance_maps ? sizeof(formats::ProbeIrradiance) : 0);
  const std::uint64_t chunks = e.probes * per_probe + e.cell_lut_bytes;
  const std::uint64_t assembly = e.probes * sizeof(CapturedProbe) + chunks;
  // The lighting pass: the chunks twice (as data and as the runtime's view), two SH sets,
  // and with irradiance maps each probe's map in floats (256 texels x RGB).
  const std::uint64_t lighting =
      2 * chunks + e.probes * (2 * sizeof(runtime::Sh9Rgb) + (irradiance_maps ? 256 * 3 * sizeof(float) : 0));
  e.peak_bytes = kBaselineBytes + e.scene_bytes + std::max(assembly, lighting);
  return e;
}

std::uint64_t physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? std::uint64_t(pages) * std::uint64_t(page) : 0;
}

void check_bake_memory(const BakeMemoryEstimate& e, std::uint64_t limit_bytes, const char* limit_source) {
  if (limit_bytes == 0 || e.peak_bytes <= limit_bytes) return;
  throw Error("the bake would need about " + gib(e.peak_bytes) + " of memory (" + std::to_string(e.probes) +
              " probes at " + std::to_string((kChunkBytesPerProbe + sizeof(CapturedProbe) + 1023) / 1024) +
              " KiB each through capture and lighting, cell LUTs " + gib(e.cell_lut_bytes) + "), more than " +
              limit_source + " (" + gib(limit_bytes) +
              "): raise probes.min_spacing or probes.filler_spacing, bake smaller bounds, or set max_memory_gib");
}

}  // namespace probeforge::bake
