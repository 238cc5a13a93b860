#include "probeforge/runtime/irradiance_sampler.h"

#include <cmath>
#include <cstring>

#include "probeforge/formats/octahedral.h"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#include <immintrin.h>
#define PROBEFORGE_SAMPLER_AVX2 1
#endif

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

std::array<float, 3> unit_or_up(const std::array<float, 3>& normal) {
  const float len = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  return len > 0 ? std::array<float, 3>{normal[0] / len, normal[1] / len, normal[2] / len}
                 : std::array<float, 3>{0, 1, 0};
}

#if PROBEFORGE_SAMPLER_AVX2

// The sampler's hot path on x86-64 with AVX2 and FMA (chosen at run time): probe_weights()
// and the SH blend fused, the eight corners in the eight lanes of one vector. It computes
// what probe_weights() computes, with the same operations per corner up to the normalising
// sum (the library builds with -ffp-contract=off, so nothing is fused behind its back); the
// sum, the SH blend (explicit fused multiply-adds) and the evaluation run in another order,
// so it agrees with sample_irradiance_portable() to float rounding (tested). Single and
// batch calls both come here, so they agree bit for bit.
#define PROBEFORGE_AVX2 __attribute__((target("avx2,fma")))

PROBEFORGE_AVX2 inline __m256 select8(__m256 mask, __m256 a, __m256 b) { return _mm256_blendv_ps(b, a, mask); }

PROBEFORGE_AVX2 inline float sum8(__m256 v) {
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

// Bilinear PCF of the eight corners, as pcf_from_footprint() does it (probe_weights.cpp).
PROBEFORGE_AVX2 __m256 pcf8(const fmt::ProbeDepth* depths, const std::uint32_t* probe, __m256 dx, __m256 dy,
                            __m256 dz, __m256 dist, float depth_bias_m) {
  const __m256 sign_bit = _mm256_set1_ps(-0.0f);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
  const __m256 minus_one = _mm256_set1_ps(-1.0f);
  // Octahedral footprint (depth_footprint()).
  const __m256 l1 = _mm256_add_ps(_mm256_add_ps(_mm256_andnot_ps(sign_bit, dx), _mm256_andnot_ps(sign_bit, dy)),
                                  _mm256_andnot_ps(sign_bit, dz));
  const __m256 r = _mm256_div_ps(one, select8(_mm256_cmp_ps(l1, zero, _CMP_GT_OQ), l1, one));
  __m256 u = _mm256_mul_ps(dx, r), v = _mm256_mul_ps(dz, r);
  const __m256 sign_u = select8(_mm256_cmp_ps(u, zero, _CMP_GE_OQ), one, minus_one);
  const __m256 sign_v = select8(_mm256_cmp_ps(v, zero, _CMP_GE_OQ), one, minus_one);
  const __m256 fu = _mm256_mul_ps(_mm256_sub_ps(one, _mm256_andnot_ps(sign_bit, v)), sign_u);
  const __m256 fv = _mm256_mul_ps(_mm256_sub_ps(one, _mm256_andnot_ps(sign_bit, u)), sign_v);
  const __m256 below = _mm256_cmp_ps(dy, zero, _CMP_LT_OQ);
  u = select8(below, fu, u);
  v = select8(below, fv, v);
  const __m256 side = _mm256_set1_ps(float(fmt::kDepthSide));
  // (u * 0.5 + 0.5) * side - 0.5, unfused, as depth_footprint() rounds it.
  const __m256 fx = _mm256_sub_ps(_mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(u, half), half), side), half);
  const __m256 fy = _mm256_sub_ps(_mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(v, half), half), side), half);
  const __m256 last = _mm256_set1_ps(float(fmt::kDepthSide - 1));
  const __m256 i0 = _mm256_min_ps(last, _mm256_max_ps(_mm256_floor_ps(fx), minus_one));
  const __m256 j0 = _mm256_min_ps(last, _mm256_max_ps(_mm256_floor_ps(fy), minus_one));
  const __m256 wx = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(fx, i0), zero), one);
  const __m256 wy = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(fy, j0), zero), one);
  // Stored texel (i0 + 1, j0 + 1) of the bordered map; exact small integers in float.
  const __m256 texel = _mm256_add_ps(
      _mm256_mul_ps(_mm256_add_ps(j0, one), _mm256_set1_ps(float(fmt::kDepthStoredSide))), _mm256_add_ps(i0, one));
  alignas(32) std::int32_t offset[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(offset), _mm256_cvttps_epi32(texel));
  // The depth each corner tests against, as the bits of the smallest half >= it; in the
  // normal half range by rounding the float's bits up (probe_weights.cpp says why that is exact).
  const __m256 d = _mm256_sub_ps(dist, _mm256_set1_ps(depth_bias_m));
  const __m256i bits = _mm256_castps_si256(d);
  const __m256i normal_range = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(0x38800000), bits),
                                                   _mm256_cmpgt_epi32(_mm256_set1_epi32(0x477FE001), bits));
  // depth >= at_least, that is depth > at_least - 1
  const __m256i threshold = _mm256_srli_epi32(_mm256_add_epi32(bits, _mm256_set1_epi32(0x1FFF - 0x38000000)), 13);
  const __m256i below_threshold = _mm256_sub_epi32(threshold, _mm256_set1_epi32(1));
  // Two texels of each row as one 32-bit read (built into vectors from registers: eight
  // narrow stores read back as one wide load would stall on store forwarding).
  std::uint32_t row0[8], row1[8];
  for (int k = 0; k < 8; ++k) {
    const std::uint16_t* t = depths[probe[k]].depth_half + offset[k];
    std::memcpy(&row0[k], t, 4);
    std::memcpy(&row1[k], t + fmt::kDepthStoredSide, 4);
  }
  const __m256i r0 = _mm256_setr_epi32(int(row0[0]), int(row0[1]), int(row0[2]), int(row0[3]), int(row0[4]),
                                       int(row0[5]), int(row0[6]), int(row0[7]));
  const __m256i r1 = _mm256_setr_epi32(int(row1[0]), int(row1[1]), int(row1[2]), int(row1[3]), int(row1[4]),
                                       int(row1[5]), int(row1[6]), int(row1[7]));
  const __m256i low = _mm256_set1_epi32(0xFFFF);
  const __m256 m00 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_and_si256(r0, low), below_threshold));
  const __m256 m10 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_srli_epi32(r0, 16), below_threshold));
  const __m256 m01 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_and_si256(r1, low), below_threshold));
  const __m256 m11 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_srli_epi32(r1, 16), below_threshold));
  const __m256 nx = _mm256_sub_ps(one, wx), ny = _mm256_sub_ps(one, wy);
  __m256 vis = _mm256_and_ps(m00, _mm256_mul_ps(nx, ny));
  vis = _mm256_add_ps(vis, _mm256_and_ps(m10, _mm256_mul_ps(wx, ny)));
  vis = _mm256_add_ps(vis, _mm256_and_ps(m01, _mm256_mul_ps(nx, wy)));
  vis = _mm256_add_ps(vis, _mm256_and_ps(m11, _mm256_mul_ps(wx, wy)));
  // Tested: far enough from the probe for a direction, and in front (d > 0; NaN is not).
  const __m256 tested =
      _mm256_and_ps(_mm256_cmp_ps(dist, _mm256_set1_ps(1e-6f), _CMP_GT_OQ), _mm256_cmp_ps(d, zero, _CMP_GT_OQ));
  vis = select8(tested, vis, one);
  // Depths outside the normal half range (below 6e-5 m; past 65504 m): the general path.
  if (const int odd = _mm256_movemask_ps(_mm256_andnot_ps(_mm256_castsi256_ps(normal_range), tested))) {
    alignas(32) float fvis[8], fdx[8], fdy[8], fdz[8], fdist[8];
    _mm256_store_ps(fvis, vis);
    _mm256_store_ps(fdx, dx);
    _mm256_store_ps(fdy, dy);
    _mm256_store_ps(fdz, dz);
    _mm256_store_ps(fdist, dist);
    for (int k = 0; k < 8; ++k)
      if ((odd >> k) & 1) fvis[k] = pcf_visibility(depths[probe[k]], {fdx[k], fdy[k], fdz[k]}, fdist[k], depth_bias_m);
    vis = _mm256_load_ps(fvis);
  }
  return vis;
}

// A batch runs in blocks, each in three passes over its points (locate, weigh, blend): each
// pass's iterations are short and independent, so the processor overlaps several points'
// dependency chains (cell lookup, depth reads, SH reads) instead of waiting on one.
constexpr std::size_t kBlock = 32;

struct Located {
  const LoadedChunk* chunk = nullptr;  // null: in no resident cell
  std::uint32_t cell = 0;
  float t[3];    // parametric coordinates in the cell
  float rel[3];  // the biased point from the cell's min corner, metres
  float edge;    // the cell's edge, metres
};

struct Weighted {
  alignas(32) std::uint32_t probe[8];  // a pruned corner repeats a valid one, with weight zero
  alignas(32) float weight[8];         // normalised
};

// Pass 1: the leaf cell, and the point relative to it. The fast path takes a point whose
// chunk the memo holds and whose cell exists, with locate_cell()'s arithmetic in vectors of
// the three axes (the same operations, so the same bits); anything else (a chunk not yet
// in the memo, a point on a missing chunk's face, outside every cell) goes through
// locate_cell() itself.
PROBEFORGE_AVX2 void to_located(const CellLocation& loc, const std::array<float, 3>& normal,
                                const ProbeWeightSettings& settings, Located& l) {
  const fmt::ChunkView& view = loc.chunk->view;
  const fmt::Cell& cell = view.cells[loc.cell];
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;
  const double cell_m = exact_power_of_two(6 - int(view.info.lattice_depth));
  l.chunk = loc.chunk;
  l.cell = loc.cell;
  l.edge = float(exact_power_of_two(6 - int(cell.level)));
  for (int a = 0; a < 3; ++a) {
    const double b = has_normal ? double(normal[std::size_t(a)] * settings.normal_bias_m) : 0.0;
    l.rel[a] = float(loc.local[std::size_t(a)] + b - cell_m * cell.lattice_min[a]);
    l.t[a] = loc.t[std::size_t(a)];
  }
}

PROBEFORGE_AVX2 bool locate_fast(const std::array<double, 3>& p, const std::array<float, 3>& normal,
                                 const ProbeWeightSettings& settings, const ChunkMemo& memo, Located& l) {
  const __m256d pos = _mm256_setr_pd(p[0], p[1], p[2], 0.0);
  const __m256d magnitude = _mm256_andnot_pd(_mm256_set1_pd(-0.0), pos);
  if (_mm256_movemask_pd(_mm256_cmp_pd(magnitude, _mm256_set1_pd(64.0 * 2147483647.0), _CMP_LE_OQ)) != 0xF)
    return false;  // far out, or NaN: locate_cell() says no
  const __m256d chunk_f = _mm256_floor_pd(_mm256_mul_pd(pos, _mm256_set1_pd(1.0 / 64.0)));  // exact scaling
  const __m128i key = _mm256_cvttpd_epi32(chunk_f);
  const int slot = _mm_movemask_ps(_mm_castsi128_ps(_mm_slli_epi32(key, 31))) & 7;  // the coordinates' parities
  const ChunkMemo::Entry& entry = memo.entries[std::size_t(slot)];
  if (!entry.chunk) return false;
  const __m128i stored = _mm_loadu_si128(reinterpret_cast<const __m128i*>(entry.key.data()));
  if ((_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(stored, key))) & 7) != 7) return false;
  const fmt::ChunkView& view = entry.chunk->view;
  const __m256d local = _mm256_sub_pd(pos, _mm256_mul_pd(chunk_f, _mm256_set1_pd(64.0)));  // exact: in [0, 64)
  const int lut_depth = int(view.info.cell_lut_depth);
  const __m128i lut = _mm256_cvttpd_epi32(
      _mm256_floor_pd(_mm256_mul_pd(local, _mm256_set1_pd(exact_power_of_two(lut_depth - 6)))));
  alignas(16) std::int32_t idx[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(idx), lut);
  const std::int64_t side = std::int64_t(1) << lut_depth;
  if (std::uint64_t(idx[0]) >= std::uint64_t(side) || std::uint64_t(idx[1]) >= std::uint64_t(side) ||
      std::uint64_t(idx[2]) >= std::uint64_t(side))
    return false;
  const std::uint32_t cell_index = view.cell_lut[std::size_t((idx[2] * side + idx[1]) * side + idx[0])];
  if (cell_index == fmt::kInvalidIndex) return false;
  const fmt::Cell& cell = view.cells[cell_index];
  const __m256d cell_m = _mm256_set1_pd(exact_power_of_two(6 - int(view.info.lattice_depth)));
  const __m256d corner =
      _mm256_mul_pd(cell_m, _mm256_setr_pd(cell.lattice_min[0], cell.lattice_min[1], cell.lattice_min[2], 0.0));
  const __m256d t = _mm256_mul_pd(_mm256_sub_pd(local, corner), _mm256_set1_pd(exact_power_of_two(int(cell.level) - 6)));
  const __m128 t_f = _mm256_cvtpd_ps(_mm256_min_pd(_mm256_max_pd(t, _mm256_setzero_pd()), _mm256_set1_pd(1.0)));
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;
  const __m128 n = _mm_setr_ps(normal[0], normal[1], normal[2], 0.0f);
  const __m256d bias =
      has_normal ? _mm256_cvtps_pd(_mm_mul_ps(n, _mm_set1_ps(settings.normal_bias_m))) : _mm256_setzero_pd();
  const __m128 rel = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_add_pd(local, bias), corner));
  alignas(16) float tf[4], rf[4];
  _mm_store_ps(tf, t_f);
  _mm_store_ps(rf, rel);
  l.chunk = entry.chunk;
  l.cell = cell_index;
  l.edge = float(exact_power_of_two(6 - int(cell.level)));
  for (int a = 0; a < 3; ++a) {
    l.t[a] = tf[a];
    l.rel[a] = rf[a];
  }
  return true;
}

PROBEFORGE_AVX2 void locate_block(const WorldSnapshot& world, const std::array<double, 3>* positions,
                                  const std::array<float, 3>* normals, std::size_t count,
                                  const ProbeWeightSettings& settings, ChunkMemo& memo, Located* out) {
  for (std::size_t i = 0; i < count; ++i) {
    if (locate_fast(positions[i], normals[i], settings, memo, out[i])) continue;
    CellLocation loc;
    if (locate_cell(world, positions[i], loc, memo))
      to_located(loc, normals[i], settings, out[i]);
    else
      out[i].chunk = nullptr;
  }
}

// Pass 2: the corners' weights (probe_weights()' arithmetic, eight corners in eight lanes).
PROBEFORGE_AVX2 SampleStatus weigh(const Located& l, const std::array<float, 3>& normal,
                                   const ProbeWeightSettings& settings, Weighted& out) {
  const fmt::ChunkView& view = l.chunk->view;
  const __m256i stored = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(view.cell_probes[l.cell].probe));
  const __m256i pruned = _mm256_cmpeq_epi32(stored, _mm256_set1_epi32(-1));
  const int pruned_bits = _mm256_movemask_ps(_mm256_castsi256_ps(pruned));
  if (pruned_bits == 0xFF) return SampleStatus::outside;  // unreachable for baked data: such cells are pruned
  const int any_valid = __builtin_ctz(unsigned(~pruned_bits) & 0xFFu);
  const __m256i probes =
      _mm256_blendv_epi8(stored, _mm256_set1_epi32(int(view.cell_probes[l.cell].probe[any_valid])), pruned);
  _mm256_store_si256(reinterpret_cast<__m256i*>(out.probe), probes);
  const __m256 valid = _mm256_andnot_ps(_mm256_castsi256_ps(pruned), _mm256_set1_ps(1.0f));
  const int valid_count = 8 - __builtin_popcount(unsigned(pruned_bits));
  const __m256 one = _mm256_set1_ps(1.0f);
  const float edge = l.edge;
  const float sx = 1.0f - l.t[0], sy = 1.0f - l.t[1], sz = 1.0f - l.t[2];
  // Corner k = x + 2y + 4z.
  const __m256 corner_x = _mm256_setr_ps(0, edge, 0, edge, 0, edge, 0, edge);
  const __m256 corner_y = _mm256_setr_ps(0, 0, edge, edge, 0, 0, edge, edge);
  const __m256 corner_z = _mm256_setr_ps(0, 0, 0, 0, edge, edge, edge, edge);
  const __m256 tx = _mm256_setr_ps(sx, l.t[0], sx, l.t[0], sx, l.t[0], sx, l.t[0]);
  const __m256 ty = _mm256_setr_ps(sy, sy, l.t[1], l.t[1], sy, sy, l.t[1], l.t[1]);
  const __m256 tz = _mm256_setr_ps(sz, sz, sz, sz, l.t[2], l.t[2], l.t[2], l.t[2]);
  // Each probe's relocation offset: the first three of its four leading floats, eight rows
  // of four transposed into columns (plain loads: AMD's gathers are microcoded and slower).
  __m256 ox, oy, oz;
  {
    const fmt::Probe* pr = view.probes.data();
    const __m256 a0 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pr[out.probe[0]].offset_m)), _mm_loadu_ps(pr[out.probe[4]].offset_m), 1);
    const __m256 a1 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pr[out.probe[1]].offset_m)), _mm_loadu_ps(pr[out.probe[5]].offset_m), 1);
    const __m256 a2 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pr[out.probe[2]].offset_m)), _mm_loadu_ps(pr[out.probe[6]].offset_m), 1);
    const __m256 a3 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pr[out.probe[3]].offset_m)), _mm_loadu_ps(pr[out.probe[7]].offset_m), 1);
    // Lanes (k, k + 4): rows a0 .. a3 are corners 0 .. 3 (low half) and 4 .. 7 (high half).
    const __m256 t0 = _mm256_unpacklo_ps(a0, a1);  // x0 x1 y0 y1 | x4 x5 y4 y5
    const __m256 t1 = _mm256_unpacklo_ps(a2, a3);  // x2 x3 y2 y3 | x6 x7 y6 y7
    const __m256 t2 = _mm256_unpackhi_ps(a0, a1);  // z0 z1 w0 w1 | ...
    const __m256 t3 = _mm256_unpackhi_ps(a2, a3);
    ox = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));  // x0 x1 x2 x3 | x4 x5 x6 x7
    oy = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
    oz = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
  }
  const __m256 dx = _mm256_sub_ps(_mm256_set1_ps(l.rel[0]), _mm256_add_ps(corner_x, ox));
  const __m256 dy = _mm256_sub_ps(_mm256_set1_ps(l.rel[1]), _mm256_add_ps(corner_y, oy));
  const __m256 dz = _mm256_sub_ps(_mm256_set1_ps(l.rel[2]), _mm256_add_ps(corner_z, oz));
  __m256 w = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(tx, ty), tz), valid);
  const __m256 dist = _mm256_sqrt_ps(
      _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz)));
  const __m256 far = _mm256_cmp_ps(dist, _mm256_set1_ps(1e-6f), _CMP_GT_OQ);
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;
  if (settings.direction_weight && has_normal) {
    const __m256 dot = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(dx, _mm256_set1_ps(normal[0])), _mm256_mul_ps(dy, _mm256_set1_ps(normal[1]))),
        _mm256_mul_ps(dz, _mm256_set1_ps(normal[2])));
    const __m256 c = _mm256_div_ps(_mm256_xor_ps(dot, _mm256_set1_ps(-0.0f)), select8(far, dist, one));
    const __m256 h = _mm256_mul_ps(_mm256_add_ps(c, one), _mm256_set1_ps(0.5f));
    w = _mm256_mul_ps(w, select8(far, _mm256_add_ps(_mm256_mul_ps(h, h), _mm256_set1_ps(0.2f)), one));
  }
  const __m256 full =
      settings.pcf ? _mm256_mul_ps(w, pcf8(view.depths.data(), out.probe, dx, dy, dz, dist, settings.depth_bias_m)) : w;
  const float sum_full = sum8(full);
  const bool fallback = !(sum_full > 0);
  const float sum = fallback ? sum8(w) : sum_full;
  if (sum > 0)
    _mm256_store_ps(out.weight, _mm256_div_ps(fallback ? w : full, _mm256_set1_ps(sum)));
  else  // the point sits exactly on a zero-weight corner pattern: equal weights
    _mm256_store_ps(out.weight, _mm256_mul_ps(valid, _mm256_set1_ps(1.0f / float(valid_count))));
  return fallback ? SampleStatus::visibility_fallback : SampleStatus::ok;
}

// The lanes of channel c in the four blend vectors: lane j of vector v is float 8 v + j of
// the SH, channel (8 v + j) % 3, except vector 3, which holds floats 19 .. 26 and counts
// only its lanes 5 .. 7 (floats 24 .. 26).
alignas(32) constexpr std::int32_t kChannelLanes[3][4][8] = {
    {{-1, 0, 0, -1, 0, 0, -1, 0}, {0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, -1, 0, 0, -1, 0, 0}, {0, 0, 0, 0, 0, -1, 0, 0}},
    {{0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, -1, 0, 0, -1, 0, 0}, {-1, 0, 0, -1, 0, 0, -1, 0}, {0, 0, 0, 0, 0, 0, -1, 0}},
    {{0, 0, -1, 0, 0, -1, 0, 0}, {-1, 0, 0, -1, 0, 0, -1, 0}, {0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, 0, 0, 0, 0, 0, -1}}};

// Pass 3: blend the corners' SH, 27 floats each: floats 0 .. 23 in three vectors, then
// 19 .. 26 (so the read stays inside the probe) with the basis zero on the five it
// repeats; evaluate once for the normal. A pruned corner adds its weight, zero, times a
// valid probe's SH: cheaper than a branch.
PROBEFORGE_AVX2 std::array<float, 3> blend(const fmt::ProbeSh* sh, const Weighted& wt, const std::array<float, 3>& normal) {
  __m256 acc0 = _mm256_setzero_ps(), acc1 = acc0, acc2 = acc0, acc3 = acc0;
  for (int k = 0; k < 8; ++k) {
    const __m256 wk = _mm256_broadcast_ss(&wt.weight[k]);
    const float* c = sh[wt.probe[k]].coeff;
    acc0 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(c), acc0);
    acc1 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(c + 8), acc1);
    acc2 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(c + 16), acc2);
    acc3 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(c + 19), acc3);
  }
  // The basis times the band kernel (sh_basis(), kShBandKernel) for the unit normal, as
  // y0 .. y7 in one vector: (1, y, z, x, x, y, z, x) * (1, 1, 1, 1, y, z, z, z) scaled, with
  // 3 z^2 - 1 in lane 6 from its scale and offset.
  const float len2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
  __m128 n = len2 > 0 ? _mm_div_ps(_mm_setr_ps(normal[0], normal[1], normal[2], 1.0f), _mm_set1_ps(std::sqrt(len2)))
                      : _mm_setr_ps(0.0f, 1.0f, 0.0f, 1.0f);
  n = _mm_insert_ps(n, _mm_set_ss(1.0f), 0x30);  // lane 3 = 1
  const __m256 xyz1 = _mm256_castps128_ps256(n);
  const __m256 a = _mm256_permutevar8x32_ps(xyz1, _mm256_setr_epi32(3, 1, 2, 0, 0, 1, 2, 0));
  const __m256 b = _mm256_permutevar8x32_ps(xyz1, _mm256_setr_epi32(3, 3, 3, 3, 1, 2, 2, 2));
  constexpr float c0 = 0.282094792f * kShBandKernel[0], c1 = 0.488602512f * kShBandKernel[1];
  constexpr float c2 = 1.092548431f * kShBandKernel[2], c6 = 0.315391565f * kShBandKernel[2];
  const __m256 y = _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(a, b), _mm256_setr_ps(c0, c1, c1, c1, c2, c2, 3.0f * c6, c2)),
                                 _mm256_setr_ps(0, 0, 0, 0, 0, 0, -c6, 0));
  const float nx = _mm_cvtss_f32(n), ny = _mm_cvtss_f32(_mm_shuffle_ps(n, n, 1));
  const float y8 = 0.546274215f * kShBandKernel[2] * (nx * nx - ny * ny);
  // Float f of the blend is coefficient f / 3, channel f % 3.
  const __m256 p0 = _mm256_mul_ps(acc0, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2)));
  const __m256 p1 = _mm256_mul_ps(acc1, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5)));
  const __m256 p2 = _mm256_mul_ps(acc2, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7)));
  const __m256 p3 = _mm256_mul_ps(acc3, _mm256_setr_ps(0, 0, 0, 0, 0, y8, y8, y8));
  // Each channel's lanes by mask (kChannelLanes), then the three sums at once.
  __m256 ch[3];
  for (int c = 0; c < 3; ++c) {
    const float* m = reinterpret_cast<const float*>(kChannelLanes[c][0]);
    ch[c] = _mm256_add_ps(_mm256_add_ps(_mm256_and_ps(p0, _mm256_load_ps(m)), _mm256_and_ps(p1, _mm256_load_ps(m + 8))),
                          _mm256_add_ps(_mm256_and_ps(p2, _mm256_load_ps(m + 16)), _mm256_and_ps(p3, _mm256_load_ps(m + 24))));
  }
  const __m256 rg = _mm256_hadd_ps(ch[0], ch[1]);  // r01 r23 g01 g23 | r45 r67 g45 g67
  const __m256 bb = _mm256_hadd_ps(ch[2], ch[2]);
  const __m256 sums = _mm256_hadd_ps(rg, bb);  // r0123 g0123 b0123 b0123 | r4567 g4567 ...
  __m128 e = _mm_add_ps(_mm256_castps256_ps128(sums), _mm256_extractf128_ps(sums, 1));
  e = _mm_max_ps(e, _mm_setzero_ps());  // never negative (and e is never NaN)
  alignas(16) float rgb[4];
  _mm_store_ps(rgb, e);
  return {rgb[0], rgb[1], rgb[2]};
}

PROBEFORGE_AVX2 void sample_avx2(const WorldSnapshot& world, const std::array<double, 3>* positions,
                                 const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                                 const ProbeWeightSettings& settings) {
  ChunkMemo memo;
  Located located[kBlock];
  Weighted weighted[kBlock];
  for (std::size_t begin = 0; begin < count; begin += kBlock) {
    const std::size_t n = count - begin < kBlock ? count - begin : kBlock;
    locate_block(world, positions + begin, normals + begin, n, settings, memo, located);
    for (std::size_t i = 0; i < n; ++i) {
      IrradianceSample& o = out[begin + i];
      o.rgb = {0, 0, 0};
      o.status = located[i].chunk ? weigh(located[i], normals[begin + i], settings, weighted[i]) : SampleStatus::outside;
    }
    for (std::size_t i = 0; i < n; ++i) {
      IrradianceSample& o = out[begin + i];
      if (o.status == SampleStatus::outside) continue;
      const std::span<const fmt::ProbeSh> sh = world.chunk_sh(located[i].chunk);
      if (sh.size() != located[i].chunk->view.probes.size()) continue;  // a chunk without PROBE_SH: unlit
      o.rgb = blend(sh.data(), weighted[i], normals[begin + i]);
    }
  }
}

#undef PROBEFORGE_AVX2
#endif

// The portable path: probe_weights(), then the blend.
IrradianceSample sample_from_weights(const WorldSnapshot& world, const std::array<double, 3>& position,
                                     const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  const ProbeWeights w = probe_weights(world, position, normal, settings);
  out.status = w.status;
  if (w.count == 0) return out;
  const std::span<const fmt::ProbeSh> sh = world.chunk_sh(w.chunk);
  if (sh.size() != w.chunk->view.probes.size()) return out;  // a chunk without PROBE_SH: unlit
  // Irradiance is linear in the SH: blend the taps' coefficients, then evaluate once.
  Sh9Rgb blended;
  for (int i = 0; i < w.count; ++i) {
    const ProbeTap& tap = w.taps[std::size_t(i)];
    const float* c = sh[tap.probe].coeff;
    for (int j = 0; j < kShCoefficients; ++j)
      for (int k = 0; k < 3; ++k) blended.c[std::size_t(j)][std::size_t(k)] += tap.weight * c[j * 3 + k];
  }
  out.rgb = sh_irradiance(blended, unit_or_up(normal));
  return out;
}

using SampleFunction = void (*)(const WorldSnapshot&, const std::array<double, 3>*, const std::array<float, 3>*,
                                std::size_t, IrradianceSample*, const ProbeWeightSettings&);

void sample_portable(const WorldSnapshot& world, const std::array<double, 3>* positions,
                     const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                     const ProbeWeightSettings& settings) {
  for (std::size_t i = 0; i < count; ++i) out[i] = sample_from_weights(world, positions[i], normals[i], settings);
}

// Chosen once, by what this processor runs.
SampleFunction sample_function() {
#if PROBEFORGE_SAMPLER_AVX2
  static const SampleFunction chosen =
      __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? &sample_avx2 : &sample_portable;
  return chosen;
#else
  return &sample_portable;
#endif
}

}  // namespace

IrradianceSample sample_irradiance(const WorldSnapshot& world, const std::array<double, 3>& position,
                                   const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  IrradianceSample out;
  sample_function()(world, &position, &normal, 1, &out, settings);
  return out;
}

IrradianceSample sample_irradiance_portable(const WorldSnapshot& world, const std::array<double, 3>& position,
                                            const std::array<float, 3>& normal, const ProbeWeightSettings& settings) {
  return sample_from_weights(world, position, normal, settings);
}

void sample_irradiance_batch(const WorldSnapshot& world, const std::array<double, 3>* positions,
                             const std::array<float, 3>* normals, std::size_t count, IrradianceSample* out,
                             const ProbeWeightSettings& settings) {
  sample_function()(world, positions, normals, count, out, settings);
}

}  // namespace probeforge::runtime
