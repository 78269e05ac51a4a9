#pragma once
//! Velocity Verlet for translation and rotation of spheres (isotropic inertia, so the angular
//! update needs no orientation). Forces are evaluated with the half-step velocities. Each
//! function works on a range of particles, so that threads can share the work without races.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "boundary/periodic_axis.h"
#include "core/particle_state.h"

namespace tumbler {

//! The end of a force evaluation for particles [begin, end): F += m g, the last term of the
//! force (g: gravitational acceleration [m/s^2]); then, with kKick, the second half kick
//! v += dt/2 F/m, w += dt/2 tau/I, in the same pass.
template <bool kKick>
inline void add_weight_and_half_kick(ParticleState& s, const double* g, double dt,
                                     std::size_t begin, std::size_t end) {
    const double h = 0.5 * dt;
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    const double* t = s.torque.data();
    const double* mass = s.mass.data();
    const double* inv_mass = s.inv_mass.data();
    const double* inv_inertia = s.inv_inertia.data();
    const double gravity[3] = {g[0], g[1], g[2]};
#pragma omp simd
    for (std::size_t i = begin; i < end; ++i) {
        const double a = h * inv_mass[i], b = h * inv_inertia[i];
        for (int k = 0; k < 3; ++k) {
            f[3 * i + k] += mass[i] * gravity[k];
            if constexpr (kKick) {  // a compile-time choice, so that the loop vectorises
                v[3 * i + k] += a * f[3 * i + k];
                w[3 * i + k] += b * t[3 * i + k];
            }
        }
    }
}

//! The first half of a step for particles [begin, end): v += dt/2 F/m, w += dt/2 tau/I, then
//! x += dt v, wrapped along a periodic axis. F and tau are zeroed once used, ready for the
//! next force evaluation to accumulate into. One pass over the particles: the arrays of large
//! beds stream from memory, and each pass costs. Returns the first index whose position is not
//! finite, or -1.
inline long kick_and_drift(ParticleState& s, double dt, const Axis& axis, std::size_t begin,
                           std::size_t end) {
    const double h = 0.5 * dt;
    double* x = s.position.data();
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    double* t = s.torque.data();
    const double* inv_mass = s.inv_mass.data();
    const double* inv_inertia = s.inv_inertia.data();
    // Blocks small enough for the second, checking loop to find them in the L1 cache; both
    // loops are branch-free, and the rare cases (a wrap, a non-finite value) come afterwards.
    const double half = 0.5 * axis.length;
    std::int64_t nonfinite = 0;  // non-finite positions (x - x is 0 unless x is inf or NaN)
    std::int64_t wraps = 0;      // particles past either end of the axis
    constexpr std::size_t kBlock = 512;
    for (std::size_t first = begin; first < end; first += kBlock) {
        const std::size_t last = first + kBlock < end ? first + kBlock : end;
#pragma omp simd
        for (std::size_t i = first; i < last; ++i) {
            const double a = h * inv_mass[i], b = h * inv_inertia[i];
            for (int k = 0; k < 3; ++k) {
                const double vk = v[3 * i + k] + a * f[3 * i + k];
                v[3 * i + k] = vk;
                x[3 * i + k] += dt * vk;
                w[3 * i + k] += b * t[3 * i + k];
            }
            for (int k = 0; k < 3; ++k) f[3 * i + k] = t[3 * i + k] = 0.0;
        }
        for (std::size_t i = first; i < last; ++i) {
            const double zero = (x[3 * i] - x[3 * i]) + (x[3 * i + 1] - x[3 * i + 1]) +
                                (x[3 * i + 2] - x[3 * i + 2]);
            nonfinite += zero != 0.0 ? 1 : 0;
            wraps += x[3 * i + 2] >= half ? 1 : 0;
            wraps += x[3 * i + 2] < -half ? 1 : 0;
        }
    }
    if (wraps > 0 && axis.periodic)
        for (std::size_t i = begin; i < end; ++i) axis.wrap(x[3 * i + 2], s.image[i]);
    if (nonfinite == 0) return -1;
    for (std::size_t i = begin; i < end; ++i)
        if (!std::isfinite(x[3 * i] + x[3 * i + 1] + x[3 * i + 2])) return static_cast<long>(i);
    return -1;
}

}  // namespace tumbler
