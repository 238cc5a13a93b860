#include "probeforge/runtime/tessellation_lod.h"

#include <algorithm>
#include <cmath>

namespace probeforge::runtime {

namespace {

double corner_distance_sq(const std::array<float, 3>& p, const TessellationCamera& camera) {
  const double dx = p[0] - camera.position[0], dy = p[1] - camera.position[1], dz = p[2] - camera.position[2];
  return dx * dx + dy * dy + dz * dz;
}

double camera_distance(const std::array<float, 3>& p, const TessellationCamera& camera) {
  const double dx = p[0] - camera.position[0], dy = p[1] - camera.position[1], dz = p[2] - camera.position[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// edge_lod() given d, the smaller of its ends' camera distances (cull_and_tally() works out
// each corner's once, not twice a triangle). The length is needed only when the distance
// has not already decided the LOD is 0.
float edge_lod_at_distance(double d, const std::array<float, 3>& a, const std::array<float, 3>& b,
                           const TessellationCamera& camera, const LodSettings& s) {
  if (!std::isfinite(d) || !(s.target_edge_pixels > 0)) return 0;
  // Past the ramp, or at most one target length on screen, the LOD is 0 (log2(1) and the
  // ramp's factor 0 give exactly that): most edges of a view are, and the libm log2 was
  // most of the pass's time.
  if (d > s.ramp_start_m && !(double(s.ramp_end_m) - d > 0)) return 0;
  const double ex = double(a[0]) - b[0], ey = double(a[1]) - b[1], ez = double(a[2]) - b[2];
  const double length = std::sqrt(ex * ex + ey * ey + ez * ez);
  if (!std::isfinite(length)) return 0;
  const double pixels = length * camera.pixels_per_radian / std::max(d, 0.01);
  const double ratio = pixels / double(s.target_edge_pixels);
  if (!(ratio > 1.0)) return 0;
  double lod = std::clamp(std::log2(ratio), 0.0, double(kMaxTessellationLod));
  if (d > s.ramp_start_m) {
    const double width = std::max(1e-6, double(s.ramp_end_m) - double(s.ramp_start_m));
    lod *= std::clamp((double(s.ramp_end_m) - d) / width, 0.0, 1.0);
  }
  return std::isfinite(lod) ? float(lod) : 0.0f;
}

// std::ceil for an edge LOD (finite, 0 .. kMaxTessellationLod), inline: without SSE4.1
// std::ceil is a libm call.
std::uint32_t ceil_of_lod(float lod) {
  const std::uint32_t whole = std::uint32_t(lod);
  return float(whole) < lod ? whole + 1 : whole;
}

}  // namespace

float edge_lod(const std::array<float, 3>& a, const std::array<float, 3>& b, const TessellationCamera& camera,
               const LodSettings& s) {
  return edge_lod_at_distance(std::min(camera_distance(a, camera), camera_distance(b, camera)), a, b, camera, s);
}

TallyTotals cull_and_tally(const TessellationMesh& mesh, const TessellationCamera& camera, const LodSettings& s,
                           std::vector<TriangleTally>& out) {
  out.resize(mesh.triangle_count);  // each tally is written in full below: no second pass to clear them
  return cull_and_tally_triangles(mesh, camera, s, out, 0, mesh.triangle_count);
}

TallyTotals cull_and_tally_triangles(const TessellationMesh& mesh, const TessellationCamera& camera,
                                     const LodSettings& s, std::vector<TriangleTally>& out, std::size_t first_triangle,
                                     std::size_t end_triangle) {
  TallyTotals totals;
  const std::size_t end = std::min({end_triangle, mesh.triangle_count, out.size()});
  const double grow = std::max(0.0f, s.max_displacement_m);
  // The planes in use (unused ones are all zero), in the camera's order.
  std::array<std::array<double, 4>, 6> planes;
  std::size_t plane_count = 0;
  for (const auto& p : camera.frustum)
    if (!(p[0] == 0 && p[1] == 0 && p[2] == 0)) planes[plane_count++] = p;
  // The ramp's end squared, for the test below; a ramp of no width (or inverted) leaves
  // every triangle to the edge rule.
  const double ramp_end_sq = double(s.ramp_end_m) * double(s.ramp_end_m);
  const bool ramp_has_width = double(s.ramp_end_m) > double(s.ramp_start_m) && std::isfinite(ramp_end_sq);
  for (std::size_t t = first_triangle; t < end; ++t) {
    TriangleTally& tally = out[t];
    tally = TriangleTally{};  // culled, unless it passes the tests below
    std::array<std::array<float, 3>, 3> v;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = mesh.indices[3 * t + std::size_t(k)];
      if (i >= mesh.vertex_count) {
        ok = false;
        break;
      }
      v[std::size_t(k)] = mesh.positions[i];
    }
    if (!ok) {
      ++totals.bad_index;
      continue;
    }
    // Frustum: the box of the corners, grown by the displacement bound (not even built
    // without planes).
    bool outside = false;
    if (plane_count != 0) {
      std::array<double, 3> lo, hi;
      for (std::size_t a = 0; a < 3; ++a) {
        lo[a] = std::min(std::min(v[0][a], v[1][a]), v[2][a]) - grow;
        hi[a] = std::max(std::max(v[0][a], v[1][a]), v[2][a]) + grow;
      }
      for (std::size_t i = 0; i < plane_count; ++i) {
        const auto& p = planes[i];
        // The box corner farthest along the plane normal.
        const double far = p[0] * (p[0] > 0 ? hi[0] : lo[0]) + p[1] * (p[1] > 0 ? hi[1] : lo[1]) +
                           p[2] * (p[2] > 0 ? hi[2] : lo[2]) + p[3];
        if (far < 0) {
          outside = true;
          break;
        }
      }
    }
    if (outside) {
      ++totals.culled_frustum;
      continue;
    }
    // Loose back-face: the camera behind the plane by more than the displacement bound.
    const double e1[3] = {double(v[1][0]) - v[0][0], double(v[1][1]) - v[0][1], double(v[1][2]) - v[0][2]};
    const double e2[3] = {double(v[2][0]) - v[0][0], double(v[2][1]) - v[0][1], double(v[2][2]) - v[0][2]};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double facing = n[0] * (camera.position[0] - v[0][0]) + n[1] * (camera.position[1] - v[0][1]) +
                          n[2] * (camera.position[2] - v[0][2]);
    if (facing < 0) {  // else the distance below is at least 0, never under -grow: no root needed
      const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (nl > 0 && std::isfinite(nl) && facing / nl < -grow) {
        ++totals.culled_backface;
        continue;
      }
    }
    // Every corner past the ramp's end: so is every edge (an edge's distance is one of its
    // corners'), all three LOD 0, and most of a view's triangles are. Asked of the squared
    // distances, without the roots: d^2 >= end^2 (exact: end is a float) gives a rounded root
    // of at least end, so this only ever takes triangles that the edge rule gives LOD 0.
    const bool past_ramp = ramp_has_width && corner_distance_sq(v[0], camera) >= ramp_end_sq &&
                           corner_distance_sq(v[1], camera) >= ramp_end_sq &&
                           corner_distance_sq(v[2], camera) >= ramp_end_sq;
    float top = 0, uncapped = 0;  // past the ramp: edge LODs 0, as the tally starts
    if (!past_ramp) {
      const double d[3] = {camera_distance(v[0], camera), camera_distance(v[1], camera),
                           camera_distance(v[2], camera)};
      constexpr std::size_t kNext[3] = {1, 2, 0};
      for (std::size_t k = 0; k < 3; ++k) {
        const std::size_t k1 = kNext[k];
        float e = edge_lod_at_distance(std::min(d[k], d[k1]), v[k], v[k1], camera, s);
        uncapped = std::max(uncapped, e);
        if (mesh.capped_edges && mesh.capped_edges[3 * t + k])
          e = std::min(e, float(std::min(s.sliver_max_lod, kMaxTessellationLod)));
        tally.edge_lods[k] = e;
        top = std::max(top, e);
      }
    }
    tally.visible = true;
    tally.lod = std::min(ceil_of_lod(top), kMaxTessellationLod);
    if (std::min(ceil_of_lod(uncapped), kMaxTessellationLod) != tally.lod) ++totals.sliver_capped;
    const TriangleGrid g = make_triangle_grid(tally.lod);
    tally.vertices = g.num_verts;
    tally.indices = g.index_count;
    ++totals.visible;
    totals.vertices += tally.vertices;
    totals.indices += tally.indices;
  }
  return totals;
}

}  // namespace probeforge::runtime
