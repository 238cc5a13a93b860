#include "probeforge/runtime/tessellation_morph.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "tessellation_morph_x86.h"

namespace probeforge::runtime {

std::array<double, 2> morph_interior(std::uint32_t x, std::uint32_t y, double m) {
  const bool ox = x & 1u, oy = y & 1u;
  if (ox && oy) return {double(x) + m, double(y) - m};
  if (ox) return {double(x) - m, double(y)};
  if (oy) return {double(x), double(y) - m};
  return {double(x), double(y)};
}

double morph_edge(std::uint32_t j, std::uint32_t lod, float edge_lod) { return edge_morph(lod, edge_lod).at(j); }

std::uint32_t morph_interior_steps(std::uint32_t lod, double m) {
  if (lod == 0) return 0;
  return std::uint32_t(morph_toward(std::int32_t(formats::kSubdBarycentricScale >> lod), morph_fixed(m)));
}

namespace {

// An undisplaced SubD vertex: its barycentric bits, then the displacement's zeros.
inline void put_bits(formats::SubdVertex& v, std::uint64_t bits) {
  std::memcpy(v.bytes, &bits, 8);  // bytes 6 and 7 zero, as the displacement's x
  std::memset(v.bytes + 8, 0, 4);
}

// Row vertices x = first .. last of an undisplaced triangle whose bits are
// base + x * per_x, plus odd_extra where x is odd (mod 2^64: the sums are the bits). Two
// vertices are 24 bytes, three 8-byte stores.
void put_row(formats::SubdVertex* row, std::uint32_t first, std::uint32_t last, std::uint64_t base,
             std::uint64_t per_x, std::uint64_t odd_extra) {
  std::uint32_t x = first;
  if (x & 1u) {
    put_bits(row[x], base + x * per_x + odd_extra);
    ++x;
  }
  std::uint64_t even = base + x * per_x;
  const std::uint64_t pair = 2 * per_x, to_odd = per_x + odd_extra;
  for (; x + 1 <= last; x += 2, even += pair) {
    // Three stores from registers (a 24-byte copy from a stack array would read back the
    // words just stored there, which stalls store forwarding: measured 1.6x slower).
    const std::uint64_t odd = even + to_odd, middle = odd << 32, high = odd >> 32;
    std::uint8_t* const p = row[x].bytes;
    std::memcpy(p, &even, 8);
    std::memcpy(p + 8, &middle, 8);
    std::memcpy(p + 16, &high, 8);
  }
  if (x == last) put_bits(row[x], even);
}

// One triangle's vertices (the loop in morph() below); kN = 2^LOD when known when
// compiling (the small LODs most of a view's morphing triangles are at), else 0; kDisplaced
// whether a displacement is given (compiled apart, so the undisplaced walk carries no test
// of it: 3 - 14% of morph on the bench's views).
template <std::uint32_t kN, bool kDisplaced>
std::uint64_t morph_triangle(const TessellationMesh& mesh, const TriangleTally& tally, std::uint32_t t,
                             formats::SubdVertex* const out, const Displacement& displace) {
  constexpr std::uint32_t kScale = formats::kSubdBarycentricScale;
  constexpr bool displaced = kDisplaced;
  std::uint64_t written = 0;
  const std::uint32_t n = kN != 0 ? kN : make_triangle_grid(tally.lod).num_edges;
  const std::uint32_t grid_step = kScale / n;
  std::uint32_t id[3];
  for (int k = 0; k < 3; ++k) id[k] = mesh.indices[3 * std::size_t(t) + std::size_t(k)];
  // A non-finite edge LOD counts as 0, as edge_morph() takes it: m stays a number.
  float f = 0;
  for (const float e : tally.edge_lods) f = std::max(f, std::isfinite(e) ? e : 0.0f);
  const double m = std::clamp(double(tally.lod) - double(f), 0.0, 1.0);
  // Edge e's point at grid step j from corner e, as the weight of one of its corners: the
  // edge rule counts from the edge's start (edge_starts_at), whose corner takes 2048 - s.
  bool forward[3];
  EdgeMorph rule[3];
  for (int e = 0; e < 3; ++e) {
    forward[e] = edge_starts_at(mesh, id[e], id[(e + 1) % 3]);
    rule[e] = edge_morph(tally.lod, tally.edge_lods[std::size_t(e)]);
  }
  auto corner1_on_edge0 = [&](std::uint32_t j) {  // (j, 0): corner 0 takes the rest
    const std::uint32_t s = rule[0].steps_at(forward[0] ? j : n - j);
    return forward[0] ? s : kScale - s;
  };
  auto corner1_on_edge1 = [&](std::uint32_t j) {  // (n - j, j): corner 2 takes the rest
    const std::uint32_t s = rule[1].steps_at(forward[1] ? j : n - j);
    return forward[1] ? kScale - s : s;
  };
  auto corner0_on_edge2 = [&](std::uint32_t j) {  // (0, n - j): corner 2 takes the rest
    const std::uint32_t s = rule[2].steps_at(forward[2] ? j : n - j);
    return forward[2] ? s : kScale - s;
  };
  // Writes vertex x of grid row y (starting at `row`) with quantized weights q0, q1 (every
  // caller has q0 + q1 <= 2048). Undisplaced, a vertex that stays is written too, as
  // tessellated: the same bits, and no branch to mispredict; displaced, it is left alone
  // (its displacement is already the grid point's).
  const std::uint64_t triangle_bits = t & formats::kSubdMaxBaseTriangle;
  auto put = [&](formats::SubdVertex* row, std::uint32_t x, std::uint32_t y, std::uint32_t q0, std::uint32_t q1) {
    if (!displaced) {
      put_bits(row[x], triangle_bits | (std::uint64_t(q0) << 24) | (std::uint64_t(q1) << 36));
      ++written;
      return;
    }
    if (q0 == (n - x - y) * grid_step && q1 == x * grid_step) return;
    ++written;
    row[x] = make_subd_vertex(mesh, t, float(q0) / float(kScale), float(q1) / float(kScale), displace);  // exact
  };
  // Inside, each moving vertex goes from its grid point toward its target by the
  // triangle's m in 1/65536ths, in whole 1/2048 steps. A target on the boundary (row y = 1;
  // x = 1 of the even rows) is where the edge rule puts it (the edge's own LOD may be lower
  // than the triangle's), so at full morph the grid is exactly the coarser triangle as
  // drawn, edges included: no pop when the LOD drops. Toward an interior target, a whole
  // grid step away, every moving vertex moves by the same `slide`.
  const std::uint32_t fixed_m = morph_fixed(m);
  // morph_interior_steps(lod, m), with M at hand (lod >= 1 here: LOD 0 never morphs).
  const std::uint32_t slide = std::uint32_t(morph_toward(std::int32_t(grid_step), fixed_m));
  // Toward the boundary, one weight moves toward the edge point's and the other, zero at
  // the target and one grid step at the vertex, by the interior slide: row 1 toward edge 0
  // (q2 = step - slide) and x = 1 toward edge 2 (q1 = step - slide).
  const std::uint32_t near_edge = grid_step - slide;
  // (The two rounded moves add to at most 2048: each is within half a step of its exact
  // value, whose sum is below 2048 unless m = 1, where both are exact. Clamped anyway: a
  // wrapped weight would be a vertex anywhere.)
  auto toward_edge0 = [&](formats::SubdVertex* row, std::uint32_t x, std::uint32_t target1) {
    const std::int32_t g1 = std::int32_t(x * grid_step);
    const std::int32_t q1 =
        std::min(g1 + morph_toward(std::int32_t(target1) - g1, fixed_m), std::int32_t(kScale - near_edge));
    put(row, x, 1, kScale - std::uint32_t(q1) - near_edge, std::uint32_t(q1));
  };
  auto toward_edge2 = [&](formats::SubdVertex* row, std::uint32_t y, std::uint32_t target2) {
    const std::int32_t g2 = std::int32_t(y * grid_step);
    const std::int32_t q2 =
        std::min(g2 + morph_toward(std::int32_t(target2) - g2, fixed_m), std::int32_t(kScale - near_edge));
    put(row, 1, y, kScale - near_edge - std::uint32_t(q2), near_edge);
  };
  // Undisplaced interior runs: bits(x) = t + q0 << 24 + q1 << 36 with q0 = 2048 - q1 - q2,
  // linear in q1 (put_row); per grid step of x and per slide, in those bits.
  constexpr std::uint64_t kPerQ1 = (std::uint64_t(1) << 36) - (std::uint64_t(1) << 24);
  const std::uint64_t per_x = std::uint64_t(grid_step) * kPerQ1, slide_bits = std::uint64_t(slide) * kPerQ1;
  // Row by row, front to back through the triangle's vertices: one pass in memory order,
  // which the processor fetches ahead of (measured faster than edge by edge and then the
  // inside: 2.4 -> 2.0 ms on the bench's 1.3M view, in a driver). Edge 0 is
  // row y = 0 (step x), edge 1 the diagonal x + y = n (step y), edge 2 the column x = 0
  // (step n - y); corners never move.
  // Undisplaced, the corners too, so that every vertex of the triangle is written here and
  // tessellate may leave them to this pass (MorphingVertices::leave_to_morph).
  if (!displaced) {
    put(out, 0, 0, kScale, 0);
    put(out, n, 0, 0, kScale);
    put(out + (std::size_t(n + 1) * (n + 2) / 2 - 1), 0, n, 0, 0);
  }
  const auto edge0 = [&] {
    for (std::uint32_t x = 1; x < n; ++x) {
      const std::uint32_t q1 = corner1_on_edge0(x);
      put(out, x, 0, kScale - q1, q1);
    }
  };
  // Row y (starting at `row`) from edge 2 to edge 1.
  const auto row_at = [&](formats::SubdVertex* row, std::uint32_t y) {
    const std::uint32_t last = n - y - 1;  // the row's last interior vertex
    put(row, 0, y, corner0_on_edge2(n - y), 0);
    const bool odd_row = y & 1u;
    if (y == 1) {
#pragma GCC unroll 16
      for (std::uint32_t x = 1; x <= last; ++x) toward_edge0(row, x, corner1_on_edge0((x & 1u) ? x + 1 : x));
    } else {
      if (!odd_row) toward_edge2(row, y, kScale - corner0_on_edge2(n - y));
      // Odd rows: even x to (x, y - 1), odd x to (x + 1, y - 1); even rows: odd x to (x - 1, y).
      const std::uint32_t first = odd_row ? 1 : 2;
      const std::uint32_t q2 = y * grid_step - (odd_row ? slide : 0);
      // Displaced, a slide of 0 moves nothing; undisplaced the row is written all the same.
      if ((slide != 0 || !displaced) && first <= last) {
        if (displaced) {
          for (std::uint32_t x = first; x <= last; ++x)
            if (odd_row || (x & 1u)) {
              const std::uint32_t q1 = x * grid_step + ((x & 1u) ? (odd_row ? slide : 0u - slide) : 0u);
              put(row, x, y, kScale - q1 - q2, q1);
            }
        } else {
          put_row(row, first, last, triangle_bits | (std::uint64_t(kScale - q2) << 24), per_x,
                  odd_row ? slide_bits : 0 - slide_bits);
          written += last - first + 1;
        }
      }
    }
    put(row, n - y, y, 0, corner1_on_edge1(y));
  };
  formats::SubdVertex* row = out + (n + 1);  // row 1; row y holds n + 1 - y vertices
  if constexpr (kN != 0 && !kDisplaced) {
    // Undisplaced at a size known when compiling, edge 0 and the rows unrolled (and row 1's
    // loop), so that each vertex's row, parity and rule are settled when compiling: 20% fewer
    // instructions a morph of the bench's 600K view (callgrind), 1.08 - 1.11x faster there and
    // 1.05 - 1.07x at 1.3M (a driver alternating with the loops as they were). Text 30 -> 63
    // KB; unrolling the displaced walks too gained 1.02x for 97 KB, and the same pragmas with
    // edge 0's loop written once above this test gained nothing (GCC 12 inlined otherwise).
#pragma GCC unroll 16
    for (std::uint32_t x = 1; x < n; ++x) {
      const std::uint32_t q1 = corner1_on_edge0(x);
      put(out, x, 0, kScale - q1, q1);
    }
#pragma GCC unroll 16
    for (std::uint32_t y = 1; y < n; row += n + 1 - y, ++y) row_at(row, y);
  } else {
    edge0();
    for (std::uint32_t y = 1; y < n; row += n + 1 - y, ++y) row_at(row, y);
  }
  return written;
}

// Not inlined into morph_triangles: inlined, GCC compiled the LOD 4 walk beside the lanes'
// dispatch about 1.5x slower (a driver's per-LOD timing).
template <std::uint32_t kN>
[[gnu::noinline]] std::uint64_t morph_triangle_of_size(const TessellationMesh& mesh, const TriangleTally& tally,
                                                       std::uint32_t t, formats::SubdVertex* const out,
                                                       const Displacement& displace) {
  return displace ? morph_triangle<kN, true>(mesh, tally, t, out, displace)
                  : morph_triangle<kN, false>(mesh, tally, t, out, displace);
}

}  // namespace

// The rules in the header, walked row by row through each triangle's vertices, each vertex
// told by its row and parity which rule moves it, so none asks which part of the triangle it
// is in. Edge vertices take their edge's steps (edge_morph(), one rounded integer an edge);
// the interior vertices whose full-morph target is a boundary point slide toward that edge
// point: x odd, y even to (x - 1, y), on edge 2 when x = 1; x even, y odd to (x, y - 1) and
// both odd to (x + 1, y - 1), on edge 0 when y = 1; both even stays. Every other interior
// vertex moves by the triangle's whole number of steps, so undisplaced its bits are a linear
// function of x along a row, written two vertices at a time (a vertex that stays is written
// as tessellated: the same bits). The arithmetic is the rule's own (test:
// MorphWritesWhatTheRuleGivesForEveryVertex compares with a vertex-at-a-time statement of
// the rules in doubles).
std::uint64_t morph(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                    const PoolAllocation& allocation, const Displacement& displace,
                    std::vector<formats::SubdVertex>& vertex_pool, TessellatePath path) {
  return morph_triangles(mesh, tallies, allocation, displace, vertex_pool, 0, std::uint32_t(tallies.size()), path);
}

namespace {

// make_triangle_grid(lod).num_verts for LOD 0 .. kMaxTessellationLod, looked up.
constexpr std::array<std::uint32_t, kMaxTessellationLod + 1> kGridVertices = [] {
  std::array<std::uint32_t, kMaxTessellationLod + 1> v{};
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) v[lod] = make_triangle_grid(lod).num_verts;
  return v;
}();

}  // namespace

std::uint64_t morph_triangles(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                              const PoolAllocation& allocation, const Displacement& displace,
                              std::vector<formats::SubdVertex>& vertex_pool, std::uint32_t first_triangle,
                              std::uint32_t end_triangle, TessellatePath path) {
  std::uint64_t written = 0;
  // A pool smaller than the allocation placed (not resized for this frame): nothing written.
  if (vertex_pool.size() < allocation.vertices_used) return 0;
  const std::uint64_t vertices_used = allocation.vertices_used;
  // Locals for everything the loop reads: the vertex writes are byte stores, which may alias
  // any object, so sizes and flags read through references would be reloaded after each one.
  formats::SubdVertex* const pool = vertex_pool.data();
  const TriangleTally* const all_tallies = tallies.data();
  const std::uint32_t* const first_vertex = allocation.first_vertex.data();
  // The triangles allocate_pools listed as morphing, from first_triangle up to end_triangle.
  const std::uint32_t* const listed = allocation.morphing.data();
  const std::uint32_t* const listed_end = listed + allocation.morphing.size();
  const std::uint32_t* it = std::lower_bound(listed, listed_end, first_triangle);
  const std::uint32_t end = std::min(end_triangle, std::uint32_t(tallies.size()));
#if PROBEFORGE_MORPH_X86
  // Undisplaced LOD 1 .. 5 triangles go to a batch of their LOD, eight morphed at once in
  // AVX2 lanes (tessellation_morph_x86.h): the same bytes, in about 0.6x the time.
  const bool lanes = path == TessellatePath::fastest && !displace && morph_lanes_available();
  MorphLaneBatch batches[kMorphLanesMaxLod + 1];
#else
  (void)path;
#endif
  for (; it != listed_end && *it < end; ++it) {
    const std::uint32_t t = *it;
    const TriangleTally& tally = all_tallies[t];
    // The tallies may have changed since they were allocated: LOD 0 is corners only, and a
    // triangle whose grid no longer fits where it was placed (its LOD raised, or its vertex
    // count not its LOD's) is left alone rather than written over its neighbours or past
    // the pool (test Tessellator.PassesGivenInputsThatDisagreeWriteNothingPastThePools).
    if (tally.lod == 0 || first_vertex[t] == kNotAllocated) continue;
    const std::uint32_t lod = std::min(tally.lod, kMaxTessellationLod);
    const std::uint32_t grid_vertices = kGridVertices[lod];
    if (tally.vertices != grid_vertices || first_vertex[t] + std::uint64_t(grid_vertices) > vertices_used) continue;
    // Displaced, a triangle now at its whole LOD on every edge is left as tessellated;
    // undisplaced it is written (as its grid), as every listed triangle is, so what tessellate
    // leaves to this pass is always written (test LeavingTheMorphingVerticesToMorphGivesTheSamePools).
    const float whole = float(tally.lod);
    if (displace && tally.edge_lods[0] == whole && tally.edge_lods[1] == whole && tally.edge_lods[2] == whole) continue;
    formats::SubdVertex* const out = pool + first_vertex[t];
#if PROBEFORGE_MORPH_X86
    if (lanes && lod <= kMorphLanesMaxLod) {
      MorphLaneBatch& batch = batches[lod];
      morph_lane_add(mesh, tally, t, out, batch);
      written += grid_vertices;
      if (batch.count == kMorphLanes) morph_lanes_avx2(batch, lod);
      continue;
    }
#endif
    switch (lod) {
      case 1:
        written += morph_triangle_of_size<2>(mesh, tally, t, out, displace);
        break;
      case 2:
        written += morph_triangle_of_size<4>(mesh, tally, t, out, displace);
        break;
      case 3:
        written += morph_triangle_of_size<8>(mesh, tally, t, out, displace);
        break;
      case 4:
        written += morph_triangle_of_size<16>(mesh, tally, t, out, displace);
        break;
      default:
        written += morph_triangle_of_size<0>(mesh, tally, t, out, displace);
        break;
    }
  }
#if PROBEFORGE_MORPH_X86
  for (std::uint32_t lod = 1; lod <= kMorphLanesMaxLod; ++lod) morph_lanes_avx2(batches[lod], lod);
#endif
  return written;
}

}  // namespace probeforge::runtime
