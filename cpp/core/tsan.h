#pragma once
//! ThreadSanitizer cannot see OpenMP's barriers and fork/join: GCC's libgomp is not instrumented.
//! In a TSan build (.ci/sanitizers.sh) the engine marks them itself, so that TSan knows what they
//! order and reports only real races (the workers' epoch flags are std::atomic, which TSan sees):
//!   TUMBLER_TSAN_FORK() before a parallel region, TUMBLER_TSAN_REGION_BEGIN() first in it,
//!   TUMBLER_TSAN_REGION_END() last in it, TUMBLER_TSAN_JOIN() after it;
//!   TUMBLER_TSAN_BARRIER_BEFORE() / _AFTER() around every barrier (explicit, or the implicit one
//!   at the end of `omp single`; the thread running the single also calls _BEFORE() last in it).
//! Each barrier has its own sync object (by the thread's count of barriers passed, modulo 4; a
//! thread is never more than one barrier ahead of another), so a thread that is late to acquire
//! does not also acquire what others released at a later barrier: races are not hidden.
//! In every other build the macros are no code.
#if defined(__SANITIZE_THREAD__)
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
namespace tumbler::tsan {
inline char fork_object, join_object, barrier_object[4];
inline thread_local unsigned barriers_passed = 0;
}  // namespace tumbler::tsan
#define TUMBLER_TSAN_FORK() __tsan_release(&::tumbler::tsan::fork_object)
#define TUMBLER_TSAN_REGION_BEGIN()                    \
    do {                                               \
        __tsan_acquire(&::tumbler::tsan::fork_object); \
        ::tumbler::tsan::barriers_passed = 0;          \
    } while (false)
#define TUMBLER_TSAN_REGION_END() __tsan_release(&::tumbler::tsan::join_object)
#define TUMBLER_TSAN_JOIN() __tsan_acquire(&::tumbler::tsan::join_object)
#define TUMBLER_TSAN_BARRIER_BEFORE() \
    __tsan_release(&::tumbler::tsan::barrier_object[::tumbler::tsan::barriers_passed & 3u])
#define TUMBLER_TSAN_BARRIER_AFTER()                                                             \
    do {                                                                                         \
        __tsan_acquire(&::tumbler::tsan::barrier_object[::tumbler::tsan::barriers_passed & 3u]); \
        ++::tumbler::tsan::barriers_passed;                                                      \
    } while (false)
#else
#define TUMBLER_TSAN_FORK() ((void)0)
#define TUMBLER_TSAN_REGION_BEGIN() ((void)0)
#define TUMBLER_TSAN_REGION_END() ((void)0)
#define TUMBLER_TSAN_JOIN() ((void)0)
#define TUMBLER_TSAN_BARRIER_BEFORE() ((void)0)
#define TUMBLER_TSAN_BARRIER_AFTER() ((void)0)
#endif
