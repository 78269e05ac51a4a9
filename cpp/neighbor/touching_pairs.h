#pragma once
//! The narrow phase of the pair forces: which pairs of a stretch of the Verlet list touch.
//! Units: SI (m).
//!
//! Reads positions packed as (x, y, z, R) per particle, 32-byte aligned (pack_rows4), so
//! that one pair costs two vector loads instead of eight scalar ones. With AVX2, four pairs at a
//! time are transposed into x, y, z, reach lanes and the touching ones are compressed into the
//! batch (by AVX-512VL's compress instructions, or by shuffles from a table with AVX2 alone);
//! elsewhere a scalar loop does the same arithmetic. All paths keep the list's pair
//! order and compute dx, dy, dz and |r|^2 with the same operations in the same order, so they
//! give bitwise the same batch.
#include <cstdint>

#include "boundary/periodic_axis.h"
#include "contact/contact_batch.h"
#include "core/simd.h"

namespace tumbler {

namespace detail {
#ifdef TUMBLER_AVX2
//! Separations of list pairs p .. p + 3 as x, y, z lanes, and their |r|^2 and (R_i + R_j)^2.
struct FourPairs {
    __m256d dx, dy, dz, d2, reach2;
};
inline FourPairs four_pairs(const double* xyzr, const std::int32_t* row,
                            const std::int32_t* partner, std::int32_t p, const Axis& axis) {
    FourPairs f;
    __m256d reach;
#ifdef TUMBLER_AVX512
    __m256d v[4];
    for (int k = 0; k < 4; ++k) {
        const __m256d a = _mm256_load_pd(xyzr + 4 * row[p + k]);
        const __m256d c = _mm256_load_pd(xyzr + 4 * partner[p + k]);
        // (x_i - x_j, y_i - y_j, z_i - z_j, R_i + R_j)
        v[k] = _mm256_blend_pd(_mm256_sub_pd(a, c), _mm256_add_pd(a, c), 0b1000);
    }
    const __m256d t0 = _mm256_unpacklo_pd(v[0], v[1]), t1 = _mm256_unpackhi_pd(v[0], v[1]);
    const __m256d t2 = _mm256_unpacklo_pd(v[2], v[3]), t3 = _mm256_unpackhi_pd(v[2], v[3]);
    f.dx = _mm256_permute2f128_pd(t0, t2, 0x20);
    f.dy = _mm256_permute2f128_pd(t1, t3, 0x20);
    f.dz = _mm256_permute2f128_pd(t0, t2, 0x31);
    reach = _mm256_permute2f128_pd(t1, t3, 0x31);
#else
    // Pairs k and k + 2 share a register, as (x, y) halves and as (z, R) halves; in-lane
    // unpacks then give the x, y, z, reach lanes in pair order. No lane-crossing permute:
    // those are slow where 256-bit operations are split in two (Zen 1).
    const auto halves = [&](const std::int32_t* index, int k, int offset) {
        return _mm256_insertf128_pd(
            _mm256_castpd128_pd256(_mm_load_pd(xyzr + 4 * index[p + k] + offset)),
            _mm_load_pd(xyzr + 4 * index[p + k + 2] + offset), 1);
    };
    __m256d xy[2], zr[2];
    for (int k = 0; k < 2; ++k) {
        xy[k] = _mm256_sub_pd(halves(row, k, 0), halves(partner, k, 0));
        const __m256d a = halves(row, k, 2), c = halves(partner, k, 2);
        // (z_i - z_j, R_i + R_j) for both pairs
        zr[k] = _mm256_blend_pd(_mm256_sub_pd(a, c), _mm256_add_pd(a, c), 0b1010);
    }
    f.dx = _mm256_unpacklo_pd(xy[0], xy[1]);
    f.dy = _mm256_unpackhi_pd(xy[0], xy[1]);
    f.dz = _mm256_unpacklo_pd(zr[0], zr[1]);
    reach = _mm256_unpackhi_pd(zr[0], zr[1]);
#endif
    if (axis.periodic) {  // Axis::minimum_image, lane by lane (selects: exact)
        const __m256d length = _mm256_set1_pd(axis.length);
        const __m256d above = _mm256_cmp_pd(f.dz, _mm256_set1_pd(0.5 * axis.length), _CMP_GE_OQ);
        const __m256d below = _mm256_cmp_pd(f.dz, _mm256_set1_pd(-0.5 * axis.length), _CMP_LT_OQ);
        f.dz = _mm256_blendv_pd(f.dz, _mm256_sub_pd(f.dz, length), above);
        f.dz = _mm256_blendv_pd(f.dz, _mm256_add_pd(f.dz, length), below);
    }
    f.d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(f.dx, f.dx), _mm256_mul_pd(f.dy, f.dy)),
                         _mm256_mul_pd(f.dz, f.dz));
    f.reach2 = _mm256_mul_pd(reach, reach);
    return f;
}
#endif
#if defined(TUMBLER_AVX2) && !defined(TUMBLER_AVX512)
//! For each 4-bit mask of touching lanes, the shuffles that move those lanes to the front: as
//! eight 32-bit indices for four doubles, and as sixteen byte indices for four int32.
struct CompressTable {
    alignas(32) std::int32_t doubles[16][8];
    alignas(16) std::uint8_t ints[16][16];
    CompressTable() {
        for (int mask = 0; mask < 16; ++mask) {
            int out = 0;
            for (int lane = 0; lane < 4; ++lane) {
                if (!(mask & (1 << lane))) continue;
                doubles[mask][2 * out] = 2 * lane;
                doubles[mask][2 * out + 1] = 2 * lane + 1;
                for (int b = 0; b < 4; ++b) ints[mask][4 * out + b] = std::uint8_t(4 * lane + b);
                ++out;
            }
            for (; out < 4; ++out) {  // the lanes past the touching ones: any value will do
                doubles[mask][2 * out] = doubles[mask][2 * out + 1] = 0;
                for (int b = 0; b < 4; ++b) ints[mask][4 * out + b] = 0;
            }
        }
    }
};
inline const CompressTable& compress_table() {
    static const CompressTable table;
    return table;
}
#endif
}  // namespace detail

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
#ifdef TUMBLER_AVX2
    const __m128i lane = _mm_setr_epi32(0, 1, 2, 3);
#ifndef TUMBLER_AVX512
    const detail::CompressTable& table = detail::compress_table();  // (once, not per pair)
#endif
    for (; p + 4 <= last; p += 4) {
        const detail::FourPairs f = detail::four_pairs(xyzr, row, partner, p, axis);
        const __m128i vi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + p));
        const __m128i vj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(partner + p));
        const __m128i vp = _mm_add_epi32(_mm_set1_epi32(p), lane);
#ifdef TUMBLER_AVX512
        const __mmask8 coincident = _mm256_cmp_pd_mask(f.d2, _mm256_setzero_pd(), _CMP_EQ_OQ);
        const __mmask8 touching = _mm256_cmp_pd_mask(f.d2, f.reach2, _CMP_LT_OQ) & ~coincident;
#else
        const int coincident =
            _mm256_movemask_pd(_mm256_cmp_pd(f.d2, _mm256_setzero_pd(), _CMP_EQ_OQ));
        const int touching =
            _mm256_movemask_pd(_mm256_cmp_pd(f.d2, f.reach2, _CMP_LT_OQ)) & ~coincident;
#endif
        if (coincident) {  // never, in practice
            for (int k = 0; k < 4; ++k)
                if (coincident & (1 << k)) on_coincident(row[p + k], partner[p + k]);
        }
        // Full-width stores at `count`: the lanes past the touching ones are overwritten next.
#ifdef TUMBLER_AVX512
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bi + count),
                         _mm_maskz_compress_epi32(touching, vi));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bj + count),
                         _mm_maskz_compress_epi32(touching, vj));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bp + count),
                         _mm_maskz_compress_epi32(touching, vp));
        _mm256_storeu_pd(bdx + count, _mm256_maskz_compress_pd(touching, f.dx));
        _mm256_storeu_pd(bdy + count, _mm256_maskz_compress_pd(touching, f.dy));
        _mm256_storeu_pd(bdz + count, _mm256_maskz_compress_pd(touching, f.dz));
#else
        const __m128i ints = _mm_load_si128(reinterpret_cast<const __m128i*>(table.ints[touching]));
        const __m256i doubles =
            _mm256_load_si256(reinterpret_cast<const __m256i*>(table.doubles[touching]));
        const auto compress_pd = [&](__m256d x) {
            return _mm256_castsi256_pd(
                _mm256_permutevar8x32_epi32(_mm256_castpd_si256(x), doubles));
        };
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bi + count), _mm_shuffle_epi8(vi, ints));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bj + count), _mm_shuffle_epi8(vj, ints));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(bp + count), _mm_shuffle_epi8(vp, ints));
        _mm256_storeu_pd(bdx + count, compress_pd(f.dx));
        _mm256_storeu_pd(bdy + count, compress_pd(f.dy));
        _mm256_storeu_pd(bdz + count, compress_pd(f.dz));
#endif
        count += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(touching)));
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
