// An equirectangular (latitude-longitude) sky: the bake loads it from OpenEXR, an engine may
// hand in its own pixels to relight with.
//
// Mapping (+Y up): a unit direction w has longitude phi = atan2(w.x, -w.z) in (-pi, pi] and
// polar angle theta = acos(w.y) in [0, pi]; it sits at u = (phi + pi) / (2 pi), v = theta / pi
// of the image, u along a row (left to right), v down the rows (row 0 is the zenith). So the
// image's centre column looks along -Z, three quarters across along +X, and its left and
// right edges along +Z.
//
// Two lookups:
// - environment_radiance(map, w): bilinear in (u, v), wrapping in u; what a ray of the
//   reference path tracer sees;
// - map.texel_mean[t]: the mean radiance over G-buffer texel t's solid angle (16 x 16
//   octahedral map), what relighting uses, so a bright sun in a large map is neither missed
//   nor aliased by one lookup a texel. Computed by splitting every pixel into k x k equal-
//   angle parts (k such that the map is at least 512 parts wide) and adding each part's
//   exact solid angle, (dphi) (cos theta0 - cos theta1), times the pixel's radiance to the
//   texel holding its centre.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace probeforge::runtime {

struct EnvironmentMap {
  int width = 0, height = 0;
  std::vector<float> rgb;                    // width * height * 3, row after row, linear radiance
  std::array<std::array<float, 3>, 256> texel_mean{};  // per G-buffer texel (see above)
};

// Takes the pixels; fills texel_mean. Returns false (and leaves `out` empty) unless width
// and height are positive, rgb has width * height * 3 values, and every value is finite and
// not negative.
bool make_environment_map(int width, int height, std::vector<float> rgb, EnvironmentMap& out);

std::array<float, 3> environment_radiance(const EnvironmentMap& map, const std::array<float, 3>& direction);

}  // namespace probeforge::runtime
