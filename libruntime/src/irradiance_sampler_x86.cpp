// The irradiance sampler on x86-64, fused: probe_weights() and the SH blend in one pass
// over a block of points, the eight corners of a cell in the eight lanes of a vector. Two
// paths: AVX2 + FMA (a point a vector), and AVX-512 F/VL/DQ/BW (two points a vector in the
// weighing and depth-test passes, a corner's 27 SH floats in two vectors in the blend).
//
// Arithmetic: per corner the same operations as probe_weights() (the library builds with
// -ffp-contract=off, so nothing is fused behind the code's back) up to the normalising sum;
// that sum, the SH blend (explicit fused multiply-adds) and the evaluation run in another
// order, so results agree with sample_irradiance_portable() to float rounding, in every
// status (tested). The AVX-512 path computes the weights bit for bit as the AVX2 path does
// (the same operations lane by lane, the sum in the same order; checked when it was written
// by comparing the two with the blend alike); only its evaluation of the blended SH adds in
// another order. Single and batch calls take the same path, so they
// agree bit for bit.
//
// Speed: a batch runs in blocks of kBlock points, each block in five short passes (locate,
// corners, weigh, depth test, blend with its basis). One point's work is a long chain of
// dependent loads and divisions; a pass's iterations are short and independent, so the
// processor overlaps several points instead of waiting on one (measured: 3.6 M samples/s
// for the point-at-a-time portable loop, 10.7 M fused in three passes, more in six; README).
// The basis, a pass of its own at first, is computed where the blend reads it: it has no
// loads to overlap, so its stores and reloads were pure cost (AVX-512 2 - 5% less time,
// AVX2 about 1%).
//
// Functions carry target attributes rather than the file being built with -mavx2: inline
// functions from headers instantiated here must not leak AVX2 code to other callers.
#include "irradiance_sampler_x86.h"

#if PROBEFORGE_SAMPLER_X86

// GCC 12's AVX-512 intrinsics hand their builtins a deliberately undefined operand, which
// -Wmaybe-uninitialized reports wherever they are inlined (GCC bug 105593).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <cmath>
#include <cstring>

#include "probeforge/formats/octahedral.h"

#define PROBEFORGE_AVX2 __attribute__((target("avx2,fma")))
#define PROBEFORGE_AVX512 __attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw")))

namespace probeforge::runtime {
namespace {

namespace fmt = probeforge::formats;

constexpr std::size_t kBlock = 32;

// Probe indices scale to 32-bit offsets into the depth maps and SH arrays (halves and
// floats) below this many probes in a chunk; a point in a chunk with more takes the portable
// path. (No real chunk comes near: that many probes are tens of GiB.)
constexpr std::size_t kMaxProbes = (std::size_t(1) << 32) / (sizeof(fmt::ProbeDepth) / 2) - 1;

struct Located {
  const LoadedChunk* chunk = nullptr;  // null: in no resident cell
  std::uint32_t cell = 0;
  float t[3];    // parametric coordinates in the cell
  float rel[3];  // the biased point from the cell's min corner, metres
  float edge;    // the cell's edge, metres
};

// One point's corners between passes.
struct Corners {
  alignas(32) std::uint32_t probe[8];  // a pruned corner repeats a valid one, with weight zero
  alignas(32) float valid[8];          // 1 or 0
  alignas(32) float ox[8], oy[8], oz[8];  // relocation offsets
  alignas(32) float w[8];                 // trilinear x direction weight
  alignas(32) float wx[8], wy[8];         // bilinear weights of the depth footprint
  alignas(32) std::int32_t below[8];      // a depth texel is visible when its bits exceed this
  alignas(32) float tested[8];            // mask: lanes the depth test applies to
  alignas(32) float odd_vis[8];           // visibility of lanes outside the half fast path
  alignas(32) std::uint32_t texel[8];     // the footprint's first texel, in halves from the first map's start
  alignas(32) std::uint32_t sh_float[8];  // each probe's SH, in floats from the first probe's
  int odd = 0;                            // lanes taking odd_vis
  float valid_count = 0;
  alignas(32) float weight[8];  // normalised
};

struct Basis {
  alignas(32) float y[8];  // the SH basis times the band kernel, coefficients 0 .. 7
  float y8;
};

PROBEFORGE_AVX2 inline __m256 select8(__m256 mask, __m256 a, __m256 b) { return _mm256_blendv_ps(b, a, mask); }

PROBEFORGE_AVX2 inline float sum8(__m256 v) {
  const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
  return _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)));
}

// Pass 1: the leaf cell, and the point relative to it. The fast path takes a point whose
// chunk the memo holds and whose cell exists, with locate_cell()'s arithmetic in vectors of
// the three axes (the same operations, so the same bits); anything else (a chunk not yet in
// the memo, a point on a missing chunk's face, outside every cell) goes through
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
  const __m256d t =
      _mm256_mul_pd(_mm256_sub_pd(local, corner), _mm256_set1_pd(exact_power_of_two(int(cell.level) - 6)));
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

// Probes k and k + 4's first four floats (offset x, y, z, then lattice x), in the low and
// high half.
PROBEFORGE_AVX2 inline __m256 offset_rows(const fmt::Probe* pr, const std::uint32_t* probe, int k) {
  return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pr[probe[k]].offset_m)),
                              _mm_loadu_ps(pr[probe[k + 4]].offset_m), 1);
}

// Pass 2, in two steps over the block: the corners' probes, then their relocation offsets
// (whose reads then go out as a loop of independent loads rather than one link each of the
// block's chains; measured 3 - 5% of the batch with PCF). False for a cell whose eight
// probes were all pruned (unreachable for baked data: such cells are pruned too).
PROBEFORGE_AVX2 bool gather_corners(const Located& l, Corners& c) {
  const fmt::ChunkView& view = l.chunk->view;
  const std::uint32_t* cell_probes = view.cell_probes[l.cell].probe;
  const __m256i stored = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cell_probes));
  const __m256i pruned = _mm256_cmpeq_epi32(stored, _mm256_set1_epi32(-1));
  const int pruned_bits = _mm256_movemask_ps(_mm256_castsi256_ps(pruned));
  if (pruned_bits == 0xFF) return false;
  const int any_valid = __builtin_ctz(unsigned(~pruned_bits) & 0xFFu);
  const __m256i probes = _mm256_blendv_epi8(stored, _mm256_set1_epi32(int(cell_probes[any_valid])), pruned);
  _mm256_store_si256(reinterpret_cast<__m256i*>(c.probe), probes);
  _mm256_store_si256(reinterpret_cast<__m256i*>(c.sh_float), _mm256_mullo_epi32(probes, _mm256_set1_epi32(27)));
  _mm256_store_ps(c.valid, _mm256_andnot_ps(_mm256_castsi256_ps(pruned), _mm256_set1_ps(1.0f)));
  c.valid_count = float(8 - __builtin_popcount(unsigned(pruned_bits)));
  return true;
}

PROBEFORGE_AVX2 void gather_offsets(const Located& l, Corners& c) {
  const fmt::ChunkView& view = l.chunk->view;
  // The first three of each probe's four leading floats, eight rows transposed into columns
  // (plain loads: this AMD part's gathers are microcoded and measured slower). Rows a0 .. a3
  // hold corners 0 .. 3 in their low halves and 4 .. 7 in their high halves.
  const fmt::Probe* pr = view.probes.data();
  const __m256 a0 = offset_rows(pr, c.probe, 0), a1 = offset_rows(pr, c.probe, 1);
  const __m256 a2 = offset_rows(pr, c.probe, 2), a3 = offset_rows(pr, c.probe, 3);
  const __m256 t0 = _mm256_unpacklo_ps(a0, a1);  // x0 x1 y0 y1 | x4 x5 y4 y5
  const __m256 t1 = _mm256_unpacklo_ps(a2, a3);  // x2 x3 y2 y3 | x6 x7 y6 y7
  const __m256 t2 = _mm256_unpackhi_ps(a0, a1);  // z0 z1 . . | z4 z5 . .
  const __m256 t3 = _mm256_unpackhi_ps(a2, a3);
  _mm256_store_ps(c.ox, _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)));
  _mm256_store_ps(c.oy, _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)));
  _mm256_store_ps(c.oz, _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)));
}

// The octahedral footprint of each probe-to-point vector in its depth map
// (depth_footprint()) and the depth each corner tests against, for pass 4.
PROBEFORGE_AVX2 void prepare_depth_test(const fmt::ProbeDepth* depths, __m256 dx, __m256 dy, __m256 dz,
                                        __m256 dist, float depth_bias_m, Corners& c) {
  const __m256 sign_bit = _mm256_set1_ps(-0.0f);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
  const __m256 minus_one = _mm256_set1_ps(-1.0f);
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
  // (u * 0.5 + 0.5) * side - 0.5, as depth_footprint() rounds it.
  const __m256 fx = _mm256_sub_ps(_mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(u, half), half), side), half);
  const __m256 fy = _mm256_sub_ps(_mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(v, half), half), side), half);
  const __m256 last = _mm256_set1_ps(float(fmt::kDepthSide - 1));
  const __m256 i0 = _mm256_min_ps(last, _mm256_max_ps(_mm256_floor_ps(fx), minus_one));
  const __m256 j0 = _mm256_min_ps(last, _mm256_max_ps(_mm256_floor_ps(fy), minus_one));
  _mm256_store_ps(c.wx, _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(fx, i0), zero), one));
  _mm256_store_ps(c.wy, _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(fy, j0), zero), one));
  // Stored texel (i0 + 1, j0 + 1) of the bordered map; exact small integers in float.
  const __m256 texel = _mm256_add_ps(
      _mm256_mul_ps(_mm256_add_ps(j0, one), _mm256_set1_ps(float(fmt::kDepthStoredSide))), _mm256_add_ps(i0, one));
  // In halves from the first map: below 2^32 for fewer than kMaxProbes probes.
  const __m256i probes = _mm256_load_si256(reinterpret_cast<const __m256i*>(c.probe));
  const __m256i map_start = _mm256_mullo_epi32(probes, _mm256_set1_epi32(int(sizeof(fmt::ProbeDepth) / 2)));
  _mm256_store_si256(reinterpret_cast<__m256i*>(c.texel), _mm256_add_epi32(map_start, _mm256_cvttps_epi32(texel)));
  // The depth each corner tests against as the bits of the smallest half >= it, in the
  // normal half range by rounding the float's bits up (probe_weights.cpp says why that is
  // exact): a texel is visible when its bits are at least those, above `below`.
  const __m256 d = _mm256_sub_ps(dist, _mm256_set1_ps(depth_bias_m));
  const __m256i bits = _mm256_castps_si256(d);
  const __m256i normal_range = _mm256_andnot_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(0x38800000), bits),
                                                   _mm256_cmpgt_epi32(_mm256_set1_epi32(0x477FE001), bits));
  const __m256i at_least = _mm256_srli_epi32(_mm256_add_epi32(bits, _mm256_set1_epi32(0x1FFF - 0x38000000)), 13);
  _mm256_store_si256(reinterpret_cast<__m256i*>(c.below), _mm256_sub_epi32(at_least, _mm256_set1_epi32(1)));
  // Tested: far enough from the probe for a direction, and in front (d > 0; NaN is not).
  const __m256 tested =
      _mm256_and_ps(_mm256_cmp_ps(dist, _mm256_set1_ps(1e-6f), _CMP_GT_OQ), _mm256_cmp_ps(d, zero, _CMP_GT_OQ));
  _mm256_store_ps(c.tested, tested);
  // Depths outside the normal half range (below 6e-5 m; past 65504 m): the general path.
  c.odd = _mm256_movemask_ps(_mm256_andnot_ps(_mm256_castsi256_ps(normal_range), tested));
  if (c.odd) {
    alignas(32) float fdx[8], fdy[8], fdz[8], fdist[8];
    _mm256_store_ps(fdx, dx);
    _mm256_store_ps(fdy, dy);
    _mm256_store_ps(fdz, dz);
    _mm256_store_ps(fdist, dist);
    for (int k = 0; k < 8; ++k)
      if ((c.odd >> k) & 1)
        c.odd_vis[k] = pcf_visibility(depths[c.probe[k]], {fdx[k], fdy[k], fdz[k]}, fdist[k], depth_bias_m);
  }
}

// Pass 3: trilinear x direction weights of the corners, and the depth footprints.
PROBEFORGE_AVX2 void weigh(const Located& l, const std::array<float, 3>& normal, const ProbeWeightSettings& settings,
                           Corners& c) {
  const __m256 one = _mm256_set1_ps(1.0f), zero = _mm256_setzero_ps();
  const __m256 edge = _mm256_set1_ps(l.edge);
  // Corner k = x + 2y + 4z: lanes with bit x, y, z set take t (else 1 - t) and sit an edge on.
  const __m256 t0 = _mm256_set1_ps(l.t[0]), t1 = _mm256_set1_ps(l.t[1]), t2 = _mm256_set1_ps(l.t[2]);
  const __m256 tx = _mm256_blend_ps(_mm256_sub_ps(one, t0), t0, 0xAA);
  const __m256 ty = _mm256_blend_ps(_mm256_sub_ps(one, t1), t1, 0xCC);
  const __m256 tz = _mm256_blend_ps(_mm256_sub_ps(one, t2), t2, 0xF0);
  const __m256 dx = _mm256_sub_ps(_mm256_set1_ps(l.rel[0]), _mm256_add_ps(_mm256_blend_ps(zero, edge, 0xAA), _mm256_load_ps(c.ox)));
  const __m256 dy = _mm256_sub_ps(_mm256_set1_ps(l.rel[1]), _mm256_add_ps(_mm256_blend_ps(zero, edge, 0xCC), _mm256_load_ps(c.oy)));
  const __m256 dz = _mm256_sub_ps(_mm256_set1_ps(l.rel[2]), _mm256_add_ps(_mm256_blend_ps(zero, edge, 0xF0), _mm256_load_ps(c.oz)));
  __m256 w = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(tx, ty), tz), _mm256_load_ps(c.valid));
  const __m256 dist = _mm256_sqrt_ps(
      _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz)));
  const bool has_normal = normal[0] != 0 || normal[1] != 0 || normal[2] != 0;
  if (settings.direction_weight && has_normal) {
    const __m256 far = _mm256_cmp_ps(dist, _mm256_set1_ps(1e-6f), _CMP_GT_OQ);
    const __m256 dot = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(dx, _mm256_set1_ps(normal[0])), _mm256_mul_ps(dy, _mm256_set1_ps(normal[1]))),
        _mm256_mul_ps(dz, _mm256_set1_ps(normal[2])));
    const __m256 unit = _mm256_set1_ps(direction_weight_scale(normal));
    const __m256 cosine =
        _mm256_div_ps(_mm256_mul_ps(_mm256_xor_ps(dot, _mm256_set1_ps(-0.0f)), unit), select8(far, dist, one));
    const __m256 h = _mm256_mul_ps(_mm256_add_ps(cosine, one), _mm256_set1_ps(0.5f));
    w = _mm256_mul_ps(w, select8(far, _mm256_add_ps(h, _mm256_set1_ps(0.5f)), one));
  }
  _mm256_store_ps(c.w, w);
  if (settings.pcf) prepare_depth_test(l.chunk->view.depths.data(), dx, dy, dz, dist, settings.depth_bias_m, c);
}

// Pass 4: the 2 x 2 depth test (pcf_from_footprint()), then the weights normalised, or the
// fallbacks probe_weights() documents.
PROBEFORGE_AVX2 SampleStatus depth_test(const fmt::ProbeDepth* depths, bool pcf, Corners& c) {
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 w = _mm256_load_ps(c.w);
  __m256 full = w;
  if (pcf) {
    // Two texels of each row as one 32-bit read, built into vectors from registers (eight
    // narrow stores read back as one wide load would stall on store forwarding).
    const std::uint16_t* halves = reinterpret_cast<const std::uint16_t*>(depths);  // the maps are arrays of halves
    std::uint32_t row0[8], row1[8];
    for (int k = 0; k < 8; ++k) {
      std::memcpy(&row0[k], halves + c.texel[k], 4);
      std::memcpy(&row1[k], halves + c.texel[k] + fmt::kDepthStoredSide, 4);
    }
    const __m256i r0 = _mm256_setr_epi32(int(row0[0]), int(row0[1]), int(row0[2]), int(row0[3]), int(row0[4]),
                                         int(row0[5]), int(row0[6]), int(row0[7]));
    const __m256i r1 = _mm256_setr_epi32(int(row1[0]), int(row1[1]), int(row1[2]), int(row1[3]), int(row1[4]),
                                         int(row1[5]), int(row1[6]), int(row1[7]));
    const __m256i below = _mm256_load_si256(reinterpret_cast<const __m256i*>(c.below));
    const __m256i low = _mm256_set1_epi32(0xFFFF);
    const __m256 m00 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_and_si256(r0, low), below));
    const __m256 m10 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_srli_epi32(r0, 16), below));
    const __m256 m01 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_and_si256(r1, low), below));
    const __m256 m11 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_srli_epi32(r1, 16), below));
    const __m256 wx = _mm256_load_ps(c.wx), wy = _mm256_load_ps(c.wy);
    const __m256 nx = _mm256_sub_ps(one, wx), ny = _mm256_sub_ps(one, wy);
    __m256 vis = _mm256_and_ps(m00, _mm256_mul_ps(nx, ny));
    vis = _mm256_add_ps(vis, _mm256_and_ps(m10, _mm256_mul_ps(wx, ny)));
    vis = _mm256_add_ps(vis, _mm256_and_ps(m01, _mm256_mul_ps(nx, wy)));
    vis = _mm256_add_ps(vis, _mm256_and_ps(m11, _mm256_mul_ps(wx, wy)));
    vis = select8(_mm256_load_ps(c.tested), vis, one);
    if (c.odd) {
      alignas(32) float fvis[8];
      _mm256_store_ps(fvis, vis);
      for (int k = 0; k < 8; ++k)
        if ((c.odd >> k) & 1) fvis[k] = c.odd_vis[k];
      vis = _mm256_load_ps(fvis);
    }
    full = _mm256_mul_ps(w, vis);
  }
  const float sum_full = sum8(full);
  const bool fallback = !(sum_full > 0);
  const float sum = fallback ? sum8(w) : sum_full;
  if (sum > 0)
    _mm256_store_ps(c.weight, _mm256_div_ps(fallback ? w : full, _mm256_set1_ps(sum)));
  else  // the point sits exactly on a zero-weight corner pattern: equal weights
    _mm256_store_ps(c.weight, _mm256_mul_ps(_mm256_load_ps(c.valid), _mm256_set1_ps(1.0f / c.valid_count)));
  return fallback ? SampleStatus::visibility_fallback : SampleStatus::ok;
}

// For pass 5: the basis times the band kernel (sh_basis(), kShBandKernel) for the unit normal,
// y0 .. y7 in one vector: (1, y, z, x, x, y, z, x) * (1, 1, 1, 1, y, z, z, z), scaled, with
// 3 z^2 - 1 in lane 6 from its scale and offset.
PROBEFORGE_AVX2 void basis_for(const std::array<float, 3>& normal, Basis& out) {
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
  _mm256_store_ps(out.y, y);
  const float nx = _mm_cvtss_f32(n), ny = _mm_cvtss_f32(_mm_shuffle_ps(n, n, 1));
  out.y8 = 0.546274215f * kShBandKernel[2] * (nx * nx - ny * ny);
}

// The lanes of channel c in the four blend vectors: lane j of vector v is float 8 v + j of
// the SH, channel (8 v + j) % 3, except vector 3, which holds floats 19 .. 26 and counts
// only its lanes 5 .. 7 (floats 24 .. 26).
alignas(32) constexpr std::int32_t kChannelLanes[3][4][8] = {
    {{-1, 0, 0, -1, 0, 0, -1, 0}, {0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, -1, 0, 0, -1, 0, 0}, {0, 0, 0, 0, 0, -1, 0, 0}},
    {{0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, -1, 0, 0, -1, 0, 0}, {-1, 0, 0, -1, 0, 0, -1, 0}, {0, 0, 0, 0, 0, 0, -1, 0}},
    {{0, 0, -1, 0, 0, -1, 0, 0}, {-1, 0, 0, -1, 0, 0, -1, 0}, {0, -1, 0, 0, -1, 0, 0, -1}, {0, 0, 0, 0, 0, 0, 0, -1}}};

// Pass 5: blend the corners' SH, 27 floats each: floats 0 .. 23 in three vectors, then
// 19 .. 26 (so the read stays inside the probe) with the basis zero on the five it
// repeats; evaluate once for the normal, clamped at zero unless band 4 is still to come
// (add_band4() adds it, then clamps). A pruned corner adds its weight, zero, times a
// valid probe's SH: cheaper than a branch.
template <bool Clamp>
PROBEFORGE_AVX2 std::array<float, 3> blend(const fmt::ProbeSh* sh, const Corners& c, const Basis& basis) {
  __m256 acc0 = _mm256_setzero_ps(), acc1 = acc0, acc2 = acc0, acc3 = acc0;
  for (int k = 0; k < 8; ++k) {
    const __m256 wk = _mm256_broadcast_ss(&c.weight[k]);
    const float* s = reinterpret_cast<const float*>(sh) + c.sh_float[k];  // the SH are arrays of floats
    acc0 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(s), acc0);
    acc1 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(s + 8), acc1);
    acc2 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(s + 16), acc2);
    acc3 = _mm256_fmadd_ps(wk, _mm256_loadu_ps(s + 19), acc3);
  }
  // Float f of the blend is coefficient f / 3, channel f % 3.
  const __m256 y = _mm256_load_ps(basis.y);
  const __m256 p0 = _mm256_mul_ps(acc0, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2)));
  const __m256 p1 = _mm256_mul_ps(acc1, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5)));
  const __m256 p2 = _mm256_mul_ps(acc2, _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7)));
  const __m256 p3 = _mm256_mul_ps(acc3, _mm256_blend_ps(_mm256_setzero_ps(), _mm256_set1_ps(basis.y8), 0xE0));
  __m256 ch[3];
  for (int k = 0; k < 3; ++k) {
    const float* m = reinterpret_cast<const float*>(kChannelLanes[k][0]);
    ch[k] = _mm256_add_ps(_mm256_add_ps(_mm256_and_ps(p0, _mm256_load_ps(m)), _mm256_and_ps(p1, _mm256_load_ps(m + 8))),
                          _mm256_add_ps(_mm256_and_ps(p2, _mm256_load_ps(m + 16)), _mm256_and_ps(p3, _mm256_load_ps(m + 24))));
  }
  const __m256 rg = _mm256_hadd_ps(ch[0], ch[1]);  // r01 r23 g01 g23 | r45 r67 g45 g67
  const __m256 bb = _mm256_hadd_ps(ch[2], ch[2]);
  const __m256 sums = _mm256_hadd_ps(rg, bb);  // r0123 g0123 b0123 b0123 | r4567 g4567 ...
  __m128 e = _mm_add_ps(_mm256_castps256_ps128(sums), _mm256_extractf128_ps(sums, 1));
  if (Clamp) e = _mm_max_ps(e, _mm_setzero_ps());
  alignas(16) float rgb[4];
  _mm_store_ps(rgb, e);
  return {rgb[0], rgb[1], rgb[2]};
}

// ---- AVX-512: where a pass works lane by lane, two points in one vector, point a in lanes
// 0 .. 7 and point b in lanes 8 .. 15, with the AVX2 pass's operations on each lane. The
// passes restate the AVX2 ones at the other width rather than share a template: a
// function's target attribute decides which instructions it may hold, so one template body
// cannot be both the AVX2 path (which must run where AVX-512 is absent) and this one. The
// tests hold each to the portable path.

// locate_fast() in three steps with the same double operations and less scalar glue (the
// LUT range checks as one unsigned compare, the cell's corner widened in registers, masked
// loads and stores): find the LUT entry, read it, finish. The batch runs each step over the
// block, so that the LUT reads (a chunk's LUT is a megabyte at 1 m cells: mostly cache
// misses) are a loop of independent loads rather than one link each of 32 long chains
// (measured 5 - 6% of the batch with PCF).
struct LutEntry {
  const LoadedChunk* chunk = nullptr;  // null: not in the memo's chunks, or outside the LUT
  std::size_t index = 0;               // into the chunk's cell LUT
  __m256d local;                       // the point in chunk-local metres (x, y, z, 0)
};

PROBEFORGE_AVX512 void find_lut_entry(const std::array<double, 3>& p, const ChunkMemo& memo, LutEntry& e) {
  e.chunk = nullptr;
  const __m256d pos = _mm256_maskz_loadu_pd(0x7, p.data());
  const __m256d magnitude = _mm256_andnot_pd(_mm256_set1_pd(-0.0), pos);
  if (_mm256_cmp_pd_mask(magnitude, _mm256_set1_pd(64.0 * 2147483647.0), _CMP_LE_OQ) != 0xF)
    return;  // far out, or NaN: locate_cell() says no
  const __m256d chunk_f = _mm256_floor_pd(_mm256_mul_pd(pos, _mm256_set1_pd(1.0 / 64.0)));  // exact scaling
  const __m128i key = _mm256_cvttpd_epi32(chunk_f);
  const int slot = _mm_movemask_ps(_mm_castsi128_ps(_mm_slli_epi32(key, 31))) & 7;  // the coordinates' parities
  const ChunkMemo::Entry& entry = memo.entries[std::size_t(slot)];
  if (!entry.chunk) return;
  const __m128i stored = _mm_loadu_si128(reinterpret_cast<const __m128i*>(entry.key.data()));
  if ((_mm_cmpeq_epi32_mask(stored, key) & 7) != 7) return;
  const fmt::ChunkView& view = entry.chunk->view;
  const __m256d local = _mm256_sub_pd(pos, _mm256_mul_pd(chunk_f, _mm256_set1_pd(64.0)));  // exact: in [0, 64)
  const int lut_depth = int(view.info.cell_lut_depth);
  const __m128i lut = _mm256_cvttpd_epi32(
      _mm256_floor_pd(_mm256_mul_pd(local, _mm256_set1_pd(exact_power_of_two(lut_depth - 6)))));
  const int side = 1 << lut_depth;
  if ((_mm_cmplt_epu32_mask(lut, _mm_set1_epi32(side)) & 7) != 7) return;
  e.index = (std::size_t(_mm_extract_epi32(lut, 2)) * std::size_t(side) + std::size_t(_mm_extract_epi32(lut, 1))) *
                std::size_t(side) +
            std::size_t(_mm_cvtsi128_si32(lut));
  e.chunk = entry.chunk;
  e.local = local;
}

// The point in the cell the LUT named; false where it names none.
PROBEFORGE_AVX512 bool finish_located(const LutEntry& e, std::uint32_t cell_index, const std::array<float, 3>& normal,
                                      const ProbeWeightSettings& settings, Located& l) {
  if (cell_index == fmt::kInvalidIndex) return false;
  const fmt::ChunkView& view = e.chunk->view;
  const fmt::Cell& cell = view.cells[cell_index];
  // lattice_min[0 .. 2] widened to doubles (lane 3 holds level and flags; never stored).
  const __m256d lattice =
      _mm256_cvtepi32_pd(_mm_cvtepu16_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(&cell))));
  const __m256d corner = _mm256_mul_pd(_mm256_set1_pd(exact_power_of_two(6 - int(view.info.lattice_depth))), lattice);
  const __m256d t =
      _mm256_mul_pd(_mm256_sub_pd(e.local, corner), _mm256_set1_pd(exact_power_of_two(int(cell.level) - 6)));
  const __m128 t_f = _mm256_cvtpd_ps(_mm256_min_pd(_mm256_max_pd(t, _mm256_setzero_pd()), _mm256_set1_pd(1.0)));
  const __m128 n = _mm_maskz_loadu_ps(0x7, normal.data());
  const bool has_normal = _mm_cmp_ps_mask(n, _mm_setzero_ps(), _CMP_NEQ_UQ) != 0;  // as normal[a] != 0
  const __m256d bias =
      has_normal ? _mm256_cvtps_pd(_mm_mul_ps(n, _mm_set1_ps(settings.normal_bias_m))) : _mm256_setzero_pd();
  const __m128 rel = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_add_pd(e.local, bias), corner));
  l.chunk = e.chunk;
  l.cell = cell_index;
  _mm_mask_storeu_ps(l.t, 0x7, t_f);
  _mm_mask_storeu_ps(l.rel, 0x7, rel);
  l.edge = float(exact_power_of_two(6 - int(cell.level)));
  return true;
}

PROBEFORGE_AVX512 inline __m512 join(__m256 a, __m256 b) { return _mm512_insertf32x8(_mm512_castps256_ps512(a), b, 1); }
PROBEFORGE_AVX512 inline __m512 load_pair(const float* a, const float* b) {
  return join(_mm256_load_ps(a), _mm256_load_ps(b));
}
PROBEFORGE_AVX512 inline __m512i load_pair_bits(const void* a, const void* b) {
  return _mm512_inserti64x4(_mm512_castsi256_si512(_mm256_load_si256(reinterpret_cast<const __m256i*>(a))),
                            _mm256_load_si256(reinterpret_cast<const __m256i*>(b)), 1);
}
PROBEFORGE_AVX512 inline void store_pair(float* a, float* b, __m512 v) {
  _mm256_store_ps(a, _mm512_castps512_ps256(v));
  _mm256_store_ps(b, _mm512_extractf32x8_ps(v, 1));
}
PROBEFORGE_AVX512 inline void store_pair_bits(void* a, void* b, __m512i v) {
  _mm256_store_si256(reinterpret_cast<__m256i*>(a), _mm512_castsi512_si256(v));
  _mm256_store_si256(reinterpret_cast<__m256i*>(b), _mm512_extracti64x4_epi64(v, 1));
}
// Float i of each point's half of v (point a's floats in lanes 0 .. 7, b's in 8 .. 15) in
// all of that half's lanes.
PROBEFORGE_AVX512 inline __m512 spread(__m512 v, int i) {
  return _mm512_permutexvar_ps(
      _mm512_add_epi32(_mm512_set1_epi32(i), _mm512_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0, 8, 8, 8, 8, 8, 8, 8, 8)), v);
}
// In every lane, the sum of its half's eight lanes, added in sum8()'s order.
PROBEFORGE_AVX512 inline __m512 half_sums(__m512 v) {
  const __m512 s4 = _mm512_add_ps(v, _mm512_shuffle_f32x4(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
  const __m512 s2 = _mm512_add_ps(s4, _mm512_permute_ps(s4, _MM_SHUFFLE(1, 0, 3, 2)));
  return _mm512_add_ps(s2, _mm512_permute_ps(s2, _MM_SHUFFLE(2, 3, 0, 1)));
}

// weigh() and prepare_depth_test() for two points.
PROBEFORGE_AVX512 void weigh_pair(const Located& la, const Located& lb, const std::array<float, 3>& na,
                                  const std::array<float, 3>& nb, const ProbeWeightSettings& settings, Corners& ca,
                                  Corners& cb) {
  const __m512 one = _mm512_set1_ps(1.0f), zero = _mm512_setzero_ps();
  // t[0 .. 2], rel[0 .. 2] and edge: seven consecutive floats of each Located.
  const __m512 loc = join(_mm256_maskz_loadu_ps(0x7F, la.t), _mm256_maskz_loadu_ps(0x7F, lb.t));
  const __m512 edge = spread(loc, 6);
  const __m512 t0 = spread(loc, 0), t1 = spread(loc, 1), t2 = spread(loc, 2);
  const __m512 tx = _mm512_mask_blend_ps(0xAAAA, _mm512_sub_ps(one, t0), t0);
  const __m512 ty = _mm512_mask_blend_ps(0xCCCC, _mm512_sub_ps(one, t1), t1);
  const __m512 tz = _mm512_mask_blend_ps(0xF0F0, _mm512_sub_ps(one, t2), t2);
  const __m512 dx =
      _mm512_sub_ps(spread(loc, 3), _mm512_add_ps(_mm512_maskz_mov_ps(0xAAAA, edge), load_pair(ca.ox, cb.ox)));
  const __m512 dy =
      _mm512_sub_ps(spread(loc, 4), _mm512_add_ps(_mm512_maskz_mov_ps(0xCCCC, edge), load_pair(ca.oy, cb.oy)));
  const __m512 dz =
      _mm512_sub_ps(spread(loc, 5), _mm512_add_ps(_mm512_maskz_mov_ps(0xF0F0, edge), load_pair(ca.oz, cb.oz)));
  __m512 w = _mm512_mul_ps(_mm512_mul_ps(_mm512_mul_ps(tx, ty), tz), load_pair(ca.valid, cb.valid));
  const __m512 dist =
      _mm512_sqrt_ps(_mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz)));
  const bool has_a = na[0] != 0 || na[1] != 0 || na[2] != 0;
  const bool has_b = nb[0] != 0 || nb[1] != 0 || nb[2] != 0;
  const __mmask16 with_normal = __mmask16((has_a ? 0x00FF : 0) | (has_b ? 0xFF00 : 0));
  if (settings.direction_weight && with_normal) {
    const __m512 n = join(_mm256_maskz_loadu_ps(0x7, na.data()), _mm256_maskz_loadu_ps(0x7, nb.data()));
    const __m512 unit = join(_mm256_set1_ps(direction_weight_scale(na)), _mm256_set1_ps(direction_weight_scale(nb)));
    const __mmask16 far = _mm512_cmp_ps_mask(dist, _mm512_set1_ps(1e-6f), _CMP_GT_OQ);
    const __m512 dot = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, spread(n, 0)), _mm512_mul_ps(dy, spread(n, 1))),
                                     _mm512_mul_ps(dz, spread(n, 2)));
    const __m512 cosine = _mm512_div_ps(_mm512_mul_ps(_mm512_xor_ps(dot, _mm512_set1_ps(-0.0f)), unit),
                                        _mm512_mask_blend_ps(far, one, dist));
    const __m512 h = _mm512_mul_ps(_mm512_add_ps(cosine, one), _mm512_set1_ps(0.5f));
    // The AVX2 pass multiplies the other lanes by one: the same bits as leaving them.
    w = _mm512_mask_mul_ps(w, far & with_normal, w, _mm512_add_ps(h, _mm512_set1_ps(0.5f)));
  }
  store_pair(ca.w, cb.w, w);
  if (!settings.pcf) return;
  // prepare_depth_test(), lane for lane.
  const __m512 sign_bit = _mm512_set1_ps(-0.0f), half = _mm512_set1_ps(0.5f), minus_one = _mm512_set1_ps(-1.0f);
  const __m512 l1 = _mm512_add_ps(_mm512_add_ps(_mm512_andnot_ps(sign_bit, dx), _mm512_andnot_ps(sign_bit, dy)),
                                  _mm512_andnot_ps(sign_bit, dz));
  const __m512 r = _mm512_div_ps(one, _mm512_mask_blend_ps(_mm512_cmp_ps_mask(l1, zero, _CMP_GT_OQ), one, l1));
  __m512 u = _mm512_mul_ps(dx, r), v = _mm512_mul_ps(dz, r);
  const __m512 sign_u = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(u, zero, _CMP_GE_OQ), minus_one, one);
  const __m512 sign_v = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(v, zero, _CMP_GE_OQ), minus_one, one);
  const __m512 fu = _mm512_mul_ps(_mm512_sub_ps(one, _mm512_andnot_ps(sign_bit, v)), sign_u);
  const __m512 fv = _mm512_mul_ps(_mm512_sub_ps(one, _mm512_andnot_ps(sign_bit, u)), sign_v);
  const __mmask16 lower = _mm512_cmp_ps_mask(dy, zero, _CMP_LT_OQ);
  u = _mm512_mask_blend_ps(lower, u, fu);
  v = _mm512_mask_blend_ps(lower, v, fv);
  const __m512 side = _mm512_set1_ps(float(fmt::kDepthSide));
  const __m512 fx = _mm512_sub_ps(_mm512_mul_ps(_mm512_add_ps(_mm512_mul_ps(u, half), half), side), half);
  const __m512 fy = _mm512_sub_ps(_mm512_mul_ps(_mm512_add_ps(_mm512_mul_ps(v, half), half), side), half);
  const __m512 last = _mm512_set1_ps(float(fmt::kDepthSide - 1));
  constexpr int kFloor = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
  const __m512 i0 = _mm512_min_ps(last, _mm512_max_ps(_mm512_roundscale_ps(fx, kFloor), minus_one));
  const __m512 j0 = _mm512_min_ps(last, _mm512_max_ps(_mm512_roundscale_ps(fy, kFloor), minus_one));
  store_pair(ca.wx, cb.wx, _mm512_min_ps(_mm512_max_ps(_mm512_sub_ps(fx, i0), zero), one));
  store_pair(ca.wy, cb.wy, _mm512_min_ps(_mm512_max_ps(_mm512_sub_ps(fy, j0), zero), one));
  const __m512 texel = _mm512_add_ps(
      _mm512_mul_ps(_mm512_add_ps(j0, one), _mm512_set1_ps(float(fmt::kDepthStoredSide))), _mm512_add_ps(i0, one));
  const __m512i map_start =
      _mm512_mullo_epi32(load_pair_bits(ca.probe, cb.probe), _mm512_set1_epi32(int(sizeof(fmt::ProbeDepth) / 2)));
  store_pair_bits(ca.texel, cb.texel, _mm512_add_epi32(map_start, _mm512_cvttps_epi32(texel)));
  const __m512 d = _mm512_sub_ps(dist, _mm512_set1_ps(settings.depth_bias_m));
  const __m512i bits = _mm512_castps_si512(d);
  const __mmask16 normal_range = _mm512_cmpge_epi32_mask(bits, _mm512_set1_epi32(0x38800000)) &
                                 _mm512_cmplt_epi32_mask(bits, _mm512_set1_epi32(0x477FE001));
  const __m512i at_least = _mm512_srli_epi32(_mm512_add_epi32(bits, _mm512_set1_epi32(0x1FFF - 0x38000000)), 13);
  store_pair_bits(ca.below, cb.below, _mm512_sub_epi32(at_least, _mm512_set1_epi32(1)));
  const __mmask16 tested =
      _mm512_cmp_ps_mask(dist, _mm512_set1_ps(1e-6f), _CMP_GT_OQ) & _mm512_cmp_ps_mask(d, zero, _CMP_GT_OQ);
  store_pair_bits(ca.tested, cb.tested, _mm512_movm_epi32(tested));
  const unsigned odd = unsigned(tested & ~normal_range);
  ca.odd = int(odd & 0xFF);
  cb.odd = int(odd >> 8);
  if (odd) {
    alignas(64) float fdx[16], fdy[16], fdz[16], fdist[16];
    _mm512_store_ps(fdx, dx);
    _mm512_store_ps(fdy, dy);
    _mm512_store_ps(fdz, dz);
    _mm512_store_ps(fdist, dist);
    for (int k = 0; k < 16; ++k)
      if ((odd >> k) & 1) {
        Corners& c = k < 8 ? ca : cb;
        const fmt::ProbeDepth& map = (k < 8 ? la : lb).chunk->view.depths[c.probe[k & 7]];
        c.odd_vis[k & 7] = pcf_visibility(map, {fdx[k], fdy[k], fdz[k]}, fdist[k], settings.depth_bias_m);
      }
  }
}

// depth_test() for two points; a point that takes a fallback goes through depth_test().
PROBEFORGE_AVX512 void depth_test_pair(const fmt::ProbeDepth* depths_a, const fmt::ProbeDepth* depths_b, bool pcf,
                                       Corners& ca, Corners& cb, SampleStatus& status_a, SampleStatus& status_b) {
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 w = load_pair(ca.w, cb.w);
  __m512 full = w;
  if (pcf) {
    const std::uint16_t* halves_a = reinterpret_cast<const std::uint16_t*>(depths_a);  // arrays of halves
    const std::uint16_t* halves_b = reinterpret_cast<const std::uint16_t*>(depths_b);
    std::uint32_t row0[16], row1[16];
    for (int k = 0; k < 8; ++k) {
      std::memcpy(&row0[k], halves_a + ca.texel[k], 4);
      std::memcpy(&row1[k], halves_a + ca.texel[k] + fmt::kDepthStoredSide, 4);
      std::memcpy(&row0[k + 8], halves_b + cb.texel[k], 4);
      std::memcpy(&row1[k + 8], halves_b + cb.texel[k] + fmt::kDepthStoredSide, 4);
    }
    // Built from registers, as in depth_test() (measured faster here than gathers).
    const __m512i r0 = _mm512_setr_epi32(int(row0[0]), int(row0[1]), int(row0[2]), int(row0[3]), int(row0[4]),
                                         int(row0[5]), int(row0[6]), int(row0[7]), int(row0[8]), int(row0[9]),
                                         int(row0[10]), int(row0[11]), int(row0[12]), int(row0[13]), int(row0[14]),
                                         int(row0[15]));
    const __m512i r1 = _mm512_setr_epi32(int(row1[0]), int(row1[1]), int(row1[2]), int(row1[3]), int(row1[4]),
                                         int(row1[5]), int(row1[6]), int(row1[7]), int(row1[8]), int(row1[9]),
                                         int(row1[10]), int(row1[11]), int(row1[12]), int(row1[13]), int(row1[14]),
                                         int(row1[15]));
    const __m512i below = load_pair_bits(ca.below, cb.below);
    const __m512i low = _mm512_set1_epi32(0xFFFF);
    const __mmask16 m00 = _mm512_cmpgt_epi32_mask(_mm512_and_si512(r0, low), below);
    const __mmask16 m10 = _mm512_cmpgt_epi32_mask(_mm512_srli_epi32(r0, 16), below);
    const __mmask16 m01 = _mm512_cmpgt_epi32_mask(_mm512_and_si512(r1, low), below);
    const __mmask16 m11 = _mm512_cmpgt_epi32_mask(_mm512_srli_epi32(r1, 16), below);
    const __m512 wx = load_pair(ca.wx, cb.wx), wy = load_pair(ca.wy, cb.wy);
    const __m512 nx = _mm512_sub_ps(one, wx), ny = _mm512_sub_ps(one, wy);
    // Skipping an occluded tap's add leaves what the AVX2 pass's add of +0 gives (the
    // weights are not negative).
    __m512 vis = _mm512_maskz_mov_ps(m00, _mm512_mul_ps(nx, ny));
    vis = _mm512_mask_add_ps(vis, m10, vis, _mm512_mul_ps(wx, ny));
    vis = _mm512_mask_add_ps(vis, m01, vis, _mm512_mul_ps(nx, wy));
    vis = _mm512_mask_add_ps(vis, m11, vis, _mm512_mul_ps(wx, wy));
    vis = _mm512_mask_blend_ps(_mm512_movepi32_mask(load_pair_bits(ca.tested, cb.tested)), one, vis);
    if (const unsigned odd = unsigned(ca.odd) | (unsigned(cb.odd) << 8))
      vis = _mm512_mask_blend_ps(__mmask16(odd), vis, load_pair(ca.odd_vis, cb.odd_vis));
    full = _mm512_mul_ps(w, vis);
  }
  const __m512 sums = half_sums(full);
  if (_mm512_cmp_ps_mask(sums, _mm512_setzero_ps(), _CMP_GT_OQ) == 0xFFFF) {
    store_pair(ca.weight, cb.weight, _mm512_div_ps(full, sums));
    status_a = status_b = SampleStatus::ok;
    return;
  }
  status_a = depth_test(depths_a, pcf, ca);
  status_b = depth_test(depths_b, pcf, cb);
}

// blend() with a corner's 27 floats in two vectors (the second load masked to floats
// 16 .. 26, so nothing past the probe is read). The products with the basis are summed per
// channel by shifting the 27-float row along itself: S1[f] = P[f] + P[f + 3], S2[f] = S1[f]
// + S1[f + 6], then S2[f] + S2[f + 12] + P[f + 24] for f = 0, 1, 2 (coefficients 0 .. 7
// pairwise, then 8).
template <bool Clamp>
PROBEFORGE_AVX512 std::array<float, 3> blend_avx512(const fmt::ProbeSh* sh, const Corners& c, const Basis& basis) {
  __m512 lo = _mm512_setzero_ps(), hi = lo;
  for (int k = 0; k < 8; ++k) {
    const __m512 wk = _mm512_set1_ps(c.weight[k]);
    const float* s = reinterpret_cast<const float*>(sh) + c.sh_float[k];  // the SH are arrays of floats
    lo = _mm512_fmadd_ps(wk, _mm512_loadu_ps(s), lo);
    hi = _mm512_fmadd_ps(wk, _mm512_maskz_loadu_ps(0x07FF, s + 16), hi);
  }
  // y0 .. y7, y8, then zeros; float f of the SH takes coefficient f / 3's.
  const __m512 y = _mm512_insertf32x8(_mm512_castps256_ps512(_mm256_load_ps(basis.y)),
                                      _mm256_zextps128_ps256(_mm_set_ss(basis.y8)), 1);
  const __m512 p_lo =
      _mm512_mul_ps(lo, _mm512_permutexvar_ps(_mm512_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5), y));
  const __m512 p_hi =
      _mm512_mul_ps(hi, _mm512_permutexvar_ps(_mm512_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7, 8, 8, 8, 9, 9, 9, 9, 9), y));
  const __m512i bits_lo = _mm512_castps_si512(p_lo), bits_hi = _mm512_castps_si512(p_hi);
  const __m512 s1_lo = _mm512_add_ps(p_lo, _mm512_castsi512_ps(_mm512_alignr_epi32(bits_hi, bits_lo, 3)));
  // Lanes 0 .. 4 of s1_hi (floats 16 .. 20) are the ones S2 reads.
  const __m512 s1_hi = _mm512_add_ps(p_hi, _mm512_castsi512_ps(_mm512_alignr_epi32(bits_hi, bits_hi, 3)));
  const __m512 s2 = _mm512_add_ps(
      s1_lo, _mm512_castsi512_ps(_mm512_alignr_epi32(_mm512_castps_si512(s1_hi), _mm512_castps_si512(s1_lo), 6)));
  const __m128 s3 = _mm_add_ps(_mm512_castps512_ps128(s2), _mm512_extractf32x4_ps(s2, 3));
  __m128 e = _mm_add_ps(s3, _mm512_extractf32x4_ps(p_hi, 2));
  if (Clamp) e = _mm_max_ps(e, _mm_setzero_ps());
  alignas(16) float rgb[4];
  _mm_store_ps(rgb, e);
  return {rgb[0], rgb[1], rgb[2]};
}

// The band 4 rows a point's blend adds (settings sh_band4, a chunk that has them), or none.
std::span<const fmt::ProbeShBand4> band4_rows(const WorldSnapshot& world, const LoadedChunk& chunk,
                                              const ProbeWeightSettings& settings) {
  if (!settings.sh_band4) return {};
  const std::span<const fmt::ProbeShBand4> rows = world.chunk_band4(&chunk);
  return rows.size() == chunk.view.probes.size() ? rows : std::span<const fmt::ProbeShBand4>{};
}

// After pass 5, where there are band 4 rows: band 4 as sh_irradiance_band4() adds it (9 + 3
// floats from each of 8 corners) to the unclamped L2 irradiance, then the clamp at zero.
PROBEFORGE_AVX2 std::array<float, 3> add_band4(std::span<const fmt::ProbeShBand4> rows, const fmt::ProbeSh* sh,
                                               const Corners& c, const std::array<float, 3>& normal,
                                               std::array<float, 3> rgb) {
  // Coefficients 0 .. 7 in a vector, 8 and the constant band's RGB beside it.
  __m256 acc = _mm256_setzero_ps();
  float band4[kShBand4Coefficients], l0[3] = {0, 0, 0}, last = 0;
  for (int k = 0; k < 8; ++k) {
    const float w = c.weight[k];
    const float* b = rows[c.probe[k]].luminance_coeff;
    acc = _mm256_fmadd_ps(_mm256_set1_ps(w), _mm256_loadu_ps(b), acc);
    last += w * b[8];
    const float* s0 = sh[c.probe[k]].coeff;
    l0[0] += w * s0[0];
    l0[1] += w * s0[1];
    l0[2] += w * s0[2];
  }
  _mm256_storeu_ps(band4, acc);
  band4[8] = last;
  // One division for the normal and one for the colour (the portable path divides per
  // component: the same to float rounding).
  const float len2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
  const float inv = len2 > 0 ? 1.0f / std::sqrt(len2) : 0.0f;
  const std::array<float, 3> n = len2 > 0 ? std::array<float, 3>{normal[0] * inv, normal[1] * inv, normal[2] * inv}
                                          : std::array<float, 3>{0, 1, 0};
  float y[kShBand4Coefficients];
  sh_band4_basis(n, y);
  const __m256 dot = _mm256_mul_ps(_mm256_loadu_ps(band4), _mm256_loadu_ps(y));
  const float extra = kShBand4Kernel * (sum8(dot) + band4[8] * y[8]);
  const float lum0 = 0.2126f * l0[0] + 0.7152f * l0[1] + 0.0722f * l0[2];
  if (lum0 > 0) {
    const float per_luminance = extra / lum0;
    for (int ch = 0; ch < 3; ++ch) rgb[std::size_t(ch)] += l0[ch] * per_luminance;
  }
  for (float& v : rgb) v = std::fmax(v, 0.0f);
  return rgb;
}

}  // namespace

bool sampler_avx2_available() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

bool sampler_avx512_available() {
  return sampler_avx2_available() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw");
}

PROBEFORGE_AVX2 void sample_irradiance_avx2(const WorldSnapshot& world, const std::array<double, 3>* positions,
                                            const std::array<float, 3>* normals, std::size_t count,
                                            IrradianceSample* out, const ProbeWeightSettings& settings) {
  ChunkMemo memo;
  Located located[kBlock];
  Corners corners[kBlock];
  for (std::size_t begin = 0; begin < count; begin += kBlock) {
    const std::size_t n = count - begin < kBlock ? count - begin : kBlock;
    const std::array<double, 3>* p = positions + begin;
    const std::array<float, 3>* nrm = normals + begin;
    IrradianceSample* o = out + begin;
    for (std::size_t i = 0; i < n; ++i) {
      if (locate_fast(p[i], nrm[i], settings, memo, located[i])) continue;
      CellLocation loc;
      if (locate_cell(world, p[i], loc, memo))
        to_located(loc, nrm[i], settings, located[i]);
      else
        located[i].chunk = nullptr;
    }
    bool huge = false;
    for (std::size_t i = 0; i < n; ++i) {
      o[i].rgb = {0, 0, 0};
      o[i].status = located[i].chunk && gather_corners(located[i], corners[i]) ? SampleStatus::ok : SampleStatus::outside;
      huge = huge || (located[i].chunk && located[i].chunk->view.probes.size() > kMaxProbes);
    }
    for (std::size_t i = 0; i < n; ++i)
      if (o[i].status != SampleStatus::outside) gather_offsets(located[i], corners[i]);
    if (huge) {
      for (std::size_t i = 0; i < n; ++i) o[i] = sample_irradiance_portable(world, p[i], nrm[i], settings);
      continue;
    }
    for (std::size_t i = 0; i < n; ++i)
      if (o[i].status != SampleStatus::outside) weigh(located[i], nrm[i], settings, corners[i]);
    for (std::size_t i = 0; i < n; ++i)
      if (o[i].status != SampleStatus::outside)
        o[i].status = depth_test(located[i].chunk->view.depths.data(), settings.pcf, corners[i]);
    for (std::size_t i = 0; i < n; ++i) {
      if (o[i].status == SampleStatus::outside) continue;
      const std::span<const fmt::ProbeSh> sh = world.chunk_sh(located[i].chunk);
      if (sh.size() != located[i].chunk->view.probes.size()) continue;  // a chunk without PROBE_SH: unlit
      Basis basis;
      basis_for(nrm[i], basis);
      const std::span<const fmt::ProbeShBand4> rows = band4_rows(world, *located[i].chunk, settings);
      o[i].rgb = rows.empty()
                     ? blend<true>(sh.data(), corners[i], basis)
                     : add_band4(rows, sh.data(), corners[i], nrm[i], blend<false>(sh.data(), corners[i], basis));
    }
  }
}

// The AVX2 batch's passes, with the locate pass in its three steps (find_lut_entry()) and
// the weighing and the depth test run on pairs of the block's points that have a cell (the
// odd one out is paired with itself: the same writes twice).
PROBEFORGE_AVX512 void sample_irradiance_avx512(const WorldSnapshot& world, const std::array<double, 3>* positions,
                                                const std::array<float, 3>* normals, std::size_t count,
                                                IrradianceSample* out, const ProbeWeightSettings& settings) {
  ChunkMemo memo;
  Located located[kBlock];
  Corners corners[kBlock];
  std::uint32_t inside[kBlock + 1];
  for (std::size_t begin = 0; begin < count; begin += kBlock) {
    const std::size_t n = count - begin < kBlock ? count - begin : kBlock;
    const std::array<double, 3>* p = positions + begin;
    const std::array<float, 3>* nrm = normals + begin;
    IrradianceSample* o = out + begin;
    // Pass 1 in its three steps; a point the fast steps cannot place goes through
    // locate_cell() at once, so that the memo has its chunk for the points after it.
    LutEntry entries[kBlock];
    std::uint32_t named[kBlock];
    const auto locate_slowly = [&](std::size_t i) {
      CellLocation loc;
      if (locate_cell(world, p[i], loc, memo))
        to_located(loc, nrm[i], settings, located[i]);
      else
        located[i].chunk = nullptr;
    };
    for (std::size_t i = 0; i < n; ++i) {
      find_lut_entry(p[i], memo, entries[i]);
      if (!entries[i].chunk) locate_slowly(i);
    }
    for (std::size_t i = 0; i < n; ++i)
      named[i] = entries[i].chunk ? entries[i].chunk->view.cell_lut[entries[i].index] : fmt::kInvalidIndex;
    for (std::size_t i = 0; i < n; ++i)
      if (entries[i].chunk && !finish_located(entries[i], named[i], nrm[i], settings, located[i])) locate_slowly(i);
    bool huge = false;
    std::size_t m = 0;
    for (std::size_t i = 0; i < n; ++i) {
      o[i].rgb = {0, 0, 0};
      o[i].status =
          located[i].chunk && gather_corners(located[i], corners[i]) ? SampleStatus::ok : SampleStatus::outside;
      huge = huge || (located[i].chunk && located[i].chunk->view.probes.size() > kMaxProbes);
      inside[m] = std::uint32_t(i);
      m += o[i].status != SampleStatus::outside;
    }
    if (huge) {
      for (std::size_t i = 0; i < n; ++i) o[i] = sample_irradiance_portable(world, p[i], nrm[i], settings);
      continue;
    }
    for (std::size_t j = 0; j < m; ++j) gather_offsets(located[inside[j]], corners[inside[j]]);
    if (m & 1) inside[m] = inside[m - 1];
    for (std::size_t j = 0; j < m; j += 2) {
      const std::size_t a = inside[j], b = inside[j + 1];
      weigh_pair(located[a], located[b], nrm[a], nrm[b], settings, corners[a], corners[b]);
    }
    for (std::size_t j = 0; j < m; j += 2) {
      const std::size_t a = inside[j], b = inside[j + 1];
      depth_test_pair(located[a].chunk->view.depths.data(), located[b].chunk->view.depths.data(), settings.pcf,
                      corners[a], corners[b], o[a].status, o[b].status);
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (o[i].status == SampleStatus::outside) continue;
      const std::span<const fmt::ProbeSh> sh = world.chunk_sh(located[i].chunk);
      if (sh.size() != located[i].chunk->view.probes.size()) continue;  // a chunk without PROBE_SH: unlit
      Basis basis;
      basis_for(nrm[i], basis);
      const std::span<const fmt::ProbeShBand4> rows = band4_rows(world, *located[i].chunk, settings);
      o[i].rgb = rows.empty() ? blend_avx512<true>(sh.data(), corners[i], basis)
                              : add_band4(rows, sh.data(), corners[i], nrm[i],
                                          blend_avx512<false>(sh.data(), corners[i], basis));
    }
  }
}

}  // namespace probeforge::runtime

#endif
