// Undisplaced morph in AVX2 lanes: eight base triangles of one LOD at a time, a triangle a
// lane, so that each vertex slot's rule (tessellation_morph.cpp's walk: edge points,
// vertices sliding toward an edge, interior runs) is one set of vector instructions for
// eight vertices instead of one scalar set each, and the setup a triangle takes (m, each
// edge's rule and direction: about 230 instructions) is worked out for eight at once.
//
// Arithmetic: lane by lane the scalar walk's own integers, and its doubles where it has
// them (m and the edge slide, converted from the same floats, no fused operations: the
// library builds with -ffp-contract=off and these functions enable AVX2 alone), so the
// bytes are the scalar walk's (tests: TessellationMorph.MorphWritesWhatTheRuleGivesForEveryVertex
// compares with the rules vertex at a time in doubles; LanesWriteWhatThePortableWalkWrites
// compares the two paths on hard inputs).
//
// Out: the vertices are made in memory order (row 0, rows 1 .. N - 1, the apex), each slot
// as a vector of eight 64-bit bit patterns in a small ring; each four slots, complete, are
// transposed (4 x 4 blocks of 64 bits) so that a vector holds one lane's four vertices,
// spread to their 48 bytes and stored. Measured against the scalar walk (a driver
// alternating the two 300 times on the bench's terrain, the same bytes): 600K view morph
// 0.455 -> 0.274 ms, 1.3M 0.781 -> 0.479 ms; instructions (callgrind) 7.9M -> 3.4M at 600K.
// Without the prefetch in morph_lane_add 1.19x instead of 1.27x (before the setup was in
// lanes); with the whole triangle's bits held until the end instead of a ring, up to 36 KB
// of stack at LOD 5, about 3% faster: not worth an engine job's stack.
//
// Functions carry target attributes rather than the file being built with -mavx2, as
// irradiance_sampler_x86.cpp's do.
#include "tessellation_morph_x86.h"

#if PROBEFORGE_MORPH_X86

#include <immintrin.h>

// Clang reports that it cannot unroll LOD 5's 31 rows 16 at a time, as GCC does (the build
// the speed is measured with); its code is correct either way.
#if defined(__clang__)
#pragma clang diagnostic ignored "-Wpass-failed"
#endif

#define PROBEFORGE_LANES __attribute__((target("avx2"), always_inline)) inline

namespace probeforge::runtime {
namespace {

constexpr std::uint32_t kScale = formats::kSubdBarycentricScale;
constexpr std::uint32_t kRing = 8;  // slots of vertex bits held before they go out

PROBEFORGE_LANES __m256i lanes_set(std::uint32_t v) {
  return _mm256_set1_epi32(std::int32_t(v));
}
PROBEFORGE_LANES __m256i lanes_load(const std::uint32_t* p) {
  return _mm256_load_si256(reinterpret_cast<const __m256i*>(p));
}

// What depends only on an edge (EdgeMorph and edge_starts_at), a lane each.
struct LaneEdge {
  __m256i forward;      // all ones where the edge starts at its corner k
  __m256i shift;        // L - E
  __m256i grid_shift;   // log2 of 2048 / 2^E
  __m256i slide_steps;  // what an odd k gives up
};

struct LaneSetup {
  __m256i triangle_bits, fixed_m, slide;
  LaneEdge edges[3];
};

PROBEFORGE_LANES __m256d lanes_low_pd(__m256 v) {
  return _mm256_cvtps_pd(_mm256_castps256_ps128(v));
}
PROBEFORGE_LANES __m256d lanes_high_pd(__m256 v) {
  return _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1));
}

// The low 32 bits of four 64-bit masks.
PROBEFORGE_LANES __m128i lanes_mask32(__m256d mask) {
  return _mm256_castsi256_si128(
      _mm256_permutevar8x32_epi32(_mm256_castpd_si256(mask), _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
}

// formats::subd_round for x >= 0: toward zero, then up where the rest is at least a half.
PROBEFORGE_LANES __m128i lanes_round_half_up(__m256d x) {
  const __m128i t = _mm256_cvttpd_epi32(x);
  return _mm_sub_epi32(
      t, lanes_mask32(_mm256_cmp_pd(_mm256_sub_pd(x, _mm256_cvtepi32_pd(t)), _mm256_set1_pd(0.5), _CMP_GE_OQ)));
}

// edge_morph's ceiling of x in (-1/2, 2048): toward zero, then up where that is below x.
PROBEFORGE_LANES __m128i lanes_ceil_small(__m256d x) {
  const __m128i c = _mm256_cvttpd_epi32(x);
  return _mm_sub_epi32(c, lanes_mask32(_mm256_cmp_pd(_mm256_cvtepi32_pd(c), x, _CMP_LT_OQ)));
}

// M = morph_fixed(clamp(lod - f, 0, 1)) for four lanes of f.
PROBEFORGE_LANES __m128i lanes_fixed_m(__m256d lod, __m256d f) {
  const __m256d m = _mm256_min_pd(_mm256_max_pd(_mm256_sub_pd(lod, f), _mm256_setzero_pd()), _mm256_set1_pd(1.0));
  return lanes_round_half_up(_mm256_mul_pd(m, _mm256_set1_pd(65536.0)));
}

// edge_morph's slide_steps, ceil((E - e) 2048 / 2^E - 1/2), for four lanes.
PROBEFORGE_LANES __m128i lanes_slide_steps(__m256d level, __m256d e, __m256d grid_steps) {
  return lanes_ceil_small(_mm256_sub_pd(_mm256_mul_pd(_mm256_sub_pd(level, e), grid_steps), _mm256_set1_pd(0.5)));
}

// morph_triangle's setup for the batch's lanes: m from the largest finite edge LOD, and each
// edge's rule (edge_morph) and direction (edge_starts_at).
PROBEFORGE_LANES LaneSetup lanes_setup(const MorphLaneBatch& b, std::uint32_t lod) {
  LaneSetup out;
  const __m256i exponent = lanes_set(0x7f800000u);
  __m256 largest = _mm256_setzero_ps();
  __m256 edge[3];
  for (int k = 0; k < 3; ++k) {
    const __m256 raw = _mm256_load_ps(b.edge_lods[k]);
    const __m256i not_finite = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_castps_si256(raw), exponent), exponent);
    edge[k] = _mm256_andnot_ps(_mm256_castsi256_ps(not_finite), raw);  // NaN and infinities count as 0
    largest = _mm256_max_ps(largest, edge[k]);
  }
  const __m256d lod_d = _mm256_set1_pd(double(lod));
  out.fixed_m =
      _mm256_set_m128i(lanes_fixed_m(lod_d, lanes_high_pd(largest)), lanes_fixed_m(lod_d, lanes_low_pd(largest)));
  // morph_toward(grid step, M): the step is positive, so no sign to carry.
  const std::uint32_t grid_step = kScale >> lod;
  out.slide =
      _mm256_srli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(out.fixed_m, lanes_set(grid_step)), lanes_set(32768)), 16);
  out.triangle_bits = _mm256_and_si256(lanes_load(b.triangle), lanes_set(formats::kSubdMaxBaseTriangle));
  const __m256i lod_i = lanes_set(lod), sign = lanes_set(0x80000000u);
  const __m256 lod_f = _mm256_set1_ps(float(lod));
  for (int k = 0; k < 3; ++k) {
    // e clamped to [0, lod]; E = ceil(e) by truncation and a compare (edge_morph's
    // min(lod, E) is E: e <= lod, a whole number).
    const __m256 e = _mm256_min_ps(_mm256_max_ps(edge[k], _mm256_setzero_ps()), lod_f);
    const __m256i whole = _mm256_cvttps_epi32(e);
    const __m256i below = _mm256_castps_si256(_mm256_cmp_ps(_mm256_cvtepi32_ps(whole), e, _CMP_LT_OQ));
    const __m256i level = _mm256_sub_epi32(whole, below);
    const __m256i grid_steps = _mm256_srlv_epi32(lanes_set(kScale), level);
    LaneEdge& r = out.edges[k];
    r.shift = _mm256_sub_epi32(lod_i, level);
    r.grid_shift = _mm256_sub_epi32(lanes_set(11), level);
    const __m256 level_f = _mm256_cvtepi32_ps(level), steps_f = _mm256_cvtepi32_ps(grid_steps);
    r.slide_steps =
        _mm256_set_m128i(lanes_slide_steps(lanes_high_pd(level_f), lanes_high_pd(e), lanes_high_pd(steps_f)),
                         lanes_slide_steps(lanes_low_pd(level_f), lanes_low_pd(e), lanes_low_pd(steps_f)));
    // edge_starts_at(corner k, corner k + 1): the first coordinate that differs decides (a
    // NaN one says no), else the index order (unsigned: compared with the sign bit flipped).
    const int k1 = (k + 1) % 3;
    __m256i starts = _mm256_cmpgt_epi32(_mm256_xor_si256(lanes_load(b.corner[k1]), sign),
                                        _mm256_xor_si256(lanes_load(b.corner[k]), sign));
    for (int c = 2; c >= 0; --c) {
      const __m256 pa = _mm256_load_ps(b.position[k][c]), pb = _mm256_load_ps(b.position[k1][c]);
      starts = _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(starts), _mm256_cmp_ps(pa, pb, _CMP_LT_OQ),
                                                    _mm256_cmp_ps(pa, pb, _CMP_NEQ_UQ)));
    }
    r.forward = starts;
  }
  return out;
}

// Edge e's weight at grid step j (corner 1's on edges 0 and 1, corner 0's on edge 2), as the
// scalar walk's corner*_on_edge* give it: EdgeMorph::steps_at from the edge's start.
template <std::uint32_t kN>
PROBEFORGE_LANES __m256i lanes_edge(const LaneEdge& e, bool edge1, std::uint32_t j) {
  const __m256i from_start = _mm256_blendv_epi8(lanes_set(kN - j), lanes_set(j), e.forward);
  const __m256i k = _mm256_srlv_epi32(from_start, e.shift);
  const __m256i odd = _mm256_sub_epi32(_mm256_setzero_si256(), _mm256_and_si256(k, lanes_set(1)));
  const __m256i s = _mm256_sub_epi32(_mm256_sllv_epi32(k, e.grid_shift), _mm256_and_si256(odd, e.slide_steps));
  const __m256i other = _mm256_sub_epi32(lanes_set(kScale), s);
  return edge1 ? _mm256_blendv_epi8(s, other, e.forward) : _mm256_blendv_epi8(other, s, e.forward);
}

// morph_toward: |d| M / 65536 rounded half up, with d's sign (0 stays 0). |d| <= 2048 and
// M <= 65536, so the product fits 32 bits.
PROBEFORGE_LANES __m256i lanes_toward(__m256i d, __m256i fixed_m) {
  const __m256i moved =
      _mm256_srli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(_mm256_abs_epi32(d), fixed_m), lanes_set(32768)), 16);
  return _mm256_sign_epi32(moved, d);
}

// Four vertices (64 bits each) to their 48 bytes: 12 a vertex, the displacement's 4 zero.
PROBEFORGE_LANES void lanes_store4(std::uint8_t* p, __m256i four) {
  const __m256i zero = _mm256_setzero_si256();
  const __m256i first =
      _mm256_blend_epi32(_mm256_permutevar8x32_epi32(four, _mm256_setr_epi32(0, 1, 0, 2, 3, 0, 4, 5)), zero, 0x24);
  const __m256i rest =
      _mm256_blend_epi32(_mm256_permutevar8x32_epi32(four, _mm256_setr_epi32(0, 6, 7, 0, 0, 0, 0, 0)), zero, 0x09);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), first);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(p + 32), _mm256_castsi256_si128(rest));
}

// Ring slots s .. s + 3 out to each lane's vertices s .. s + 3.
PROBEFORGE_LANES void lanes_flush(const MorphLaneBatch& b, const std::uint64_t (*ring)[kMorphLanes], std::uint32_t s) {
  // Lanes by place in a slot (unpack's order, lanes_put): 0, 1, 4, 5 in its first half, 2, 3,
  // 6, 7 in its second.
  static constexpr std::uint32_t kLaneAt[2][4] = {{0, 1, 4, 5}, {2, 3, 6, 7}};
  const auto at = [&](std::uint32_t lane) { return reinterpret_cast<std::uint8_t*>(b.out[lane] + s); };
  for (std::uint32_t half = 0; half < 2; ++half) {
    __m256i r[4];
    for (std::uint32_t k = 0; k < 4; ++k)
      r[k] = _mm256_load_si256(reinterpret_cast<const __m256i*>(&ring[(s + k) % kRing][4 * half]));
    const __m256i t0 = _mm256_unpacklo_epi64(r[0], r[1]), t1 = _mm256_unpackhi_epi64(r[0], r[1]);
    const __m256i t2 = _mm256_unpacklo_epi64(r[2], r[3]), t3 = _mm256_unpackhi_epi64(r[2], r[3]);
    lanes_store4(at(kLaneAt[half][0]), _mm256_permute2x128_si256(t0, t2, 0x20));
    lanes_store4(at(kLaneAt[half][1]), _mm256_permute2x128_si256(t1, t3, 0x20));
    lanes_store4(at(kLaneAt[half][2]), _mm256_permute2x128_si256(t0, t2, 0x31));
    lanes_store4(at(kLaneAt[half][3]), _mm256_permute2x128_si256(t1, t3, 0x31));
  }
}

// Slot `slot`'s bits from its weights q0, q1 (subd_barycentric_bits: the triangle, q0 << 24,
// q1 << 36, in two words a lane) into the ring; out with the three before it when it ends a
// four.
PROBEFORGE_LANES void lanes_put(const MorphLaneBatch& b, std::uint64_t (*ring)[kMorphLanes], __m256i triangle,
                                std::uint32_t slot, __m256i q0, __m256i q1) {
  const __m256i low = _mm256_or_si256(triangle, _mm256_slli_epi32(q0, 24));
  const __m256i high = _mm256_or_si256(_mm256_srli_epi32(q0, 8), _mm256_slli_epi32(q1, 4));
  std::uint64_t* const row = ring[slot % kRing];
  _mm256_store_si256(reinterpret_cast<__m256i*>(row), _mm256_unpacklo_epi32(low, high));
  _mm256_store_si256(reinterpret_cast<__m256i*>(row + 4), _mm256_unpackhi_epi32(low, high));
  if (slot % 4 == 3) lanes_flush(b, ring, slot - 3);
}

// The scalar walk (tessellation_morph.cpp's morph_triangle, undisplaced) for a full batch of
// LOD log2(kN), each slot's weights in lanes, in memory order.
template <std::uint32_t kN>
__attribute__((target("avx2"))) void morph_lanes(const MorphLaneBatch& b) {
  constexpr std::uint32_t g = kScale / kN, kVerts = (kN + 1) * (kN + 2) / 2;
  static_assert(kVerts >= 4);
  const LaneSetup setup = lanes_setup(b, std::uint32_t(__builtin_ctz(kN)));
  const __m256i tri = setup.triangle_bits, fixed_m = setup.fixed_m, slide = setup.slide;
  const LaneEdge* const edges = setup.edges;
  const __m256i near_edge = _mm256_sub_epi32(lanes_set(g), slide);
  const __m256i cap = _mm256_sub_epi32(lanes_set(kScale), near_edge);
  const __m256i zero = _mm256_setzero_si256(), scale = lanes_set(kScale);
  alignas(32) std::uint64_t ring[kRing][kMorphLanes];
  // Row 0: corner 0, edge 0, corner 1.
  lanes_put(b, ring, tri, 0, scale, zero);
#pragma GCC unroll 16
  for (std::uint32_t x = 1; x < kN; ++x) {
    const __m256i q1 = lanes_edge<kN>(edges[0], false, x);
    lanes_put(b, ring, tri, x, _mm256_sub_epi32(scale, q1), q1);
  }
  lanes_put(b, ring, tri, kN, zero, scale);
  std::uint32_t rs = kN + 1;  // row y's first slot
#pragma GCC unroll 16
  for (std::uint32_t y = 1; y < kN; rs += kN + 1 - y, ++y) {
    lanes_put(b, ring, tri, rs, lanes_edge<kN>(edges[2], false, kN - y), zero);
    const bool odd_row = y & 1u;
    if (y == 1) {
      // Toward edge 0: q1 toward the edge point's, q2 the interior slide short of a step.
#pragma GCC unroll 16
      for (std::uint32_t x = 1; x + 1 < kN; ++x) {
        const __m256i target1 = lanes_edge<kN>(edges[0], false, (x & 1u) ? x + 1 : x);
        const __m256i g1 = lanes_set(x * g);
        const __m256i q1 =
            _mm256_min_epi32(_mm256_add_epi32(g1, lanes_toward(_mm256_sub_epi32(target1, g1), fixed_m)), cap);
        lanes_put(b, ring, tri, rs + x, _mm256_sub_epi32(_mm256_sub_epi32(scale, q1), near_edge), q1);
      }
    } else {
      if (!odd_row) {  // x = 1 toward edge 2
        const __m256i target2 = _mm256_sub_epi32(scale, lanes_edge<kN>(edges[2], false, kN - y));
        const __m256i g2 = lanes_set(y * g);
        const __m256i q2 =
            _mm256_min_epi32(_mm256_add_epi32(g2, lanes_toward(_mm256_sub_epi32(target2, g2), fixed_m)), cap);
        lanes_put(b, ring, tri, rs + 1, _mm256_sub_epi32(_mm256_sub_epi32(scale, near_edge), q2), near_edge);
      }
      // The interior run: odd rows' even x to (x, y - 1) and odd x to (x + 1, y - 1); even
      // rows' odd x to (x - 1, y); the rest stay.
      const std::uint32_t first = odd_row ? 1 : 2, last = kN - y - 1;
      const __m256i q2 = odd_row ? _mm256_sub_epi32(lanes_set(y * g), slide) : lanes_set(y * g);
      const __m256i q0_base = _mm256_sub_epi32(scale, q2);
#pragma GCC unroll 16
      for (std::uint32_t x = first; x <= last; ++x) {
        const __m256i grid = lanes_set(x * g);
        const __m256i q1 = (x & 1u) ? (odd_row ? _mm256_add_epi32(grid, slide) : _mm256_sub_epi32(grid, slide)) : grid;
        lanes_put(b, ring, tri, rs + x, _mm256_sub_epi32(q0_base, q1), q1);
      }
    }
    lanes_put(b, ring, tri, rs + kN - y, zero, lanes_edge<kN>(edges[1], true, y));
  }
  lanes_put(b, ring, tri, kVerts - 1, zero, zero);  // the apex, corner 2
  // Where the count is not a multiple of four, the last four again (the same bytes twice).
  if (kVerts % 4 != 0) lanes_flush(b, ring, kVerts - 4);
}

}  // namespace

bool morph_lanes_available() {
  static const bool available = __builtin_cpu_supports("avx2");
  return available;
}

void morph_lanes_avx2(MorphLaneBatch& b, std::uint32_t lod) {
  if (b.count == 0) return;
  for (std::uint32_t lane = b.count; lane < kMorphLanes; ++lane) {
    b.triangle[lane] = b.triangle[0];
    for (int k = 0; k < 3; ++k) {
      b.edge_lods[k][lane] = b.edge_lods[k][0];
      b.corner[k][lane] = b.corner[k][0];
      for (int c = 0; c < 3; ++c) b.position[k][c][lane] = b.position[k][c][0];
    }
    b.out[lane] = b.out[0];
  }
  // The walk for each LOD, its size known when compiling.
  using Walk = void (*)(const MorphLaneBatch&);
  static constexpr Walk kWalks[kMorphLanesMaxLod + 1] = {nullptr,        morph_lanes<2>,  morph_lanes<4>,
                                                         morph_lanes<8>, morph_lanes<16>, morph_lanes<32>};
  if (lod >= 1 && lod <= kMorphLanesMaxLod) kWalks[lod](b);
  b.count = 0;
}

}  // namespace probeforge::runtime
#endif
