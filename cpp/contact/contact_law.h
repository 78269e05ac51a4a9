#pragma once
//! The contact-law plug-in point: one templated loop runs a law over a batch of contacts,
//! particle pairs (ContactBatch) or particle-wall contacts (WallContactBatch).
//!
//! A law is one type (after LAMMPS GRANULAR's normal/tangential/rolling sub-models and
//! HOOMD-blue's evaluator structs): it owns its parameters and provides, all inline and on
//! scalars, so that the loop vectorises and no call is virtual:
//!   - `Coefficients`: what one contact needs beyond its kinematics;
//!   - `kPairTables`, `pair_coefficients(mass, radius, i, j, p, tables)`: per-pair tables filled
//!     at each Verlet list rebuild (square roots and divisions paid once per rebuild);
//!     `pair(tables, p)`: a pair's Coefficients from them;
//!   - `wall_coefficients(batch, count, mass, radius)`: the same for the wall batch, per contact;
//!     `wall(batch, k)`: a wall contact's Coefficients;
//!   - `normal_force(c, overlap, v_n)`: magnitude of the repulsive normal force [N];
//!   - `normal_damping(c, overlap)`: the normal dashpot coefficient [kg/s] (a tangential damping
//!     given as a multiple of it reads it);
//!   - `wall_spring(c, overlap)`: stiffness of the wall's static-friction spring [N/m];
//!   - `contact_time(scales)`: the shortest contact duration, for the automatic dt;
//!   - `pair_energy`, `wall_energy`: elastic energies (diagnostics, not the step loop).
//! The rolling resistance (rolling_resistance.h) is the same for every law: r0 |F_n|.
//!
//! Adding a law = writing one such type (contact/linear_law.h is the template to copy), one
//! value of ContactLaw (core/contact_params.h) and one case in ContactModel::with_law
//! (contact/contact_model.h).
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "contact/contact_batch.h"
#include "contact/rolling_resistance.h"
#include "contact/tangential_force.h"
#include "contact/wall_contact_batch.h"

namespace tumbler {

//! What the batch loop knows of one contact: the unit normal (towards the first body), the
//! overlap [m], the velocity of the first body's surface relative to the second's at the
//! contact point [m/s] and the relative angular velocity [rad/s]; excess: the overlap past the
//! blow-up limit [m] (pairs; walls report theirs in their scatter and set 0).
struct ContactKinematics {
    double nx, ny, nz, overlap, vx, vy, vz, wx, wy, wz, excess;
};

// --- tangential sub-models: the loop's template parameter -----------------------------------

//! Viscous friction capped by Coulomb (paper eq. 2), between particles: no history. gamma_s >= 0
//! is one value; kRatio: -gamma_s x the contact's normal damping.
template <bool kRatio>
struct ViscousCoulomb {
    double gamma_s;  //!< [kg/s], or minus the ratio
    double mu;
    template <class Law>
    void operator()(const Law& law, const typename Law::Coefficients& c, std::size_t,
                    const ContactKinematics& q, double tx, double ty, double tz, double f_n,
                    double& fx, double& fy, double& fz) const {
        const double g = kRatio ? -gamma_s * law.normal_damping(c, q.overlap) : gamma_s;
        const double ft = viscous_coulomb_factor(tx * tx + ty * ty + tz * tz, g, mu * f_n);
        fx = ft * tx;
        fy = ft * ty;
        fz = ft * tz;
    }
};

//! Static-friction spring with history, truncated at Coulomb (paper eq. 3; Mindlin's when the
//! law's spring stiffens with the overlap), at the walls: one history slot per contact of the
//! batch, read and written in place.
struct StaticSpring {
    double *sx, *sy, *sz;  //!< the batch's springs [m]
    double dt;             //!< [s]
    double mu;
    template <class Law>
    void operator()(const Law& law, const typename Law::Coefficients& c, std::size_t k,
                    const ContactKinematics& q, double tx, double ty, double tz, double f_n,
                    double& fx, double& fy, double& fz) const {
        static_friction_spring(sx[k], sy[k], sz[k], q.nx, q.ny, q.nz, tx, ty, tz, dt,
                               law.wall_spring(c, q.overlap), mu * f_n, fx, fy, fz);
    }
};

// --- the two kinds of batch, as the loop sees them -------------------------------------------

//! Particle pairs (i < j): kinematics from the separations and the particles' velocities; the
//! force on i (j gets minus it) and both torques out. Tracks the largest overlap past the
//! blow-up limit.
struct PairContacts {
    const std::int32_t *bi, *bj, *bp;
    const double *dx, *dy, *dz, *v, *w, *radius, *inertia_eff;
    double *fx, *fy, *fz, *tix, *tiy, *tiz, *tjx, *tjy, *tjz;
    double inv_dt, overlap_limit;

    PairContacts(ContactBatch& b, const double* v_, const double* w_, const double* radius_,
                 const double* inertia_eff_, double dt, double overlap_limit_)
        : bi(b.i.data()),
          bj(b.j.data()),
          bp(b.pair.data()),
          dx(b.dx.data()),
          dy(b.dy.data()),
          dz(b.dz.data()),
          v(v_),
          w(w_),
          radius(radius_),
          inertia_eff(inertia_eff_),
          fx(b.fx.data()),
          fy(b.fy.data()),
          fz(b.fz.data()),
          tix(b.tix.data()),
          tiy(b.tiy.data()),
          tiz(b.tiz.data()),
          tjx(b.tjx.data()),
          tjy(b.tjy.data()),
          tjz(b.tjz.data()),
          inv_dt(1.0 / dt),
          overlap_limit(overlap_limit_) {}

    ContactKinematics kinematics(std::size_t k) const {
        const std::int32_t i = bi[k], j = bj[k];
        const double ri = radius[i], rj = radius[j];
        const double dist = centre_distance(dx[k], dy[k], dz[k]);
        const double inv = 1.0 / dist;
        const double nx = dx[k] * inv, ny = dy[k] * inv, nz = dz[k] * inv;
        const double overlap = ri + rj - dist;
        // v_i - v_j - (R_i w_i + R_j w_j) x n
        const double sx = ri * w[3 * i] + rj * w[3 * j];
        const double sy = ri * w[3 * i + 1] + rj * w[3 * j + 1];
        const double sz = ri * w[3 * i + 2] + rj * w[3 * j + 2];
        return {nx,
                ny,
                nz,
                overlap,
                v[3 * i] - v[3 * j] - (sy * nz - sz * ny),
                v[3 * i + 1] - v[3 * j + 1] - (sz * nx - sx * nz),
                v[3 * i + 2] - v[3 * j + 2] - (sx * ny - sy * nx),
                w[3 * i] - w[3 * j],
                w[3 * i + 1] - w[3 * j + 1],
                w[3 * i + 2] - w[3 * j + 2],
                overlap - overlap_limit * std::min(ri, rj)};
    }
    template <class Law>
    typename Law::Coefficients coefficients(const Law& law, const double* const* tables,
                                            std::size_t k) const {
        return law.pair(tables, bp[k]);
    }
    //! I_eff / dt: stops the relative rolling in one step.
    double stop_rate(std::size_t k) const { return inertia_eff[bp[k]] * inv_dt; }
    void store(std::size_t k, const ContactKinematics& q, double f_n, double ftx, double fty,
               double ftz, double fr, double ux, double uy, double uz) const {
#ifdef TUMBLER_MUTANT_NO_PAIR_ROLLING  // mutation check only (tests/mutation_check.py)
        fr = 0.0 * fr;
#endif
        const double ri = radius[bi[k]], rj = radius[bj[k]];
        fx[k] = f_n * q.nx + ftx;
        fy[k] = f_n * q.ny + fty;
        fz[k] = f_n * q.nz + ftz;
        // The tangential force acts at -R_i n on i and, reversed, at +R_j n on j.
#ifdef TUMBLER_MUTANT_TANGENTIAL_AT_CENTRE  // mutation check only: no lever arm
        const double cx = 0.0 * ftx, cy = 0.0 * fty, cz = 0.0 * ftz;
#else
        const double cx = q.ny * ftz - q.nz * fty, cy = q.nz * ftx - q.nx * ftz,
                     cz = q.nx * fty - q.ny * ftx;
#endif
        tix[k] = -ri * cx + fr * ux;
        tiy[k] = -ri * cy + fr * uy;
        tiz[k] = -ri * cz + fr * uz;
        tjx[k] = -rj * cx - fr * ux;
        tjy[k] = -rj * cy - fr * uy;
        tjz[k] = -rj * cz - fr * uz;
    }
};

//! Particle-wall contacts: the wall (boundary/cylinder_wall.h) has written the kinematics; the
//! force and torque on the particle out. A wall is a body of infinite mass and radius.
struct WallContacts {
    const std::int32_t* index;
    const double *nx, *ny, *nz, *overlap, *vx, *vy, *vz, *wx, *wy, *wz, *stop, *radius;
    const WallContactBatch* batch;
    double *fx, *fy, *fz, *tx, *ty, *tz;

    WallContacts(WallContactBatch& b, const double* radius_)
        : index(b.index.data()),
          nx(b.nx.data()),
          ny(b.ny.data()),
          nz(b.nz.data()),
          overlap(b.overlap.data()),
          vx(b.vx.data()),
          vy(b.vy.data()),
          vz(b.vz.data()),
          wx(b.wx.data()),
          wy(b.wy.data()),
          wz(b.wz.data()),
          stop(b.stop_rate.data()),
          radius(radius_),
          batch(&b),
          fx(b.fx.data()),
          fy(b.fy.data()),
          fz(b.fz.data()),
          tx(b.tx.data()),
          ty(b.ty.data()),
          tz(b.tz.data()) {}

    ContactKinematics kinematics(std::size_t k) const {
        return {nx[k], ny[k], nz[k], overlap[k], vx[k], vy[k], vz[k], wx[k], wy[k], wz[k], 0.0};
    }
    template <class Law>
    typename Law::Coefficients coefficients(const Law& law, const double* const*,
                                            std::size_t k) const {
        return law.wall(*batch, k);
    }
    //! The wall's inertia is infinite: the particle's own I / dt caps the rolling resistance.
    double stop_rate(std::size_t k) const { return stop[k]; }
    void store(std::size_t k, const ContactKinematics& q, double f_n, double ftx, double fty,
               double ftz, double fr, double ux, double uy, double uz) const {
        fx[k] = f_n * q.nx + ftx;
        fy[k] = f_n * q.ny + fty;
        fz[k] = f_n * q.nz + ftz;
        // The tangential force acts at -R n from the centre.
#ifdef TUMBLER_MUTANT_TANGENTIAL_AT_CENTRE  // mutation check only: no lever arm
        const double r = 0.0 * radius[index[k]];
#else
        const double r = radius[index[k]];
#endif
        tx[k] = -r * (q.ny * ftz - q.nz * fty) + fr * ux;
        ty[k] = -r * (q.nz * ftx - q.nx * ftz) + fr * uy;
        tz[k] = -r * (q.nx * fty - q.ny * ftx) + fr * uz;
    }
};

//! The one batch loop: normal force of `law`, the tangential sub-model, rolling resistance,
//! over contacts [0, count) of `contacts` (PairContacts or WallContacts), in one `omp simd`
//! loop. tables: the law's per-pair tables (pairs only). Returns the largest overlap - limit x
//! smaller radius [m] if positive, else 0 (pairs; walls report their overlaps in the scatter).
template <class Law, class Tangential, class Contacts>
inline double run_contact_law(const Law& law, const Tangential& tangential,
                              const Contacts& contacts, const double* const* tables,
                              std::size_t count, double r0) {
    double worst_excess = 0.0;
#pragma omp simd reduction(max : worst_excess)
    for (std::size_t k = 0; k < count; ++k) {
        const ContactKinematics q = contacts.kinematics(k);
        worst_excess = q.excess > worst_excess ? q.excess : worst_excess;
        const typename Law::Coefficients c = contacts.coefficients(law, tables, k);
        const double vn = q.vx * q.nx + q.vy * q.ny + q.vz * q.nz;
        const double f_n = law.normal_force(c, q.overlap, vn);
        double ftx, fty, ftz;
        tangential(law, c, k, q, q.vx - vn * q.nx, q.vy - vn * q.ny, q.vz - vn * q.nz, f_n, ftx,
                   fty, ftz);
        // Rolling resistance on the relative angular velocity perpendicular to n.
        const double wn = q.wx * q.nx + q.wy * q.ny + q.wz * q.nz;
        const double ux = q.wx - wn * q.nx, uy = q.wy - wn * q.ny, uz = q.wz - wn * q.nz;
        const double fr =
            rolling_resistance_factor(ux * ux + uy * uy + uz * uz, r0 * f_n, contacts.stop_rate(k));
        contacts.store(k, q, f_n, ftx, fty, ftz, fr, ux, uy, uz);
    }
    return worst_excess;
}

}  // namespace tumbler
