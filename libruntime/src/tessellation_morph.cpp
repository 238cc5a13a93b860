#include "probeforge/runtime/tessellation_morph.h"

#include "tessellation_morph_avx2.h"

#include <algorithm>
#include <cmath>
#include <cstring>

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
  // Rounded to the SubD vertex's 1/2048 here, once, so both sides split the same value
  // (subd_round is std::round's integer here, inline: t is in [0, 1]).
  return double(formats::subd_round(t * formats::kSubdBarycentricScale)) / formats::kSubdBarycentricScale;
}

double morph_edge(std::uint32_t j, std::uint32_t lod, float edge_lod) { return edge_morph(lod, edge_lod).at(j); }

namespace {

// Weights of base corners 0, 1, 2 for a point the fraction s of the way along edge e's
// (corner e -> corner e + 1) stored direction: the edge's low end takes 1 - s.
inline void edge_weights(int e, bool forward, double s, float w[3]) {
  const int ca = e, cb = (e + 1) % 3;
  w[forward ? ca : cb] = float(1.0 - s);
  w[forward ? cb : ca] = float(s);
  w[3 - ca - cb] = 0.0f;
}

// The rules in the header, walked edge by edge and then over the interior by the parity of
// each vertex, so no vertex asks which part of the triangle it is in: edge e's fractions are
// worked out once per step j (from the edge's first corner) and serve both its own vertices
// and the interior vertices that slide toward it. Which interior vertices do (exactly those
// whose full-morph target is a boundary point): x odd, y even slides to (x - 1, y), on edge 2
// when x = 1; x even, y odd to (x, y - 1) and both odd to (x + 1, y - 1), on edge 0 when
// y = 1; both even stays and is skipped (its weights are its grid point's, exactly). The
// arithmetic is the rule's own, operation for operation (test:
// MorphWritesWhatTheRuleGivesForEveryVertex compares with a vertex-at-a-time rule).
//
// Undisplaced, where the processor has AVX2, the interior rows whose targets are all grid
// points (rows 2 .. N - 2 but for even rows' x = 1) go four vertices at a time
// (tessellation_morph_avx2.h) and are written whether or not they move: a vertex left on its
// grid point is written as tessellated, the same bits.
void morph_triangles(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                     const PoolAllocation& allocation, const Displacement& displace,
                     std::vector<formats::SubdVertex>& vertex_pool, bool vector_rows) {
  formats::SubdVertex* const pool = vertex_pool.data();
  double fraction[3][(1u << kMaxTessellationLod) + 1];  // edge e, step j from corner e
  for (std::uint32_t t = 0; t < tallies.size(); ++t) {
    const TriangleTally& tally = tallies[t];
    if (tally.lod == 0) continue;  // corners only
    // At a whole LOD on every edge nothing moves: the grid as tessellated is what the rules
    // give, bit for bit (test: MorphAtAWholeLodLeavesTheGridAsTessellated). Asked before the
    // allocation, so a frame without morphing reads the tallies alone.
    const float whole = float(tally.lod);
    if (tally.edge_lods[0] == whole && tally.edge_lods[1] == whole && tally.edge_lods[2] == whole) continue;
    if (allocation.first_vertex[t] == kNotAllocated) continue;
    const TriangleGrid g = make_triangle_grid(tally.lod);
    const std::uint32_t n = g.num_edges;
    const double inv_n = 1.0 / double(n);  // n is a power of two: multiplying by this is dividing, exactly
    const std::uint32_t grid_step = formats::kSubdBarycentricScale / n;
    formats::SubdVertex* const out = pool + allocation.first_vertex[t];
    std::uint32_t id[3];
    for (int k = 0; k < 3; ++k) id[k] = mesh.indices[3 * std::size_t(t) + std::size_t(k)];
    // A non-finite edge LOD counts as 0, as edge_morph() takes it: m stays a number.
    float f = 0;
    for (const float e : tally.edge_lods) f = std::max(f, std::isfinite(e) ? e : 0.0f);
    const double m = std::clamp(double(tally.lod) - double(f), 0.0, 1.0);
    bool forward[3];
    for (int e = 0; e < 3; ++e) {
      forward[e] = edge_starts_at(mesh, id[e], id[(e + 1) % 3]);  // counted from the edge's start
      const EdgeMorph rule = edge_morph(tally.lod, tally.edge_lods[std::size_t(e)]);
      for (std::uint32_t j = 0; j <= n; ++j) fraction[e][j] = rule.at(forward[e] ? j : n - j);
    }
    // Writes grid vertex (x, y) with weights w unless they are its grid point's. Undisplaced,
    // the vertex is its barycentric bits and zeros: what make_subd_vertex encodes, without
    // quantizing the weights a second time.
    auto put = [&](std::uint32_t x, std::uint32_t y, const float w[3]) {
      const std::uint32_t qu = formats::subd_quantize_barycentric(w[0]), qv = formats::subd_quantize_barycentric(w[1]);
      if (qu == (n - x - y) * grid_step && qv == x * grid_step) return;
      formats::SubdVertex& v = out[vertex_index(g, x, y)];
      if (displace) {
        v = make_subd_vertex(mesh, t, w[0], w[1], displace);
        return;
      }
      const std::uint64_t bits = formats::subd_barycentric_bits(t, qu, qv);  // bytes 6 and 7 zero
      std::memcpy(v.bytes, &bits, 8);
      std::memset(v.bytes + 8, 0, 4);
    };
    float w[3];
    // Edge 0 is row y = 0 (step x), edge 1 the diagonal x + y = n (step y), edge 2 the column
    // x = 0 (step n - y); corners never move.
    for (std::uint32_t j = 1; j < n; ++j) {
      edge_weights(0, forward[0], fraction[0][j], w);
      put(j, 0, w);
      edge_weights(1, forward[1], fraction[1][j], w);
      put(n - j, j, w);
      edge_weights(2, forward[2], fraction[2][n - j], w);
      put(0, j, w);
    }
    // Inside: from the grid point toward where LOD - 1 draws its target. A target on the
    // boundary is where that LOD's edge rule puts it (the edge's own LOD may be lower than
    // the triangle's), so at full morph the grid is exactly the coarser triangle as drawn,
    // edges included: no pop when the LOD drops.
    for (std::uint32_t y = 1; y + 1 < n; ++y) {
      std::uint32_t scalar_end = n - y;
#if PROBEFORGE_MORPH_AVX2
      if (vector_rows && y >= 2) {
        const std::uint32_t ty = (y & 1u) ? y - 1 : y;
        const float w2 = float((1 - m) * double(y) * inv_n + m * double(float(double(ty) * inv_n)));
        // Odd rows: even x slides to (x, y - 1), odd x to (x + 1, y - 1); even rows: odd x
        // to (x - 1, y), on edge 2 for x = 1, which stays scalar.
        static constexpr std::int32_t kOddRow[2] = {0, 1}, kEvenRow[2] = {0, -1};
        formats::SubdVertex* const row = out + vertex_index(g, 0, y);
        if (y & 1u) {
          morph_row_avx2(row, t, 1, 1, n - y, kOddRow, m, inv_n, w2);
          continue;
        }
        morph_row_avx2(row, t, 3, 2, n - y, kEvenRow, m, inv_n, w2);
        scalar_end = std::min(2u, n - y);
      }
#else
      (void)vector_rows;
#endif
      for (std::uint32_t x = 1; x < scalar_end; ++x) {
        const bool ox = x & 1u, oy = y & 1u;
        if (!ox && !oy) continue;
        const std::uint32_t tx = ox && oy ? x + 1 : ox ? x - 1 : x, ty = oy ? y - 1 : y;
        float target[3];
        if (ty == 0)
          edge_weights(0, forward[0], fraction[0][tx], target);
        else if (tx == 0)
          edge_weights(2, forward[2], fraction[2][n - ty], target);
        else {
          target[1] = float(double(tx) * inv_n);
          target[2] = float(double(ty) * inv_n);
        }
        w[1] = float((1 - m) * double(x) * inv_n + m * double(target[1]));
        w[2] = float((1 - m) * double(y) * inv_n + m * double(target[2]));
        w[0] = 1.0f - w[1] - w[2];
        put(x, y, w);
      }
    }
  }
}

}  // namespace

void morph(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
           const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool) {
#if PROBEFORGE_MORPH_AVX2
  static const bool avx2 = morph_avx2_available();
#else
  constexpr bool avx2 = false;
#endif
  morph_triangles(mesh, tallies, allocation, displace, vertex_pool, avx2 && !displace);
}

void morph_portable(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                    const PoolAllocation& allocation, const Displacement& displace,
                    std::vector<formats::SubdVertex>& vertex_pool) {
  morph_triangles(mesh, tallies, allocation, displace, vertex_pool, false);
}

}  // namespace probeforge::runtime
