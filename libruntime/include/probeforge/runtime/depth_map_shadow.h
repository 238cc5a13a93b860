// Local-light shadows from a probe's own G-buffer depths, so relighting needs nothing the
// chunk does not store (the bake and the runtime relighter run the same code).
//
// The probe's 16 x 16 radial depths describe the free space around it as the probe sees
// it: a point p is "hidden" when it lies farther from the probe than the surface the probe
// sees in p's direction,
//   |p - probe| > depth(texel of p) * (1 + kRelativeMargin) + kAbsoluteMarginM,
// and a texel whose rays mostly escaped (sky fraction > 1/2) hides nothing. A G-buffer hit
// x is lit by a local light at L when no point of the segment x -> L is hidden, tested at
// kSegmentSteps evenly spaced points, skipping the first kStartSkipM + kStartSkipRelative *
// |x - probe| of the segment (those points sit on x's own surface, where the texel's mean
// depth is too coarse to decide).
//
// This is what stops a lamp lighting the far side of a wall (the talk's probes relit local
// lights unshadowed and listed "some light leaking" as a limitation). It errs dark where
// the probe cannot see: space hidden from the probe counts as solid, so a light around a
// corner from the probe lights nothing the probe sees past that corner. The accuracy
// table in the README measures what that costs against the path-traced reference.
#pragma once

#include <array>
#include <cstdint>

#include "probeforge/formats/chunk.h"

namespace probeforge::runtime {

struct ProbeDepthField {
  std::array<double, 3> probe{0, 0, 0};
  std::array<float, 16 * 16> depth{};  // radial depth per G-buffer texel; +inf where nothing blocks
};

inline constexpr float kRelativeMargin = 0.05f;
inline constexpr float kAbsoluteMarginM = 0.05f;
inline constexpr int kSegmentSteps = 24;
inline constexpr float kStartSkipM = 0.1f;
inline constexpr float kStartSkipRelative = 0.05f;

ProbeDepthField make_depth_field(const formats::ProbeGBuffer& gbuffer, const std::array<double, 3>& probe);

// Whether the probe sees free space up to p (see above).
bool point_hidden(const ProbeDepthField& field, const std::array<double, 3>& p);

// Whether a local light at `light` reaches the G-buffer hit `x` (see above).
bool light_reaches(const ProbeDepthField& field, const std::array<double, 3>& x, const std::array<double, 3>& light);

}  // namespace probeforge::runtime
