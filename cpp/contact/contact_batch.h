#pragma once
//! Particle-particle contacts evaluated as a batch: the contacts found in a sweep of the Verlet
//! list are laid out as structure-of-arrays and the composed law (spring-dashpot + viscous
//! Coulomb + rolling resistance) runs over them in one branch-light loop that the compiler
//! vectorises. The sub-laws are the same inline functions the wall contacts use.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "contact/normal_force.h"
#include "contact/rolling_resistance.h"
#include "contact/tangential_force.h"
#include "core/shared_array.h"

namespace tumbler {

struct ContactBatch {
    // Inputs, one entry per touching pair (i < j), filled by the list sweep.
    AlignedVector<std::int32_t> i, j, pair;  // particle indices and Verlet pair index
    AlignedVector<double> dx, dy, dz;        // r_i - r_j, minimum image [m]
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
        for (auto* a : {&dx, &dy, &dz, &fx, &fy, &fz, &tix, &tiy, &tiz, &tjx, &tjy, &tjz})
            a->resize(n);
    }
};

//! |r_i - r_j| [m]. The law and the blow-up report (which recomputes the overlap rather than
//! have the law store it for every contact) share it, so they agree to the last bit.
inline double centre_distance(double dx, double dy, double dz) {
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

//! Per-pair coefficients, indexed by Verlet pair, and the tangential damping, which is either
//! one value for all pairs or a multiple of each pair's gamma_n (no third table to stream).
struct PairTables {
    const double* gamma_n;      //!< [kg/s]
    const double* inertia_eff;  //!< [kg m^2]
    double gamma_s;             //!< [kg/s]; < 0: -gamma_s x the pair's gamma_n
};

namespace detail {
//! evaluate_particle_contacts, with gamma_s either -t.gamma_s x each pair's gamma_n or t.gamma_s.
template <bool kGammaSIsGammaN>
inline double evaluate_contacts(ContactBatch& b, std::size_t count, const double* v,
                                const double* w, const double* radius, const PairTables& t,
                                double k_n, double mu, double r0, double dt, double overlap_limit) {
    const std::int32_t* bi = b.i.data();
    const std::int32_t* bj = b.j.data();
    const std::int32_t* bp = b.pair.data();
    const double *dx = b.dx.data(), *dy = b.dy.data(), *dz = b.dz.data();
    double *fx = b.fx.data(), *fy = b.fy.data(), *fz = b.fz.data();
    double *tix = b.tix.data(), *tiy = b.tiy.data(), *tiz = b.tiz.data();
    double *tjx = b.tjx.data(), *tjy = b.tjy.data(), *tjz = b.tjz.data();
    const double inv_dt = 1.0 / dt;
    double worst_excess = 0.0;
#pragma omp simd reduction(max : worst_excess)
    for (std::size_t k = 0; k < count; ++k) {
        const std::int32_t i = bi[k], j = bj[k], p = bp[k];
        const double ri = radius[i], rj = radius[j];
        const double dist = centre_distance(dx[k], dy[k], dz[k]);
        const double inv = 1.0 / dist;
        const double nx = dx[k] * inv, ny = dy[k] * inv, nz = dz[k] * inv;
        const double overlap = ri + rj - dist;
        const double excess = overlap - overlap_limit * std::min(ri, rj);
        worst_excess = excess > worst_excess ? excess : worst_excess;
        // Velocity of i's surface relative to j's at the contact: v_i - v_j - (R_i w_i + R_j w_j) x
        // n
        const double sx = ri * w[3 * i] + rj * w[3 * j];
        const double sy = ri * w[3 * i + 1] + rj * w[3 * j + 1];
        const double sz = ri * w[3 * i + 2] + rj * w[3 * j + 2];
        const double vx = v[3 * i] - v[3 * j] - (sy * nz - sz * ny);
        const double vy = v[3 * i + 1] - v[3 * j + 1] - (sz * nx - sx * nz);
        const double vz = v[3 * i + 2] - v[3 * j + 2] - (sx * ny - sy * nx);
        const double vn = vx * nx + vy * ny + vz * nz;
        const double gamma_n = t.gamma_n[p];
        const double f_n = normal_force(k_n, gamma_n, overlap, vn);
        // Tangential: viscous friction capped by Coulomb (paper eq. 2).
        const double tx = vx - vn * nx, ty = vy - vn * ny, tz = vz - vn * nz;
        const double ft =
            viscous_coulomb_factor(tx * tx + ty * ty + tz * tz,
                                   kGammaSIsGammaN ? -t.gamma_s * gamma_n : t.gamma_s, mu * f_n);
        const double ftx = ft * tx, fty = ft * ty, ftz = ft * tz;
        // Rolling resistance on the relative angular velocity perpendicular to n.
        const double wx = w[3 * i] - w[3 * j], wy = w[3 * i + 1] - w[3 * j + 1];
        const double wz = w[3 * i + 2] - w[3 * j + 2];
        const double wn = wx * nx + wy * ny + wz * nz;
        const double ux = wx - wn * nx, uy = wy - wn * ny, uz = wz - wn * nz;
#ifdef TUMBLER_MUTANT_NO_PAIR_ROLLING  // mutation check only (tests/mutation_check.py)
        const double fr = 0.0 * rolling_resistance_factor(ux * ux + uy * uy + uz * uz, r0 * f_n,
                                                          t.inertia_eff[p] * inv_dt);
#else
        const double fr = rolling_resistance_factor(ux * ux + uy * uy + uz * uz, r0 * f_n,
                                                    t.inertia_eff[p] * inv_dt);
#endif
        fx[k] = f_n * nx + ftx;
        fy[k] = f_n * ny + fty;
        fz[k] = f_n * nz + ftz;
        // The tangential force acts at -R_i n on i and, reversed, at +R_j n on j.
#ifdef TUMBLER_MUTANT_TANGENTIAL_AT_CENTRE  // mutation check only: no lever arm
        const double cx = 0.0 * ftx, cy = 0.0 * fty, cz = 0.0 * ftz;
#else
        const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
#endif
        tix[k] = -ri * cx + fr * ux;
        tiy[k] = -ri * cy + fr * uy;
        tiz[k] = -ri * cz + fr * uz;
        tjx[k] = -rj * cx - fr * ux;
        tjy[k] = -rj * cy - fr * uy;
        tjz[k] = -rj * cz - fr * uz;
    }
    return worst_excess;
}
}  // namespace detail

//! Evaluate contacts [0, count). v, w: (N, 3) velocities [m/s] and angular velocities
//! [rad/s]; radius: (N,) [m]. Returns the largest overlap - overlap_limit x smaller radius
//! [m] if positive, else 0: a contact past the blow-up limit.
inline double evaluate_particle_contacts(ContactBatch& b, std::size_t count, const double* v,
                                         const double* w, const double* radius, const PairTables& t,
                                         double k_n, double mu, double r0, double dt,
                                         double overlap_limit) {
    if (t.gamma_s < 0.0)
        return detail::evaluate_contacts<true>(b, count, v, w, radius, t, k_n, mu, r0, dt,
                                               overlap_limit);
    return detail::evaluate_contacts<false>(b, count, v, w, radius, t, k_n, mu, r0, dt,
                                            overlap_limit);
}

}  // namespace tumbler
