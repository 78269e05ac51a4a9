#pragma once
//! The scatter's read-modify-write of one 3-vector, shared by the pair and wall force loops.
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tumbler {

//! dst[0..3) += (x[k], y[k], z[k]), or -= with Subtract. With SSE2 as one 16-byte and one
//! 8-byte access instead of three 8-byte ones: the scatter is bound by its stores. The same
//! additions, so the same results.
template <bool Subtract>
inline void accumulate3(double* dst, const double* x, const double* y, const double* z,
                        std::size_t k) {
#if defined(__SSE2__)
    const __m128d xy = _mm_loadh_pd(_mm_load_sd(x + k), y + k);
    const __m128d zz = _mm_load_sd(z + k);
    const __m128d old_xy = _mm_loadu_pd(dst), old_z = _mm_load_sd(dst + 2);
    if constexpr (Subtract) {
        _mm_storeu_pd(dst, _mm_sub_pd(old_xy, xy));
        _mm_store_sd(dst + 2, _mm_sub_sd(old_z, zz));
    } else {
        _mm_storeu_pd(dst, _mm_add_pd(old_xy, xy));
        _mm_store_sd(dst + 2, _mm_add_sd(old_z, zz));
    }
#else
    if constexpr (Subtract) {
        dst[0] -= x[k];
        dst[1] -= y[k];
        dst[2] -= z[k];
    } else {
        dst[0] += x[k];
        dst[1] += y[k];
        dst[2] += z[k];
    }
#endif
}

}  // namespace tumbler
