// How much memory a bake will need, estimated from the probe placement before any probe is
// captured, so that a bake that cannot fit fails at once with an error that says what to
// change, instead of allocating for minutes and being killed by the system.
//
// The model (measured against the report's peak_resident_bytes, see the README) follows the
// two peaks of run_bake: chunk assembly holds every capture and its chunk copy, lighting
// holds the chunks and the runtime's view of them (a second copy) plus two SH buffers. Each
// chunk's cell LUT is dense at its finest level, 4 bytes x (2^level)^3, up to 64 MiB.
#pragma once

#include <cstdint>

#include "probeforge/bake/probe_placement.h"

namespace probeforge::bake {

struct BakeMemoryEstimate {
  std::uint64_t probes = 0;           // probes to capture
  std::uint64_t cell_lut_bytes = 0;   // every chunk's cell LUT, at its finest leaf level
  std::uint64_t scene_bytes = 0;      // triangles, positions and the ray-tracing BVH
  std::uint64_t peak_bytes = 0;       // the larger of the two peaks, plus the scene and the process
};

// `irradiance_maps`: the bake will write PROBE_IRRADIANCE (a map a probe in the chunks, and
// the lighting pass's float maps while it convolves them).
BakeMemoryEstimate estimate_bake_memory(const Scene& scene, const ProbePlacement& placed, bool irradiance_maps = false);

// Physical memory of this machine (0 if the system does not say).
std::uint64_t physical_memory_bytes();

// Throws bake::Error when the estimate passes `limit_bytes`, naming the numbers and the
// settings that bring them down.
void check_bake_memory(const BakeMemoryEstimate& estimate, std::uint64_t limit_bytes, const char* limit_source);

}  // namespace probeforge::bake
