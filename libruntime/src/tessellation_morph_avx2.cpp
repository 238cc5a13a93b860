// morph()'s interior rows four vertices at a time, AVX2 (tessellation_morph_avx2.h).
//
// Exactness: the same IEEE operations as the scalar rule, lane by lane (separate multiplies
// and adds, no fused ones: the library builds with -ffp-contract=off), and subd_round's
// truncate-then-round-half-up on the non-negative values it gets here; so the pools are the
// scalar path's bit for bit (test: MorphWritesWhatTheRuleGivesForEveryVertex, both paths).
//
// Functions carry target attributes rather than the file being built with -mavx2, so inline
// functions from headers instantiated here do not leak AVX2 code to other callers.
#include "tessellation_morph_avx2.h"

#if PROBEFORGE_MORPH_AVX2

#include <immintrin.h>

#include <algorithm>
#include <cstring>

#define PROBEFORGE_AVX2 __attribute__((target("avx2")))

namespace probeforge::runtime {
namespace {

constexpr int kScale = int(formats::kSubdBarycentricScale);

// subd_quantize_barycentric() of four floats: 0 unless positive, the scale from 1 up, else
// 2048 b rounded half up (subd_round for the non-negative values it sees).
PROBEFORGE_AVX2 inline __m128i quantize4(__m128 b) {
  const __m256d x = _mm256_mul_pd(_mm256_cvtps_pd(b), _mm256_set1_pd(double(kScale)));
  const __m256d whole = _mm256_round_pd(x, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
  const __m256d up = _mm256_cmp_pd(_mm256_sub_pd(x, whole), _mm256_set1_pd(0.5), _CMP_GE_OQ);
  __m128i q = _mm256_cvttpd_epi32(_mm256_add_pd(whole, _mm256_and_pd(up, _mm256_set1_pd(1.0))));
  const __m128 at_least_one = _mm_cmp_ps(b, _mm_set1_ps(1.0f), _CMP_GE_OQ);
  const __m128 positive = _mm_cmp_ps(b, _mm_setzero_ps(), _CMP_GT_OQ);  // NaN is not
  q = _mm_blendv_epi8(q, _mm_set1_epi32(kScale), _mm_castps_si128(at_least_one));
  return _mm_and_si128(q, _mm_castps_si128(positive));
}

}  // namespace

bool morph_avx2_available() { return __builtin_cpu_supports("avx2"); }

PROBEFORGE_AVX2 void morph_row_avx2(formats::SubdVertex* row, std::uint32_t triangle, std::uint32_t first,
                                    std::uint32_t step, std::uint32_t end, const std::int32_t target_offset[2],
                                    double m, double inv_n, float w2) {
  const __m256d keep = _mm256_set1_pd(1 - m), toward = _mm256_set1_pd(m), inv = _mm256_set1_pd(inv_n);
  const __m128 w2v = _mm_set1_ps(w2), one = _mm_set1_ps(1.0f);
  const std::uint64_t tri = triangle & formats::kSubdMaxBaseTriangle;
  for (std::uint32_t x0 = first; x0 < end; x0 += 4 * step) {
    alignas(16) std::int32_t xs[4], txs[4];
    for (std::uint32_t k = 0; k < 4; ++k) {
      xs[k] = std::int32_t(x0 + k * step);
      txs[k] = xs[k] + target_offset[xs[k] & 1];
    }
    const __m256d x = _mm256_cvtepi32_pd(_mm_load_si128(reinterpret_cast<const __m128i*>(xs)));
    const __m256d tx = _mm256_cvtepi32_pd(_mm_load_si128(reinterpret_cast<const __m128i*>(txs)));
    // The target's weight as the rule stores it, float(tx / N), back in double.
    const __m256d target = _mm256_cvtps_pd(_mm256_cvtpd_ps(_mm256_mul_pd(tx, inv)));
    const __m128 w1 =
        _mm256_cvtpd_ps(_mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(keep, x), inv), _mm256_mul_pd(toward, target)));
    const __m128 w0 = _mm_sub_ps(_mm_sub_ps(one, w1), w2v);
    const __m128i u = quantize4(w0);
    const __m128i v = _mm_min_epi32(quantize4(w1), _mm_sub_epi32(_mm_set1_epi32(kScale), u));  // stay in the triangle
    alignas(16) std::uint32_t us[4], vs[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(us), u);
    _mm_store_si128(reinterpret_cast<__m128i*>(vs), v);
    const std::uint32_t count = std::min<std::uint32_t>(4, (end - x0 + step - 1) / step);
    for (std::uint32_t k = 0; k < count; ++k) {
      const std::uint64_t bits = tri | (std::uint64_t(us[k]) << 24) | (std::uint64_t(vs[k]) << 36);
      formats::SubdVertex& out = row[xs[k]];
      std::memcpy(out.bytes, &bits, 8);  // bytes 6 and 7 zero, as the displacement's x
      std::memset(out.bytes + 8, 0, 4);
    }
  }
}

}  // namespace probeforge::runtime

#endif
