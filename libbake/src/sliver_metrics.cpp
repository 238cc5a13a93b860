#include "probeforge/bake/sliver_metrics.h"

#include <algorithm>
#include <cmath>

#include "probeforge/runtime/tessellation_lod.h"

namespace probeforge::bake {
namespace {

constexpr double kPiD = 3.14159265358979323846;

double angle_deg(const Vec3d& e1, const Vec3d& e2) {
  const double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
  const double s = std::sqrt(cx * cx + cy * cy + cz * cz), c = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
  return std::atan2(s, c) * 180.0 / kPiD;
}

double length(const Vec3d& e) { return std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]); }

}  // namespace

const char* sliver_class_name(SliverClass c) {
  switch (c) {
    case SliverClass::fine: return "fine";
    case SliverClass::needle: return "needle";
    case SliverClass::cap: return "cap";
    case SliverClass::degenerate: return "degenerate";
  }
  return "fine";
}

TriangleQuality triangle_quality(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, const SliverThresholds& t) {
  TriangleQuality q;
  // Relative to p0: coordinates far from the origin lose nothing more than their own rounding.
  const Vec3d e01{p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
  const Vec3d e02{p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
  const Vec3d e12{p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]};
  double l[3] = {length(e01), length(e12), length(e02)};
  std::sort(l, l + 3);
  const double c = l[0], b = l[1], a = l[2];
  q.longest_m = a;
  q.shortest_m = c;
  const double k = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
  q.area_m2 = k > 0 ? 0.25 * std::sqrt(k) : 0.0;
  const bool repeated = p0 == p1 || p1 == p2 || p0 == p2;
  // The tessellation cost does not depend on the class.
  const runtime::TriangleGrid max_grid = runtime::make_triangle_grid(runtime::kMaxTessellationLod);
  q.vertices_at_max_lod = max_grid.num_verts;
  q.indices_at_max_lod = max_grid.index_count;
  runtime::TessellationCamera camera;
  runtime::LodSettings lod_settings;
  camera.pixels_per_radian = t.pixels_per_radian;
  camera.position = {0, double(lod_settings.ramp_start_m), 0};  // the nearer end at the ramp-in distance
  const float lod = runtime::edge_lod({0, 0, 0}, {float(a), 0, 0}, camera, lod_settings);
  q.lod_at_ramp_in = std::min(std::uint32_t(std::ceil(lod)), runtime::kMaxTessellationLod);
  const runtime::TriangleGrid g = runtime::make_triangle_grid(q.lod_at_ramp_in);
  q.vertices_at_ramp_in = g.num_verts;
  q.indices_at_ramp_in = g.index_count;
  if (repeated || !(q.area_m2 > t.degenerate_relative_area * a * a) || !std::isfinite(q.area_m2)) {
    q.cls = SliverClass::degenerate;
    q.area_m2 = std::isfinite(q.area_m2) ? q.area_m2 : 0.0;
    q.min_angle_deg = 0;
    q.max_angle_deg = repeated ? 0 : 180;
    return q;
  }
  const Vec3d m01{-e01[0], -e01[1], -e01[2]}, m02{-e02[0], -e02[1], -e02[2]}, m12{-e12[0], -e12[1], -e12[2]};
  const double angles[3] = {angle_deg(e01, e02), angle_deg(m01, e12), angle_deg(m02, m12)};
  q.min_angle_deg = std::min({angles[0], angles[1], angles[2]});
  q.max_angle_deg = std::max({angles[0], angles[1], angles[2]});
  q.waste_factor = std::sqrt(3.0) * a * a / (4 * q.area_m2);
  q.edge_ratio = a / c;
  q.radius_ratio = a * b * c * (a + b + c) / (16 * q.area_m2 * q.area_m2);
  if (q.max_angle_deg >= t.cap_angle_deg) q.cls = SliverClass::cap;
  else if (q.edge_ratio >= t.needle_edge_ratio) q.cls = SliverClass::needle;
  return q;
}

std::vector<TriangleQuality> scene_quality(const Scene& scene, const SliverThresholds& t, SliverSummary& s) {
  std::vector<TriangleQuality> out;
  out.reserve(scene.triangles.size());
  s = SliverSummary{};
  for (const auto& tri : scene.triangles) {
    const TriangleQuality q = triangle_quality(scene.positions[tri[0]], scene.positions[tri[1]], scene.positions[tri[2]], t);
    ++s.triangles;
    switch (q.cls) {
      case SliverClass::fine: ++s.fine; break;
      case SliverClass::needle: ++s.needles; break;
      case SliverClass::cap: ++s.caps; break;
      case SliverClass::degenerate: ++s.degenerate; break;
    }
    s.worst_waste_factor = std::max(s.worst_waste_factor, q.waste_factor);
    s.vertices_at_ramp_in += q.vertices_at_ramp_in;
    s.indices_at_ramp_in += q.indices_at_ramp_in;
    if (q.cls != SliverClass::fine) {
      s.sliver_vertices_at_ramp_in += q.vertices_at_ramp_in;
      s.sliver_indices_at_ramp_in += q.indices_at_ramp_in;
    }
    out.push_back(q);
  }
  return out;
}

nlohmann::json sliver_summary_to_json(const SliverSummary& s) {
  return {{"triangles", s.triangles},
          {"fine", s.fine},
          {"needles", s.needles},
          {"caps", s.caps},
          {"degenerate", s.degenerate},
          {"worst_waste_factor", s.worst_waste_factor},
          {"vertices_at_ramp_in", s.vertices_at_ramp_in},
          {"sliver_vertices_at_ramp_in", s.sliver_vertices_at_ramp_in},
          {"indices_at_ramp_in", s.indices_at_ramp_in},
          {"sliver_indices_at_ramp_in", s.sliver_indices_at_ramp_in}};
}

}  // namespace probeforge::bake
