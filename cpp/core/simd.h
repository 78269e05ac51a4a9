#pragma once
//! Which hand-vectorised paths this build has. -march=native (TUMBLER_NATIVE) sets the
//! compiler's instruction-set macros; each kernel with intrinsics keeps a plain-loop twin with
//! the same operations in the same order, so both give bitwise the same results.
#if defined(__AVX2__) || (defined(__AVX512F__) && defined(__AVX512VL__))
#include <immintrin.h>
#endif
#if defined(__AVX2__)
#define TUMBLER_AVX2 1  //!< the kick loop, the pair sweep and the position packing
#endif
#if defined(__AVX512F__) && defined(__AVX512VL__)
#define TUMBLER_AVX512 1  //!< the pair sweep's compression (compress instructions)
#endif
