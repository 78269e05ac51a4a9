#pragma once
//! Velocity Verlet for translation and rotation of spheres (isotropic inertia, so the angular
//! update needs no orientation). Forces are evaluated with the half-step velocities. Each
//! function works on a range of particles, so that threads can share the work without races.
#include <cmath>
#include <cstddef>

#include "boundary/periodic_axis.h"
#include "core/particle_state.h"

namespace tumbler {

//! v += dt/2 F/m, w += dt/2 tau/I for particles [begin, end). With `weight` (the gravitational
//! acceleration [m/s^2]), first F += m g: the last term of the force, added in the same pass.
inline void half_kick(ParticleState& s, double dt, std::size_t begin, std::size_t end,
                      const double* weight = nullptr) {
    const double h = 0.5 * dt;
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    const double* t = s.torque.data();
    const double* mass = s.mass.data();
    const double* inv_mass = s.inv_mass.data();
    const double* inv_inertia = s.inv_inertia.data();
    const bool add = weight != nullptr;
    const double g[3] = {add ? weight[0] : 0.0, add ? weight[1] : 0.0, add ? weight[2] : 0.0};
#pragma omp simd
    for (std::size_t i = begin; i < end; ++i) {
        const double a = h * inv_mass[i], b = h * inv_inertia[i];
        for (int k = 0; k < 3; ++k) {
            if (add) f[3 * i + k] += mass[i] * g[k];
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
    // Branch-free sweep; the rare cases (a wrap, a non-finite value) are found afterwards.
    const double half = 0.5 * axis.length;
    double poison = 0.0;  // becomes NaN if any position is not finite
    bool any_wrap = false;
#pragma omp simd reduction(+ : poison) reduction(|| : any_wrap)
    for (std::size_t i = begin; i < end; ++i) {
        for (int k = 0; k < 3; ++k) x[3 * i + k] += dt * v[3 * i + k];
        poison += 0.0 * (x[3 * i] + x[3 * i + 1] + x[3 * i + 2]);
        any_wrap = any_wrap || x[3 * i + 2] >= half || x[3 * i + 2] < -half;
    }
    if (any_wrap && axis.periodic)
        for (std::size_t i = begin; i < end; ++i) axis.wrap(x[3 * i + 2], s.image[i]);
    if (poison == 0.0) return -1;
    for (std::size_t i = begin; i < end; ++i)
        if (!std::isfinite(x[3 * i] + x[3 * i + 1] + x[3 * i + 2])) return static_cast<long>(i);
    return -1;
}

}  // namespace tumbler
