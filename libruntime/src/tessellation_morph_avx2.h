// Internal: morph()'s interior rows four vertices at a time on x86-64 with AVX2
// (tessellation_morph_avx2.cpp), which tessellation_morph.cpp uses for undisplaced
// triangles where the processor has it.
#pragma once

#include <cstdint>

#include "probeforge/formats/subd_vertex.h"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define PROBEFORGE_MORPH_AVX2 1

namespace probeforge::runtime {

bool morph_avx2_available();

// The interior vertices x = first, first + step, ... (below end) of one row of an
// undisplaced triangle, each sliding toward the grid point (x + target_offset[x & 1], ty),
// which must not lie on the triangle's boundary: weights of corners 1 and 2
//   w1 = float((1 - m) x / N + m tx / N),  w2 (the row's, given),  w0 = 1 - w1 - w2,
// quantized and written at row[x] with zero displacement, exactly as make_subd_vertex()
// writes them (the same double operations, in vectors).
void morph_row_avx2(formats::SubdVertex* row, std::uint32_t triangle, std::uint32_t first, std::uint32_t step,
                    std::uint32_t end, const std::int32_t target_offset[2], double m, double inv_n, float w2);

}  // namespace probeforge::runtime
#endif
