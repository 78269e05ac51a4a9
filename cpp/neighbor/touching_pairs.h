#pragma once
//! The narrow phase of the pair forces: which pairs of a stretch of the Verlet list touch.
//! Units: SI (m).
//!
//! Reads positions packed as (x, y, z, R) per particle, 32-byte aligned (pack_rows4), so
//! that one pair costs two vector loads instead of eight scalar ones. With AVX-512VL four pairs
//! at a time are transposed into x, y, z, reach lanes and the touching ones are compressed into
//! the batch; elsewhere a scalar loop does the same arithmetic. Both keep the list's pair
//! order and compute dx, dy, dz and |r|^2 with the same operations in the same order, so they
//! give bitwise the same batch.
#include <cstdint>

#include "boundary/periodic_axis.h"
#include "contact/contact_batch.h"
#include "core/simd.h"

namespace tumbler {

//! Append to `b` (from its first entry) the touching pairs among list pairs [first, last):
//! row[p] = i, partner[p] = j. The batch must have room for last - first contacts plus
//! ContactBatch::kSlack. Coincident centres (no normal) are passed to on_coincident(i, j) and
//! left out. Returns the number of contacts written.
template <class OnCoincident>
std::size_t find_touching_pairs(const double* xyzr, const std::int32_t* row,
                                const std::int32_t* partner, std::int32_t first, std::int32_t last,
                                const Axis& axis, ContactBatch& b, OnCoincident&& on_coincident) {
    std::int32_t *bi = b.i.data(), *bj = b.j.data(), *bp = b.pair.data();
    double *bdx = b.dx.data(), *bdy = b.dy.data(), *bdz = b.dz.data();
    std::size_t count = 0;
    std::int32_t p = first;
#ifdef TUMBLER_AVX512
    const __m256d half = _mm256_set1_pd(0.5 * axis.length);
    const __m256d minus_half = _mm256_set1_pd(-0.5 * axis.length);
    const __m256d length = _mm256_set1_pd(axis.length);
    const __m256d zero = _mm256_setzero_pd();
    const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);
    for (; p + 4 <= last; p += 4) {
        __m256d v[4];
        for (int k = 0; k < 4; ++k) {
            const __m256d a = _mm256_load_pd(xyzr + 4 * row[p + k]);
            const __m256d c = _mm256_load_pd(xyzr + 4 * partner[p + k]);
            // (x_i - x_j, y_i - y_j, z_i - z_j, R_i + R_j)
            v[k] = _mm256_blend_pd(_mm256_sub_pd(a, c), _mm256_add_pd(a, c), 0b1000);
        }
        const __m256d t0 = _mm256_unpacklo_pd(v[0], v[1]), t1 = _mm256_unpackhi_pd(v[0], v[1]);
        const __m256d t2 = _mm256_unpacklo_pd(v[2], v[3]), t3 = _mm256_unpackhi_pd(v[2], v[3]);
        const __m256d dx = _mm256_permute2f128_pd(t0, t2, 0x20);
        const __m256d dy = _mm256_permute2f128_pd(t1, t3, 0x20);
        __m256d dz = _mm256_permute2f128_pd(t0, t2, 0x31);
        const __m256d reach = _mm256_permute2f128_pd(t1, t3, 0x31);
        if (axis.periodic) {  // Axis::minimum_image, lane by lane
            const __mmask8 above = _mm256_cmp_pd_mask(dz, half, _CMP_GE_OQ);
            const __mmask8 below = _mm256_cmp_pd_mask(dz, minus_half, _CMP_LT_OQ);
            dz = _mm256_mask_sub_pd(dz, above, dz, length);
            dz = _mm256_mask_add_pd(dz, below, dz, length);
        }
        const __m256d d2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
        const __mmask8 coincident = _mm256_cmp_pd_mask(d2, zero, _CMP_EQ_OQ);
        const __mmask8 touching =
            _mm256_cmp_pd_mask(d2, _mm256_mul_pd(reach, reach), _CMP_LT_OQ) & ~coincident;
        if (coincident) {  // never, in practice
            for (int k = 0; k < 4; ++k)
                if (coincident & (1 << k)) on_coincident(row[p + k], partner[p + k]);
        }
        const __m128i vi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + p));
        const __m128i vj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(partner + p));
        const __m128i vp = _mm_add_epi32(_mm_set1_epi32(p), lane);
        // Full-width stores at `count`: the lanes past the touching ones are overwritten next.
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bi + count),
                         _mm_maskz_compress_epi32(touching, vi));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bj + count),
                         _mm_maskz_compress_epi32(touching, vj));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bp + count),
                         _mm_maskz_compress_epi32(touching, vp));
        _mm256_storeu_pd(bdx + count, _mm256_maskz_compress_pd(touching, dx));
        _mm256_storeu_pd(bdy + count, _mm256_maskz_compress_pd(touching, dy));
        _mm256_storeu_pd(bdz + count, _mm256_maskz_compress_pd(touching, dz));
        count += static_cast<std::size_t>(__builtin_popcount(touching));
    }
#endif
    for (; p < last; ++p) {
        const std::int32_t i = row[p], j = partner[p];
        const double* a = xyzr + 4 * i;
        const double* c = xyzr + 4 * j;
        const double dx = a[0] - c[0], dy = a[1] - c[1];
        const double dz = axis.minimum_image(a[2] - c[2]);
        const double reach = a[3] + c[3];
        const double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 == 0.0) {
            on_coincident(i, j);
            continue;
        }
        // Branch-free compaction: write every candidate, keep it only if it touches.
        // Touching or not is a coin flip for the branch predictor; this costs a store.
        bi[count] = i;
        bj[count] = j;
        bp[count] = p;
        bdx[count] = dx;
        bdy[count] = dy;
        bdz[count] = dz;
        count += d2 < reach * reach ? 1 : 0;
    }
    return count;
}

}  // namespace tumbler
