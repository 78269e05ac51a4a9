#pragma once
//! ThreadSanitizer cannot see OpenMP's barriers and fork/join: GCC's libgomp is not instrumented.
//! In a TSan build (.ci/sanitizers.sh) the engine marks them itself: every thread releases one
//! sync object before each barrier (and at the end of a parallel region) and acquires it after
//! (and at the start of one), so TSan knows what the barrier orders and reports only real races
//! (the workers' own release/acquire epoch flags are std::atomic, which TSan sees anyway).
//! In every other build the macros are no code.
#if defined(__SANITIZE_THREAD__)
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
namespace tumbler::tsan {
inline char sync_object;
}  // namespace tumbler::tsan
#define TUMBLER_TSAN_RELEASE() __tsan_release(&::tumbler::tsan::sync_object)
#define TUMBLER_TSAN_ACQUIRE() __tsan_acquire(&::tumbler::tsan::sync_object)
#else
#define TUMBLER_TSAN_RELEASE() ((void)0)
#define TUMBLER_TSAN_ACQUIRE() ((void)0)
#endif
