// The capture benchmark: capture throughput next to Embree's raw throughput for the same
// rays, in one run, so the ratio says how much the capture adds on top of ray casting.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {

// Places the probes as the bake would, then times (best of `repetitions`) the full capture
// (without the sun, so both sides cast the same ray sets) and the bare Embree loop. Returns
// one JSON object per variant: {"suite": "capture", "scene", "variant": "capture" or
// "embree_bare_loop", "probes", "rays", "wall_seconds", "rays_per_s", "rays_per_s_per_core"}
// plus "ratio_to_bare_loop" on the capture row.
nlohmann::json benchmark_capture(const Scene& scene, const std::string& name, const BakeSettings& settings,
                                 int repetitions);

}  // namespace probeforge::bake
