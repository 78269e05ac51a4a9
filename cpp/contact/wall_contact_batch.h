#pragma once
//! Particle-wall contacts evaluated as a batch, like the particle pairs (contact_batch.h): the
//! wall (boundary/cylinder_wall.h) writes the kinematics of its touching particles as
//! structure-of-arrays, and the contact law runs over them in the loop of contact_law.h with
//! a static-friction spring with history, truncated at Coulomb (paper eq. 3), as its
//! tangential part. A wall is a body of infinite mass and radius.
#include <cstdint>
#include <vector>

#include "core/shared_array.h"

namespace tumbler {

struct WallContactBatch {
    AlignedVector<std::int32_t> index;  //!< the touching particle
    // Kinematics, written by the wall: unit normal from the wall to the particle, overlap [m],
    // velocity of the particle's surface relative to the wall at the contact [m/s], angular
    // velocity relative to the wall's [rad/s].
    AlignedVector<double> nx, ny, nz, overlap, vx, vy, vz, wx, wy, wz;
    // The contact's static-friction spring [m] (in and out), the law's coefficients of the
    // contact (c0, c1, c2: as many as the law uses; contact_law.h) and the particle's stopping
    // rate I / dt [N m s] (in), the force [N] and torque [N m] (out).
    AlignedVector<double> sx, sy, sz, c0, c1, c2, stop_rate, fx, fy, fz, tx, ty, tz;
    //! With a pair table (not uniform): the contact's Coulomb coefficient, rolling length [m]
    //! and (cohesion) pull-off force [N], set with the coefficients (contact/contact_model.cc).
    AlignedVector<double> mu, r0, pull_off;
    AlignedVector<std::uint8_t> touching;  //!< per particle of the block being checked
    AlignedVector<std::uint8_t> slot;      //!< mesh wall: the contact's history slot
    //! Particles per batch: a block of particles is checked against the wall at once.
    static constexpr std::size_t kCapacity = 1024;

    WallContactBatch() {
        index.resize(kCapacity);
        touching.resize(kCapacity);
        slot.resize(kCapacity);
        for (auto* a :
             {&nx, &ny, &nz, &overlap,   &vx, &vy, &vz, &wx, &wy, &wz, &sx, &sy, &sz,
              &c0, &c1, &c2, &stop_rate, &fx, &fy, &fz, &tx, &ty, &tz, &mu, &r0, &pull_off})
            a->resize(kCapacity);
    }
};

}  // namespace tumbler
