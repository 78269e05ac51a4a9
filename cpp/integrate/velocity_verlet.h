#pragma once
//! Velocity Verlet for translation and rotation of spheres (isotropic inertia, so the angular
//! update needs no orientation). Forces are evaluated with the half-step velocities. Each
//! function works on a range of particles, so that threads can share the work without races.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "boundary/periodic_axis.h"
#include "core/particle_state.h"
#include "core/simd.h"

namespace tumbler {

#ifdef TUMBLER_AVX2
namespace detail {
//! Four particles' factors f spread over the lanes of their 12 components, which fill three
//! registers: [f0 f0 f0 f1] [f1 f1 f2 f2] [f2 f3 f3 f3]. A loop over particles with a factor
//! per particle is otherwise vectorised by GCC with a shuffle per component and array.
inline void spread_over_components(__m256d f, __m256d out[3]) {
    out[0] = _mm256_permute4x64_pd(f, _MM_SHUFFLE(1, 0, 0, 0));
    out[1] = _mm256_permute4x64_pd(f, _MM_SHUFFLE(2, 2, 1, 1));
    out[2] = _mm256_permute4x64_pd(f, _MM_SHUFFLE(3, 3, 3, 2));
}
//! |v|^2 of four particles from the squares of their 12 velocity components (three registers,
//! laid out as for spread_over_components): the larger of particles 0 and 2 in the first lane,
//! of 1 and 3 in the second. (Summed in another order than the scalar loop for 1 and 3: a
//! bound for the displacement check, to within rounding.)
inline __m128d speeds_squared(const __m256d sq[3]) {
    const __m128d x0y0 = _mm256_castpd256_pd128(sq[0]), z0x1 = _mm256_extractf128_pd(sq[0], 1);
    const __m128d y1z1 = _mm256_castpd256_pd128(sq[1]), x2y2 = _mm256_extractf128_pd(sq[1], 1);
    const __m128d z2x3 = _mm256_castpd256_pd128(sq[2]), y3z3 = _mm256_extractf128_pd(sq[2], 1);
    // hadd: [x0 + y0, y1 + z1]; adding [z0, x1] completes |v0|^2 and |v1|^2.
    const __m128d v01 = _mm_add_pd(_mm_hadd_pd(x0y0, y1z1), z0x1);
    const __m128d v23 = _mm_add_pd(_mm_hadd_pd(x2y2, y3z3), z2x3);
    return _mm_max_pd(v01, v23);
}
}  // namespace detail
#endif

//! The end of a force evaluation for particles [begin, end): F += m g, the last term of the
//! force (g: gravitational acceleration [m/s^2]); then, with kKick, the second half kick
//! v += dt/2 F/m, w += dt/2 tau/I, in the same pass. (Once per run of steps: the steps in
//! between end in kick_and_drift<true>.)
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
//! beds stream from memory, and each pass costs. With kEndPreviousStep, the same pass first
//! ends the previous step as add_weight_and_half_kick<true> does, with the same operations in
//! the same order. Returns the first index whose position is not finite, or -1, and sets
//! fastest2 to the largest |v|^2 of the drift [m^2/s^2] (a bound on how far any particle
//! moved: the neighbour list's displacement check uses it).
template <bool kEndPreviousStep = false>
inline long kick_and_drift(ParticleState& s, const double* g, double dt, const Axis& axis,
                           std::size_t begin, std::size_t end, double& fastest2) {
    const double h = 0.5 * dt;
    double* x = s.position.data();
    double* v = s.velocity.data();
    double* w = s.angular_velocity.data();
    double* f = s.force.data();
    double* t = s.torque.data();
    const double* mass = s.mass.data();
    const double* inv_mass = s.inv_mass.data();
    const double* inv_inertia = s.inv_inertia.data();
    const double gravity[3] = {g[0], g[1], g[2]};
    double speed2 = 0.0;  // the largest |v|^2 of the drift
    // One particle, as the vectorised loop does it for four.
    const auto kick_one = [&](std::size_t i) {
        const double a = h * inv_mass[i], b = h * inv_inertia[i];
        for (int k = 0; k < 3; ++k) {
            const std::size_t q = 3 * i + k;
            if constexpr (kEndPreviousStep) {
                f[q] += mass[i] * gravity[k];
                v[q] += a * f[q];
                w[q] += b * t[q];
            }
            const double vq = v[q] + a * f[q];
            v[q] = vq;
            x[q] += dt * vq;
            w[q] += b * t[q];
            f[q] = t[q] = 0.0;
        }
        const double v2 =
            v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2];
        speed2 = v2 > speed2 ? v2 : speed2;
    };
    // Blocks small enough for the second, checking loop to find them in the L1 cache; both
    // loops are branch-free, and the rare cases (a wrap, a non-finite value) come afterwards.
    const double half = 0.5 * axis.length;
    std::int64_t nonfinite = 0;  // non-finite positions (x - x is 0 unless x is inf or NaN)
    std::int64_t wraps = 0;      // particles past either end of the axis
#ifdef TUMBLER_AVX2
    __m128d fastest_pairs = _mm_setzero_pd();  // the largest |v|^2 of even and odd particles
#endif
    constexpr std::size_t kBlock = 512;
    for (std::size_t first = begin; first < end; first += kBlock) {
        const std::size_t last = first + kBlock < end ? first + kBlock : end;
        std::size_t i = first;  // the next particle to kick
#ifdef TUMBLER_AVX2
        const __m256d half_dt = _mm256_set1_pd(h), step = _mm256_set1_pd(dt);
        const __m256d zeros = _mm256_setzero_pd();
        // g over the components of four particles: [gx gy gz gx] [gy gz gx gy] [gz gx gy gz]
        const __m256d g_lanes[3] = {_mm256_setr_pd(g[0], g[1], g[2], g[0]),
                                    _mm256_setr_pd(g[1], g[2], g[0], g[1]),
                                    _mm256_setr_pd(g[2], g[0], g[1], g[2])};
        for (; i + 4 <= last; i += 4) {
            __m256d a[3], b[3], m[3];
            detail::spread_over_components(_mm256_mul_pd(half_dt, _mm256_loadu_pd(inv_mass + i)),
                                           a);
            detail::spread_over_components(_mm256_mul_pd(half_dt, _mm256_loadu_pd(inv_inertia + i)),
                                           b);
            if constexpr (kEndPreviousStep)
                detail::spread_over_components(_mm256_loadu_pd(mass + i), m);
            __m256d v_squared[3];
            for (int k = 0; k < 3; ++k) {
                const std::size_t q = 3 * i + 4 * static_cast<std::size_t>(k);
                __m256d fq = _mm256_loadu_pd(f + q), vq = _mm256_loadu_pd(v + q);
                __m256d wq = _mm256_loadu_pd(w + q);
                const __m256d tq = _mm256_loadu_pd(t + q);
                if constexpr (kEndPreviousStep) {
                    fq = _mm256_add_pd(fq, _mm256_mul_pd(m[k], g_lanes[k]));
                    vq = _mm256_add_pd(vq, _mm256_mul_pd(a[k], fq));
                    wq = _mm256_add_pd(wq, _mm256_mul_pd(b[k], tq));
                }
                vq = _mm256_add_pd(vq, _mm256_mul_pd(a[k], fq));
                v_squared[k] = _mm256_mul_pd(vq, vq);
                _mm256_storeu_pd(v + q, vq);
                _mm256_storeu_pd(x + q,
                                 _mm256_add_pd(_mm256_loadu_pd(x + q), _mm256_mul_pd(step, vq)));
                _mm256_storeu_pd(w + q, _mm256_add_pd(wq, _mm256_mul_pd(b[k], tq)));
                _mm256_storeu_pd(f + q, zeros);
                _mm256_storeu_pd(t + q, zeros);
            }
            fastest_pairs = _mm_max_pd(fastest_pairs, detail::speeds_squared(v_squared));
        }
#endif
        for (; i < last; ++i) kick_one(i);
        for (std::size_t k = first; k < last; ++k) {
            const double zero = (x[3 * k] - x[3 * k]) + (x[3 * k + 1] - x[3 * k + 1]) +
                                (x[3 * k + 2] - x[3 * k + 2]);
            nonfinite += zero != 0.0 ? 1 : 0;
            wraps += x[3 * k + 2] >= half ? 1 : 0;
            wraps += x[3 * k + 2] < -half ? 1 : 0;
        }
    }
#ifdef TUMBLER_AVX2
    double lanes[2];
    _mm_storeu_pd(lanes, fastest_pairs);
    speed2 = std::max(speed2, std::max(lanes[0], lanes[1]));
#endif
    fastest2 = speed2;
    if (wraps > 0 && axis.periodic)
        for (std::size_t i = begin; i < end; ++i) axis.wrap(x[3 * i + 2], s.image[i]);
    if (nonfinite == 0) return -1;
    for (std::size_t i = begin; i < end; ++i)
        if (!std::isfinite(x[3 * i] + x[3 * i + 1] + x[3 * i + 2])) return static_cast<long>(i);
    return -1;
}

}  // namespace tumbler
