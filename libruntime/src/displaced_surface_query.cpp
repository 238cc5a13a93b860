#include "probeforge/runtime/displaced_surface_query.h"

#include <algorithm>
#include <cmath>

namespace probeforge::runtime {
namespace {

using V3 = std::array<double, 3>;

V3 displaced(const TessellationBaseMesh& mesh, const TessellationMesh& view, std::uint32_t t, float u, float v) {
  const std::array<float, 3> p = base_position(view, t, u, v);
  const std::array<float, 3> d = material_displacement(mesh, t, u, v, p);
  return {double(p[0]) + d[0], double(p[1]) + d[1], double(p[2]) + d[2]};
}

V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

DisplacedSurfacePoint displaced_surface_point(const TessellationBaseMesh& mesh, std::uint32_t triangle, float u,
                                              float v) {
  DisplacedSurfacePoint out;
  const TessellationMesh view = mesh.view();
  if (triangle >= view.triangle_count || !std::isfinite(u) || !std::isfinite(v)) return out;
  for (int k = 0; k < 3; ++k)
    if (mesh.indices[3 * std::size_t(triangle) + std::size_t(k)] >= mesh.positions.size()) return out;
  // Onto the triangle: weights clamped to [0, 1], then scaled back if they sum past 1.
  u = std::clamp(u, 0.0f, 1.0f);
  v = std::clamp(v, 0.0f, 1.0f);
  if (u + v > 1.0f) {
    const float s = u + v;
    u /= s;
    v = 1.0f - u;
  }
  const V3 p = displaced(mesh, view, triangle, u, v);
  out.position = {float(p[0]), float(p[1]), float(p[2])};
  const float h = 1.0f / 1024;
  const V3 pu1 = displaced(mesh, view, triangle, u + h, v), pu0 = displaced(mesh, view, triangle, u - h, v);
  const V3 pv1 = displaced(mesh, view, triangle, u, v + h), pv0 = displaced(mesh, view, triangle, u, v - h);
  const V3 du{pu1[0] - pu0[0], pu1[1] - pu0[1], pu1[2] - pu0[2]};
  const V3 dv{pv1[0] - pv0[0], pv1[1] - pv0[1], pv1[2] - pv0[2]};
  V3 n = cross(du, dv);
  // The base triangle's front (counter-clockwise corners 0, 1, 2).
  const auto& a = mesh.positions[mesh.indices[3 * std::size_t(triangle)]];
  const auto& b = mesh.positions[mesh.indices[3 * std::size_t(triangle) + 1]];
  const auto& c = mesh.positions[mesh.indices[3 * std::size_t(triangle) + 2]];
  const V3 front = cross({double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]},
                         {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]});
  double length = std::sqrt(dot(n, n));
  if (!(length > 1e-18) || !std::isfinite(length)) {
    const std::array<float, 3> vn = blend_values(corner_blend(view, triangle, u, v), mesh.normals.data());
    n = {vn[0], vn[1], vn[2]};
    length = std::sqrt(dot(n, n));
    if (!(length > 0)) n = {0, 1, 0}, length = 1;
  } else if (dot(n, front) < 0) {
    n = {-n[0], -n[1], -n[2]};
  }
  out.normal = {float(n[0] / length), float(n[1] / length), float(n[2] / length)};
  out.ok = true;
  return out;
}

}  // namespace probeforge::runtime
