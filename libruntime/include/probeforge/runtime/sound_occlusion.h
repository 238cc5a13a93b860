// Sound occlusion queries against the probes' radial depth maps (the talk's "Bonus: Sound
// Occlusion"). Only for chunks baked with the sound effect on ("sound": true in the bake
// settings; channel bit kChannelSound); otherwise the call fails with missing_channel.
//
// - sound_visibility(start, end): the start point's cell probes, weighted as the sampler
//   weights them (trilinear x PCF, no normal), each tested against the end point: a probe
//   "hears" the end when the end is no farther from it than its stored depth in that
//   direction (2 x 2 PCF of the 24 x 24 map excluding water, depth bias 0.05 m). Returns
//   the weighted mean in [0, 1]: 1 in a shared room, 0 behind a wall.
// - earpoint_distances(position): for each of `directions` unit directions around the point
//   (a Fibonacci sphere, earpoint_directions()), the radial distance to the nearest surface:
//   a ray from the point is marched against every probe of its cell (the talk's "raycast in
//   each direction against every probe depth plane"): it hits at the first point the probe
//   sees as behind its surface (bilinear depth of the 24 x 24 map, 1 cm bias), refined by
//   bisection. Of the probes' hits the one nearest its own probe is kept (the talk: "use
//   hit closest to surface depth pos"; a texel's footprint grows with distance, so the
//   nearest probe resolves the surface best). max_distance_m where no probe finds a hit.
//   Measured on the test's two rooms: mean error 2.3%, worst 12.5% (rays into corners).
#pragma once

#include <array>
#include <vector>

#include "probeforge/formats/status.h"
#include "probeforge/runtime/probe_world.h"

namespace probeforge::runtime {

formats::Status sound_visibility(const WorldSnapshot& world, const std::array<double, 3>& start,
                                 const std::array<double, 3>& end, float& visibility);

struct EarpointOptions {
  int directions = 32;
  float max_distance_m = 32;
};

std::vector<std::array<float, 3>> earpoint_directions(int count);

// `distances_m` gets one value per earpoint_directions(options.directions) entry.
formats::Status earpoint_distances(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const EarpointOptions& options, std::vector<float>& distances_m);

}  // namespace probeforge::runtime
