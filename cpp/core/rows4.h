#pragma once
//! (N, 4) arrays of doubles, 32-byte aligned: one particle's three components and a fourth
//! value fill one AVX register, so that the pair sweep loads a particle in one instruction
//! instead of four.
#include <cstdint>
#include <vector>

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#define TUMBLER_ROWS4_AVX512 1
#endif

namespace tumbler {

class Rows4 {
  public:
    //! Room for n rows; new rows are zero. The data pointer changes only when n grows.
    void resize(std::size_t n) {
        if (storage_.size() < 4 * n + 4) {
            storage_.assign(4 * n + 4, 0.0);
            const auto address = reinterpret_cast<std::uintptr_t>(storage_.data());
            data_ = storage_.data() + ((32 - address % 32) % 32) / sizeof(double);
        }
    }
    double* data() { return data_; }
    const double* data() const { return data_; }

  private:
    std::vector<double> storage_;
    double* data_ = nullptr;
};

//! rows4[i] = (v[3 i], v[3 i + 1], v[3 i + 2], fourth[i]) for i in [begin, end).
inline void pack_rows4(const double* v, const double* fourth, std::size_t begin, std::size_t end,
                       double* rows4) {
    if (begin >= end) return;
#ifdef TUMBLER_ROWS4_AVX512
    // One load per row (as a loop over lanes, GCC gathers and scatters); its fourth lane, the
    // next row's first value, is replaced. The last row's load is masked, so as not to read
    // past the array.
    for (std::size_t i = begin; i + 1 < end; ++i)
        _mm256_store_pd(rows4 + 4 * i, _mm256_blend_pd(_mm256_loadu_pd(v + 3 * i),
                                                       _mm256_broadcast_sd(fourth + i), 0b1000));
    const std::size_t k = end - 1;
    _mm256_store_pd(rows4 + 4 * k, _mm256_blend_pd(_mm256_maskz_loadu_pd(0b0111, v + 3 * k),
                                                   _mm256_broadcast_sd(fourth + k), 0b1000));
#else
    for (std::size_t i = begin; i < end; ++i) {
        for (int d = 0; d < 3; ++d) rows4[4 * i + d] = v[3 * i + d];
        rows4[4 * i + 3] = fourth[i];
    }
#endif
}

}  // namespace tumbler
