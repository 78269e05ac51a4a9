#pragma once
//! Velocity Verlet for translation and rotation of spheres (isotropic inertia, so the angular
//! update needs no orientation). Forces are evaluated with the half-step velocities. Each
//! function works on a range of particles, so that threads can share the work without races.
#include <cmath>
#include <cstddef>

#include "boundary/periodic_axis.h"
#include "core/particle_state.h"

namespace tumbler {

//! v += dt/2 F/m, w += dt/2 tau/I for particles [begin, end).
inline void half_kick(ParticleState& s, double dt, std::size_t begin, std::size_t end) {
    const double h = 0.5 * dt;
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    const double* f = s.force.data();
    const double* t = s.torque.data();
    for (std::size_t i = begin; i < end; ++i) {
        const double a = h * s.inv_mass[i], b = h * s.inv_inertia[i];
        for (int k = 0; k < 3; ++k) {
            v[3 * i + k] += a * f[3 * i + k];
            w[3 * i + k] += b * t[3 * i + k];
        }
    }
}

//! x += dt v for particles [begin, end), wrapped along a periodic axis. Returns the first
//! index whose position is not finite, or -1.
inline long drift(ParticleState& s, double dt, const Axis& axis, std::size_t begin,
                  std::size_t end) {
    double* x = s.position.data();
    const double* v = s.velocity.data();
    long bad = -1;
    for (std::size_t i = begin; i < end; ++i) {
        for (int k = 0; k < 3; ++k) x[3 * i + k] += dt * v[3 * i + k];
        axis.wrap(x[3 * i + 2], s.image[i]);
        if (bad < 0 && !std::isfinite(x[3 * i] + x[3 * i + 1] + x[3 * i + 2]))
            bad = static_cast<long>(i);
    }
    return bad;
}

}  // namespace tumbler
