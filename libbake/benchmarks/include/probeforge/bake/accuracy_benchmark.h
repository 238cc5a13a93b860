// The accuracy-vs-time table: bake a scene with each quality knob, sample the baked probes at
// fixed free-space points through libruntime, and compare with the path-traced reference
// (reference_irradiance.h) at the same points, so a user can pick a quality level from
// measured seconds and errors.
//
// Knobs: the quality presets (at the settings' bounces); G-buffer rays per texel 1, 4, 16,
// 64, 256 (at the default preset otherwise); bounces 0 .. 3; the irradiance map read instead
// of the SH (unless the settings ask for the map already); band 4 added to the SH (likewise);
// bounce gather rays per texel 4 and 9; for scenes with point or spot lights, their shadows
// by depth or by 1, 4, 16 shadow rays per texel (all at the default preset). Error is
// relative, on luminance (0.2126 R + 0.7152 G + 0.0722 B), over the points whose reference
// luminance is at least 1% of the brightest point's (dark points have no meaningful
// relative error); each point is sampled with normals +Y and +X.
//
// The same errors are also measured at probe positions (free-space probes of the first
// variant's bake, with their own reference): sampled there, a probe is read alone, so these
// are the probes' own lighting errors, and the gap to the free-space points' is what
// interpolating between probes adds. (oa_bases3: about the same; README.)
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "probeforge/bake/settings.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

struct AccuracyOptions {
  int reference_paths = 2048;
  int max_points = 200;            // free-space positions, spread over the scene's 9 x 5 x 9 grid
  int max_probe_points = 40;       // free-space probes for the at-probe columns
  std::filesystem::path work_dir;  // bakes go into work_dir/<variant>; removed afterwards
  bool default_only = false;       // just the default preset (one bake; a quick check of a scene)
  std::function<void(const std::string&)> progress;
};

// One row per variant: {"suite": "bake", "scene", "knob", "value", "bake_wall_seconds",
// "points" (the point-and-normal pairs measured: those the threshold keeps), "points_total"
// (all pairs sampled), "median_relative_error", "p95_relative_error", "worst_relative_error",
// "worst_point_m", "probe_points", "probe_median_relative_error", "probe_p95_relative_error",
// "per_point": [{"position_m", "normal", "reference_luminance",
// "baked_luminance", "relative_error"}]}.
nlohmann::json benchmark_bake_accuracy(const BakeSettings& base, const std::string& scene_name,
                                       const AccuracyOptions& options);

// The table's measuring points for a scene: up to max_points free-space points of a 9 x 5 x 9
// grid over the scene bounds, spread evenly over all of them (normals +Y and +X), with their
// path-traced irradiance at the settings' bounces.
struct ReferencePoint {
  Vec3d position;
  Vec3f normal;
  runtime::Rgb irradiance;
};
std::vector<ReferencePoint> reference_points(const BakeSettings& settings, int paths, int max_points = 200);

// The q-quantile (0 .. 1) of v by linear interpolation between order statistics; 0 if empty.
double percentile(std::vector<double> v, double q);

// The generated indoor scene of the table: a 12 x 4 x 8 m room with a skylight, three boxes
// and a point light, as glTF, and settings with a sky gradient and a sun.
void write_indoor_benchmark_scene(const std::filesystem::path& glb, const std::filesystem::path& settings_json);

// CSV and an SVG plot (median error against bake seconds, one line per knob) of the rows.
std::string accuracy_csv(const nlohmann::json& rows);
std::string accuracy_svg(const nlohmann::json& rows);

}  // namespace probeforge::bake
