#pragma once
//! Which hand-vectorised paths this build has. -march=native (TUMBLER_NATIVE) sets the
//! compiler's instruction-set macros; each kernel with intrinsics keeps a plain-loop twin with
//! the same operations in the same order, so both give bitwise the same results.
#if defined(__AVX2__)
#include <immintrin.h>
#define TUMBLER_AVX2 1  //!< the kick loop, the pair sweep and the position packing
// (An AVX-512 build is an AVX2 build too: the AVX-512 paths refine AVX2 ones.)
#if defined(__AVX512F__) && defined(__AVX512VL__)
#define TUMBLER_AVX512 1  //!< the pair sweep's compression and transpose
#endif
#endif
