#include "probeforge/runtime/tessellation_morph.h"

#include <algorithm>
#include <cmath>

namespace probeforge::runtime {

std::array<double, 2> morph_interior(std::uint32_t x, std::uint32_t y, double m) {
  const bool ox = x & 1u, oy = y & 1u;
  if (ox && oy) return {double(x) + m, double(y) - m};
  if (ox) return {double(x) - m, double(y)};
  if (oy) return {double(x), double(y) - m};
  return {double(x), double(y)};
}

EdgeMorph edge_morph(std::uint32_t lod, float edge_lod) {
  const float e = std::clamp(std::isfinite(edge_lod) ? edge_lod : 0.0f, 0.0f, float(lod));
  const std::uint32_t level = std::min(lod, std::uint32_t(std::ceil(e)));
  EdgeMorph out;
  out.shift = lod - level;
  out.slide = double(level) - double(e);
  out.step = 1.0 / double(1u << level);  // a power of two: multiplying by it is dividing, exactly
  return out;
}

double EdgeMorph::at(std::uint32_t j) const {
  const std::uint32_t k = j >> shift;  // snapped toward the edge's start
  const double t = (k & 1u) ? (double(k) - slide) * step : double(k) * step;
  // Rounded to the SubD vertex's 1/2048 here, once, so both sides split the same value.
  return std::round(t * formats::kSubdBarycentricScale) / formats::kSubdBarycentricScale;
}

double morph_edge(std::uint32_t j, std::uint32_t lod, float edge_lod) { return edge_morph(lod, edge_lod).at(j); }

void morph(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
           const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool) {
  for (std::uint32_t t = 0; t < tallies.size(); ++t) {
    if (allocation.first_vertex[t] == kNotAllocated) continue;
    const TriangleTally& tally = tallies[t];
    const TriangleGrid g = make_triangle_grid(tally.lod);
    const std::uint32_t n = g.num_edges;
    if (n < 2) continue;  // LOD 0: corners only
    std::uint32_t id[3];
    for (int k = 0; k < 3; ++k) id[k] = mesh.indices[3 * std::size_t(t) + std::size_t(k)];
    const float f = std::max({tally.edge_lods[0], tally.edge_lods[1], tally.edge_lods[2]});
    const double m = std::clamp(double(tally.lod) - double(f), 0.0, 1.0);
    // At a whole LOD on every edge nothing moves: the grid as tessellated is what the rules
    // below give, bit for bit (test: MorphAtAWholeLodLeavesTheGridAsTessellated).
    const float whole = float(tally.lod);
    if (tally.edge_lods[0] == whole && tally.edge_lods[1] == whole && tally.edge_lods[2] == whole) continue;
    // Each edge's direction and morph, once per triangle rather than once per vertex.
    bool forward[3];
    EdgeMorph edge_rule[3];
    for (int e = 0; e < 3; ++e) {
      forward[e] = edge_starts_at(mesh, id[e], id[(e + 1) % 3]);  // counted from the edge's start
      edge_rule[e] = edge_morph(tally.lod, tally.edge_lods[std::size_t(e)]);
    }
    // Weights (of base corners 0, 1, 2) of grid point (x, y) on the triangle's boundary, by
    // the edge rule; false inside.
    auto boundary_weights = [&](std::uint32_t x, std::uint32_t y, float w[3]) {
      int edge = -1;
      std::uint32_t step = 0;  // steps from the edge's first corner
      if (y == 0) edge = 0, step = x;            // corner 0 -> corner 1
      else if (x + y == n) edge = 1, step = y;   // corner 1 -> corner 2
      else if (x == 0) edge = 2, step = n - y;   // corner 2 -> corner 0
      if (edge < 0) return false;
      const int ca = edge, cb = (edge + 1) % 3;
      const double s = edge_rule[edge].at(forward[edge] ? step : n - step);
      const int low = forward[edge] ? ca : cb, high = forward[edge] ? cb : ca;
      w[low] = float(1.0 - s);
      w[high] = float(s);
      w[3 - ca - cb] = 0.0f;
      return true;
    };
    for (std::uint32_t y = 0; y <= n; ++y)
      for (std::uint32_t x = 0; x + y <= n; ++x) {
        // Corners of the grid: (0, 0) is base corner 0, (N, 0) corner 1, (0, N) corner 2.
        const bool corner = (x == 0 && y == 0) || (x == n && y == 0) || (x == 0 && y == n);
        if (corner) continue;
        float w[3];  // weights of base corners 0, 1, 2
        if (!boundary_weights(x, y, w)) {
          // Inside: from the grid point toward where LOD - 1 draws its target. A target on
          // the boundary is where that LOD's edge rule puts it (the edge's own LOD may be
          // lower than the triangle's), so at full morph the grid is exactly the coarser
          // triangle as drawn, edges included: no pop when the LOD drops.
          const std::array<double, 2> full = morph_interior(x, y, 1.0);
          const std::uint32_t tx = std::uint32_t(full[0]), ty = std::uint32_t(full[1]);
          float target[3];
          if (!boundary_weights(tx, ty, target)) {
            target[1] = float(double(tx) / n);
            target[2] = float(double(ty) / n);
            target[0] = 1.0f - target[1] - target[2];
          }
          w[1] = float((1 - m) * double(x) / n + m * double(target[1]));
          w[2] = float((1 - m) * double(y) / n + m * double(target[2]));
          w[0] = 1.0f - w[1] - w[2];
        }
        // A vertex the rules leave on its grid point (same stored barycentrics) is already
        // what make_subd_vertex would write: skip it, and its displacement lookup.
        if (formats::subd_quantize_barycentric(w[0]) == (n - x - y) * (formats::kSubdBarycentricScale / n) &&
            formats::subd_quantize_barycentric(w[1]) == x * (formats::kSubdBarycentricScale / n))
          continue;
        vertex_pool[allocation.first_vertex[t] + vertex_index(g, x, y)] = make_subd_vertex(mesh, t, w[0], w[1], displace);
      }
  }
}

}  // namespace probeforge::runtime
