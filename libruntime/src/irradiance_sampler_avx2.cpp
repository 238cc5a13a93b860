// The irradiance sampler on x86-64 with AVX2 and FMA: probe_weights() and the SH blend
// fused, the eight corners of a cell in the eight lanes of one vector.
//
// Arithmetic: per corner the same operations as probe_weights() (the library builds with
// -ffp-contract=off, so nothing is fused behind the code's back) up to the normalising sum;
// that sum, the SH blend (explicit fused multiply-adds) and the evaluation run in another
// order, so results agree with sample_irradiance_portable() to float rounding, in every
// status (tested). Single and batch calls both come here, so they agree bit for bit.
//
// Speed: a batch runs in blocks of kBlock points, each block in six short passes (locate,
// corners, weigh, depth test, basis, blend). One point's work is a long chain of dependent
// loads and divisions; a pass's iterations are short and independent, so the processor
// overlaps several points instead of waiting on one (measured: 3.6 M samples/s for the
// point-at-a-time portable loop, 10.7 M fused in three passes, more in six; README).
//
// Functions carry target attributes rather than the file being built with -mavx2: inline
// functions from headers instantiated here must not leak AVX2 code to other callers.
#include "irradiance_sampler_avx2.h"

#if PROBEFORGE_SAMPLER_AVX2

#include <immintrin.h>

#include <cmath>
#include <cstring>

#include "probeforge/formats/octahedral.h"

#define PROBEFORGE_AVX2 __attribute__((target("avx2,fma")))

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

// Pass 2: the corners' probes and their relocation offsets. False for a cell whose eight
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
  return true;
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
    const __m256 cosine = _mm256_div_ps(_mm256_xor_ps(dot, _mm256_set1_ps(-0.0f)), select8(far, dist, one));
    const __m256 h = _mm256_mul_ps(_mm256_add_ps(cosine, one), _mm256_set1_ps(0.5f));
    w = _mm256_mul_ps(w, select8(far, _mm256_add_ps(_mm256_mul_ps(h, h), _mm256_set1_ps(0.2f)), one));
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

// Pass 5: the basis times the band kernel (sh_basis(), kShBandKernel) for the unit normal,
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

// Pass 6: blend the corners' SH, 27 floats each: floats 0 .. 23 in three vectors, then
// 19 .. 26 (so the read stays inside the probe) with the basis zero on the five it
// repeats; evaluate once for the normal. A pruned corner adds its weight, zero, times a
// valid probe's SH: cheaper than a branch.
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
  const __m128 e = _mm_max_ps(_mm_add_ps(_mm256_castps256_ps128(sums), _mm256_extractf128_ps(sums, 1)), _mm_setzero_ps());
  alignas(16) float rgb[4];
  _mm_store_ps(rgb, e);
  return {rgb[0], rgb[1], rgb[2]};
}

}  // namespace

bool sampler_avx2_available() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

PROBEFORGE_AVX2 void sample_irradiance_avx2(const WorldSnapshot& world, const std::array<double, 3>* positions,
                                            const std::array<float, 3>* normals, std::size_t count,
                                            IrradianceSample* out, const ProbeWeightSettings& settings) {
  ChunkMemo memo;
  Located located[kBlock];
  Corners corners[kBlock];
  Basis basis[kBlock];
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
    if (huge) {
      for (std::size_t i = 0; i < n; ++i) o[i] = sample_irradiance_portable(world, p[i], nrm[i], settings);
      continue;
    }
    for (std::size_t i = 0; i < n; ++i)
      if (o[i].status != SampleStatus::outside) weigh(located[i], nrm[i], settings, corners[i]);
    for (std::size_t i = 0; i < n; ++i)
      if (o[i].status != SampleStatus::outside)
        o[i].status = depth_test(located[i].chunk->view.depths.data(), settings.pcf, corners[i]);
    for (std::size_t i = 0; i < n; ++i) basis_for(nrm[i], basis[i]);
    for (std::size_t i = 0; i < n; ++i) {
      if (o[i].status == SampleStatus::outside) continue;
      const std::span<const fmt::ProbeSh> sh = world.chunk_sh(located[i].chunk);
      if (sh.size() != located[i].chunk->view.probes.size()) continue;  // a chunk without PROBE_SH: unlit
      o[i].rgb = blend(sh.data(), corners[i], basis[i]);
    }
  }
}

}  // namespace probeforge::runtime

#endif
