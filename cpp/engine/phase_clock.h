#pragma once
//! Clocks of the step loop's phase times: seconds for the phases, a cheap cycle counter for
//! splitting one pass's time among its parts (a few reads per segment).
#include <chrono>
#include <cstdint>

namespace tumbler {

//! Seconds since `mark`, and `mark` moved to now.
inline double seconds_since(std::chrono::steady_clock::time_point& mark) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - mark).count();
    mark = now;
    return s;
}

inline std::uint64_t ticks_now() {
#if defined(__x86_64__) || defined(__i386__)
    return __builtin_ia32_rdtsc();
#else
    return static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
#endif
}

}  // namespace tumbler
