#pragma once
//! Velocity Verlet for translation and rotation of spheres (isotropic inertia, so the angular
//! update needs no orientation). Forces are evaluated with the half-step velocities. Each
//! function works on a range of particles, so that threads can share the work without races.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "boundary/periodic_axis.h"
#include "core/particle_state.h"

namespace tumbler {

//! Per-component kick coefficients, (N, 3) each: the kick loops then run over flat arrays of
//! 3N doubles with unit stride (per-particle factors make the compiler shuffle lanes). Kept
//! by the engine: refreshed before each run of steps and after a sort.
struct KickCoefficients {
    AlignedVector<double> a;       //!< dt/2 / m [s/kg]
    AlignedVector<double> b;       //!< dt/2 / I [s/(kg m^2)]
    AlignedVector<double> weight;  //!< m g [N]

    void update(const ParticleState& s, const double* g, double dt) {
        const double h = 0.5 * dt;
        for (auto* c : {&a, &b, &weight}) c->resize(3 * s.n);
        for (std::size_t i = 0; i < s.n; ++i)
            for (int k = 0; k < 3; ++k) {
                a[3 * i + k] = h * s.inv_mass[i];
                b[3 * i + k] = h * s.inv_inertia[i];
                weight[3 * i + k] = s.mass[i] * g[k];
            }
    }
};

//! The end of a force evaluation for particles [begin, end): F += m g, the last term of the
//! force; then, with kKick, the second half kick v += dt/2 F/m, w += dt/2 tau/I, in the same
//! pass.
template <bool kKick>
inline void add_weight_and_half_kick(ParticleState& s, const KickCoefficients& c, std::size_t begin,
                                     std::size_t end) {
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    const double* t = s.torque.data();
    const double *a = c.a.data(), *b = c.b.data(), *weight = c.weight.data();
#pragma omp simd
    for (std::size_t q = 3 * begin; q < 3 * end; ++q) {
        f[q] += weight[q];
        if constexpr (kKick) {  // a compile-time choice, so that the loop vectorises
            v[q] += a[q] * f[q];
            w[q] += b[q] * t[q];
        }
    }
}

//! The first half of a step for particles [begin, end): v += dt/2 F/m, w += dt/2 tau/I, then
//! x += dt v, wrapped along a periodic axis. F and tau are zeroed once used, ready for the
//! next force evaluation to accumulate into. One pass over the particles: the arrays of large
//! beds stream from memory, and each pass costs. With kEndPreviousStep, the same pass first
//! ends the previous step as add_weight_and_half_kick<true> does, with the same operations in
//! the same order. Returns the first index whose position is not finite, or -1.
template <bool kEndPreviousStep = false>
inline long kick_and_drift(ParticleState& s, const KickCoefficients& c, double dt, const Axis& axis,
                           std::size_t begin, std::size_t end) {
    double* x = s.position.data();
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    double* t = s.torque.data();
    const double *a = c.a.data(), *b = c.b.data(), *weight = c.weight.data();
    // Blocks small enough for the second, checking loop to find them in the L1 cache; both
    // loops are branch-free, and the rare cases (a wrap, a non-finite value) come afterwards.
    const double half = 0.5 * axis.length;
    std::int64_t nonfinite = 0;  // non-finite positions (x - x is 0 unless x is inf or NaN)
    std::int64_t wraps = 0;      // particles past either end of the axis
    constexpr std::size_t kBlock = 512;
    for (std::size_t first = begin; first < end; first += kBlock) {
        const std::size_t last = first + kBlock < end ? first + kBlock : end;
#pragma omp simd
        for (std::size_t q = 3 * first; q < 3 * last; ++q) {
            if constexpr (kEndPreviousStep) {
                f[q] += weight[q];
                v[q] += a[q] * f[q];
                w[q] += b[q] * t[q];
            }
            const double vq = v[q] + a[q] * f[q];
            v[q] = vq;
            x[q] += dt * vq;
            w[q] += b[q] * t[q];
            f[q] = t[q] = 0.0;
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
