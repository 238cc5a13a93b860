#include "probeforge/runtime/sound_occlusion.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/probe_weights.h"

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;
using fmt::ErrorCode;
using fmt::Status;

constexpr float kSoundDepthBiasM = 0.05f;
constexpr float kEarpointBiasM = 0.01f;

Status weights_for_sound(const WorldSnapshot& world, const std::array<double, 3>& p, ProbeWeights& out) {
  CellLocation loc;
  if (!locate_cell(world, p, loc))
    return Status::fail(ErrorCode::not_resident, "sound query: no resident chunk covers the point");
  if (!(loc.chunk->view.header.channel_mask & fmt::kChannelSound))
    return Status::fail(ErrorCode::missing_channel,
                        "sound query: the chunk was baked without sound (bake with \"sound\": true)");
  ProbeWeightSettings s;
  s.direction_weight = false;
  out = probe_weights(world, p, {0, 0, 0}, s);
  return Status::success();
}

// Bilinear depth of the bordered 24 x 24 map in direction w (the border makes every 2 x 2
// footprint readable); a texel with no hit reads as far away, not as 65504 m averaged in.
float depth_at(const fmt::ProbeDepth& d, const std::array<float, 3>& w) {
  const DepthFootprint f = depth_footprint(w);
  float sum = 0;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const float v = bordered_depth(d, f.i0 + dx, f.j0 + dy);
      if (!(v < 65000.0f)) return 1e30f;
      sum += (dx ? f.ax : 1.0f - f.ax) * (dy ? f.ay : 1.0f - f.ay) * v;
    }
  return sum;
}

struct ProbeRef {
  std::array<double, 3> position;
  const fmt::ProbeDepth* depth;
};

// Whether q lies behind the surface the probe sees in q's direction.
bool behind(const ProbeRef& p, const std::array<double, 3>& q) {
  const double v[3] = {q[0] - p.position[0], q[1] - p.position[1], q[2] - p.position[2]};
  const double r = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(r > 1e-6)) return false;
  return r > double(depth_at(*p.depth, {float(v[0] / r), float(v[1] / r), float(v[2] / r)})) + kEarpointBiasM;
}

}  // namespace

Status sound_visibility(const WorldSnapshot& world, const std::array<double, 3>& start, const std::array<double, 3>& end,
                        float& visibility) {
  visibility = 0;
  for (double v : end)
    if (!std::isfinite(v)) return Status::fail(ErrorCode::bad_value, "sound query: the end point is not finite");
  ProbeWeights w;
  if (Status s = weights_for_sound(world, start, w); !s) return s;
  double sum = 0;
  for (int i = 0; i < w.count; ++i) {
    const ProbeTap& tap = w.taps[std::size_t(i)];
    const std::array<double, 3> p = probe_position(*tap.chunk, tap.probe);
    const double v[3] = {end[0] - p[0], end[1] - p[1], end[2] - p[2]};
    const double r = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const float heard = r > 1e-6 ? pcf_visibility(tap.chunk->view.depths[tap.probe],
                                                  {float(v[0] / r), float(v[1] / r), float(v[2] / r)}, float(r),
                                                  kSoundDepthBiasM)
                                 : 1.0f;
    sum += double(tap.weight) * heard;
  }
  visibility = float(std::clamp(sum, 0.0, 1.0));
  return Status::success();
}

std::vector<std::array<float, 3>> earpoint_directions(int count) {
  std::vector<std::array<float, 3>> out;
  if (count <= 0) return out;
  for (int i = 0; i < count; ++i) {
    const double z = 1 - 2 * (i + 0.5) / count, phi = i * 2.399963229728653;  // golden angle
    const double s = std::sqrt(std::max(0.0, 1 - z * z));
    out.push_back({float(s * std::cos(phi)), float(z), float(s * std::sin(phi))});
  }
  return out;
}

Status earpoint_distances(const WorldSnapshot& world, const std::array<double, 3>& x, const EarpointOptions& options,
                          std::vector<float>& distances) {
  distances.clear();
  if (options.directions <= 0 || options.directions > 4096 || !(options.max_distance_m > 0) ||
      !std::isfinite(options.max_distance_m))
    return Status::fail(ErrorCode::bad_value, "earpoint: directions must be 1 .. 4096 and max_distance_m positive");
  ProbeWeights w;
  if (Status s = weights_for_sound(world, x, w); !s) return s;
  std::vector<ProbeRef> probes;
  for (int i = 0; i < w.count; ++i) {
    const ProbeTap& tap = w.taps[std::size_t(i)];
    if (tap.weight > 0) probes.push_back({probe_position(*tap.chunk, tap.probe), &tap.chunk->view.depths[tap.probe]});
  }
  const double t_max = options.max_distance_m;
  for (const std::array<float, 3>& d : earpoint_directions(options.directions)) {
    double best_t = t_max, best_reach = 1e30;
    for (const ProbeRef& p : probes) {
      auto at = [&](double t) { return std::array<double, 3>{x[0] + d[0] * t, x[1] + d[1] * t, x[2] + d[2] * t}; };
      double lo = 0, hi = -1;
      // March out in steps that grow with distance (a few cm near the point), then bisect.
      for (double t = 0.02; t <= t_max; t += 0.02 + 0.03 * t) {
        if (behind(p, at(t))) {
          hi = t;
          break;
        }
        lo = t;
      }
      if (hi < 0) continue;
      for (int k = 0; k < 16; ++k) {
        const double mid = 0.5 * (lo + hi);
        (behind(p, at(mid)) ? hi : lo) = mid;
      }
      // Of the probes' hits keep the one nearest to its probe: the surface it sees is the
      // one it resolves best (a texel's footprint grows with distance).
      const std::array<double, 3> h = at(hi);
      const double reach = std::sqrt((h[0] - p.position[0]) * (h[0] - p.position[0]) + (h[1] - p.position[1]) * (h[1] - p.position[1]) +
                                     (h[2] - p.position[2]) * (h[2] - p.position[2]));
      if (reach < best_reach) {
        best_reach = reach;
        best_t = hi;
      }
    }
    distances.push_back(float(best_t));
  }
  return Status::success();
}

}  // namespace probeforge::runtime
