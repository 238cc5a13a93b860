// Triangle quality for tessellation: which triangles are slivers, and what they would cost
// the runtime tessellator (whose LOD follows a triangle's longest edge, so a sliver's short
// edges are over-tessellated: the talk's "unnoticed slivers were causing overflow").
//
// Per triangle, with edge lengths a >= b >= c, area A, angles in degrees:
// - area: Kahan's stable Heron formula, A = sqrt((a + (b + c))(c - (a - b))(c + (a - b))
//   (a + (b - c))) / 4 (W. Kahan, "Miscalculating Area and Angles of a Needle-like
//   Triangle", 2014), on coordinates taken relative to the first vertex, so a triangle 10 km
//   from the origin measures like the same triangle at it;
// - waste factor W = sqrt(3) a^2 / (4 A): 1 for an equilateral triangle; how many more
//   triangles a grid sized by the longest edge makes than an area-matched ideal one;
// - edge ratio a / c (Verdict's "edge ratio"); minimum and maximum angle, each from
//   atan2(|e1 x e2|, e1 . e2) at its corner (stable for angles near 0 and 180);
// - radius ratio R / (2 r) = a b c (a + b + c) / (16 A^2) (Verdict's triangle "radius
//   ratio": circumradius over twice the inradius, 1 for equilateral);
// (Verdict: C. J. Stimpson et al., "The Verdict Geometric Quality Library", Sandia 2007.)
//
// Classes, thresholds in SliverThresholds (settings may change them):
// - degenerate: a repeated vertex, or A <= degenerate_relative_area * a^2 (zero or
//   numerically zero area). Its W, edge ratio and radius ratio are undefined: reported as
//   0 (JSON null), never NaN or Inf;
// - cap: the largest angle >= cap_angle_deg (a vertex near the opposite edge);
// - needle: otherwise, an edge ratio >= needle_edge_ratio (one edge much shorter);
// - fine: the rest.
//
// Runtime cost (shared with the tessellator, tessellation_lod.h): the vertices and indices at
// the tessellator's maximum LOD, and at the LOD its longest edge gets when its nearer end is
// at the ramp-in distance (15 m, LodSettings) from a camera of pixels_per_radian.
#pragma once

#include <cstdint>
#include <vector>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

enum class SliverClass : std::uint8_t { fine, needle, cap, degenerate };
const char* sliver_class_name(SliverClass c);

struct SliverThresholds {
  double needle_edge_ratio = 10;
  double cap_angle_deg = 150;
  double degenerate_relative_area = 1e-12;
  double pixels_per_radian = 1000;  // about a 1080-line screen with a 60-degree vertical field of view
};

struct TriangleQuality {
  SliverClass cls = SliverClass::fine;
  double area_m2 = 0, longest_m = 0, shortest_m = 0;
  double waste_factor = 0, edge_ratio = 0, radius_ratio = 0;  // 0 when degenerate
  double min_angle_deg = 0, max_angle_deg = 0;
  std::uint32_t lod_at_ramp_in = 0;
  std::uint32_t vertices_at_ramp_in = 0, indices_at_ramp_in = 0;
  std::uint32_t vertices_at_max_lod = 0, indices_at_max_lod = 0;
};

TriangleQuality triangle_quality(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, const SliverThresholds& t = {});

struct SliverSummary {
  std::size_t triangles = 0, fine = 0, needles = 0, caps = 0, degenerate = 0;
  double worst_waste_factor = 0;
  // Tessellated at the ramp-in LOD: what all triangles take, and what the slivers take.
  std::uint64_t vertices_at_ramp_in = 0, sliver_vertices_at_ramp_in = 0;
  std::uint64_t indices_at_ramp_in = 0, sliver_indices_at_ramp_in = 0;
};

std::vector<TriangleQuality> scene_quality(const Scene& scene, const SliverThresholds& t, SliverSummary& summary);

// {"triangles", "fine", "needles", "caps", "degenerate", "worst_waste_factor",
//  "vertices_at_ramp_in", "sliver_vertices_at_ramp_in", "indices_at_ramp_in",
//  "sliver_indices_at_ramp_in"}: the reports' form of a summary.
nlohmann::json sliver_summary_to_json(const SliverSummary& s);

}  // namespace probeforge::bake
