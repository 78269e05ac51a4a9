#pragma once
//! (N, 4) rows of doubles: one particle's three components and a fourth value fill one AVX
//! register, so that the pair sweep loads a particle in one instruction instead of four. The
//! rows live in an AlignedVector<double> of 4 N (cache-line aligned, so every row is too).
#include <cstddef>

#include "core/simd.h"

namespace tumbler {

//! rows4[i] = (v[3 i], v[3 i + 1], v[3 i + 2], fourth[i]) for i in [begin, end); rows4 is
//! 32-byte aligned.
inline void pack_rows4(const double* v, const double* fourth, std::size_t begin, std::size_t end,
                       double* rows4) {
    if (begin >= end) return;
#ifdef TUMBLER_AVX2
    // One load per row (as a loop over lanes, GCC gathers and scatters); its fourth lane, the
    // next row's first value, is replaced. The last row's load is masked, so as not to read
    // past the array.
    for (std::size_t i = begin; i + 1 < end; ++i)
        _mm256_store_pd(rows4 + 4 * i, _mm256_blend_pd(_mm256_loadu_pd(v + 3 * i),
                                                       _mm256_broadcast_sd(fourth + i), 0b1000));
    const std::size_t k = end - 1;
    const __m256i first_three = _mm256_setr_epi64x(-1, -1, -1, 0);
    _mm256_store_pd(rows4 + 4 * k, _mm256_blend_pd(_mm256_maskload_pd(v + 3 * k, first_three),
                                                   _mm256_broadcast_sd(fourth + k), 0b1000));
#else
    for (std::size_t i = begin; i < end; ++i) {
        for (int d = 0; d < 3; ++d) rows4[4 * i + d] = v[3 * i + d];
        rows4[4 * i + 3] = fourth[i];
    }
#endif
}

}  // namespace tumbler
