#pragma once
//! Particle-particle contacts evaluated as a batch: the contacts found in a sweep of the Verlet
//! list are laid out as structure-of-arrays, and the contact law runs over them in one
//! branch-light loop that the compiler vectorises (contact/contact_law.h, the same loop as the
//! wall contacts').
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/shared_array.h"

namespace tumbler {

struct ContactBatch {
    // Inputs, one entry per touching pair (i < j), filled by the list sweep.
    AlignedVector<std::int32_t> i, j, pair;  // particle indices and Verlet pair index
    AlignedVector<double> dx, dy, dz;        // r_i - r_j, minimum image [m]
    //! A law with per-pair history: the contacts' tangential springs [m], gathered from and
    //! written back to the pair history around the law (untouched by a law without one).
    AlignedVector<double> sx, sy, sz;
    // Outputs: force on i (j gets minus it) [N], torques on i and on j [N m].
    AlignedVector<double> fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz;
    std::size_t count = 0;
    //! Entries past the capacity: the vectorised sweep (find_touching_pairs) stores four
    //! lanes at a time.
    static constexpr std::size_t kSlack = 4;
    std::size_t capacity() const { return i.size() < kSlack ? 0 : i.size() - kSlack; }
    //! Contacts per batch: big enough to amortise the loop, small enough (about 120 KB) to
    //! stay in the L2 cache between the sweep, the law and the scatter.
    static constexpr std::size_t kCapacity = 1024;

    //! Room for at least n contacts (never less than kCapacity). Called at list rebuilds with
    //! the longest Verlet row, so that even one row alone always fits: the step loop never
    //! allocates.
    void reserve(std::size_t n) {
        n = (n < kCapacity ? kCapacity : n) + kSlack;
        if (n <= i.size()) return;
        for (auto* a : {&i, &j, &pair}) a->resize(n);
        for (auto* a :
             {&dx, &dy, &dz, &sx, &sy, &sz, &fx, &fy, &fz, &tix, &tiy, &tiz, &tjx, &tjy, &tjz})
            a->resize(n);
    }
};

//! |r_i - r_j| [m]. The law and the blow-up report (which recomputes the overlap rather than
//! have the law store it for every contact) share it, so they agree to the last bit.
inline double centre_distance(double dx, double dy, double dz) {
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace tumbler
