#pragma once
//! The contact-law plug-in point: one templated loop runs a law over a batch of contacts,
//! particle pairs (ContactBatch) or particle-wall contacts (WallContactBatch).
//!
//! A law is one type (after LAMMPS GRANULAR's normal/tangential/rolling sub-models and
//! HOOMD-blue's evaluator structs): it owns its parameters and provides, all inline and on
//! scalars, so that the loop vectorises and no call is virtual:
//!   - per-contact coefficients c0, c1, c2 (what one contact needs beyond its kinematics; a law
//!     uses as many as it needs): `kPairTables` per-pair tables filled by
//!     `pair_coefficients(particles, i, j, p, tables)` at each Verlet list rebuild (square
//!     roots and divisions paid once per rebuild), and `kWallCoefficients` per wall contact
//!     filled by `wall_coefficients(batch, count, particles, wall_material)` into batch.c0, c1,
//!     c2 (particles: ParticleMaterials, the masses, radii and material ids);
//!   - `kTabled`: the law type for a pair table whose pairs of materials differ
//!     (core/materials.h). One material, its elastic constants are members of the law, as they
//!     always were; tabled, they travel in the per-contact coefficients, looked up by the
//!     materials once per rebuild (pairs) or per wall contact, and the loop reads mu and r0 per
//!     contact (FrictionAndAdhesion). Each law is written once, as a template on kTabled;
//!   - `normal_force(c0, c1, c2, overlap, v_n)`: magnitude of the repulsive normal force [N];
//!   - `normal_damping(c0, c1, c2, overlap)`: the normal dashpot coefficient [kg/s] (a
//!     tangential damping given as a multiple of it reads it);
//!   - `wall_spring(c0, c1, c2, overlap)`: stiffness of the wall's static-friction spring [N/m];
//!   - `kPairHistory`: whether particles carry a tangential spring between them (per Verlet pair,
//!     contact/pair_history.h); if so, `pair_spring(c0, c1, c2, overlap)` is its stiffness
//!     [N/m] from the pair tables, otherwise the pairs' friction is viscous (ViscousCoulomb)
//!     and nothing of the history is compiled into the law's loop;
//!   - `contact_time(scales)`: the shortest contact duration, for the automatic dt;
//!   - `pair_energy`, `wall_energy`: elastic energies (diagnostics, not the step loop).
//! The rolling resistance (rolling_resistance.h) is the same for every law: r0 |F_n|, on the
//! relative rolling velocity or, the paper's form, on each body's own spin (RollingLaw).
//! Everything in the loop is a scalar passed by value or a pointer into the batch: GCC
//! privatises a struct that is local to an `omp simd` loop body into memory, which kept the
//! loop scalar (2x slower) when the kinematics travelled as a struct.
//!
//! Adding a law = writing one such type, a template on kTabled (contact/linear_law.h is the one
//! to copy), one value of ContactLaw (core/contact_params.h) and one case in
//! ContactModel::with_law (contact/contact_model.h).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "contact/contact_batch.h"
#include "contact/rolling_resistance.h"
#include "contact/tangential_force.h"
#include "contact/wall_contact_batch.h"

namespace tumbler {

// --- tangential sub-models: the loop's template parameter -----------------------------------

//! Viscous friction capped by Coulomb (paper eq. 2), between particles: no history. gamma_s >= 0
//! is one value; kRatio: -gamma_s x the contact's normal damping.
//! The sub-models receive the contact's Coulomb limit mu |F_n| [N] (mu: the pair of materials').
template <bool kRatio>
struct ViscousCoulomb {
    double gamma_s;  //!< [kg/s], or minus the ratio
    template <class Law>
    void operator()(const Law& law, double c0, double c1, double c2, std::size_t, double, double,
                    double, double overlap, double tx, double ty, double tz, double coulomb,
                    double& fx, double& fy, double& fz) const {
        const double g = kRatio ? -gamma_s * law.normal_damping(c0, c1, c2, overlap) : gamma_s;
        const double ft = viscous_coulomb_factor(tx * tx + ty * ty + tz * tz, g, coulomb);
        fx = ft * tx;
        fy = ft * ty;
        fz = ft * tz;
    }
};

//! Static-friction spring with history, truncated at Coulomb (paper eq. 3; Mindlin's when the
//! law's spring stiffens with the overlap): one history slot per contact of the batch, read and
//! written in place. At walls (kPairs false) the stiffness is the law's `wall_spring`, between
//! particles (a law with kPairHistory, the springs gathered from PairHistory) its
//! `pair_spring`.
template <bool kPairs>
struct StaticSpring {
    double *sx, *sy, *sz;  //!< the batch's springs [m]
    double dt;             //!< [s]
    template <class Law>
    void operator()(const Law& law, double c0, double c1, double c2, std::size_t k, double nx,
                    double ny, double nz, double overlap, double tx, double ty, double tz,
                    double coulomb, double& fx, double& fy, double& fz) const {
        double k_s;
        if constexpr (kPairs)
            k_s = law.pair_spring(c0, c1, c2, overlap);
        else
            k_s = law.wall_spring(c0, c1, c2, overlap);
        static_friction_spring(sx[k], sy[k], sz[k], nx, ny, nz, tx, ty, tz, dt, k_s, coulomb, fx,
                               fy, fz);
    }
};
using WallSpring = StaticSpring<false>;
using PairSpring = StaticSpring<true>;

// --- the one batch loop -----------------------------------------------------------------------

//! The rolling resistance the loop computes: on the relative rolling velocity
//! (RollingLaw::kRelative), on each body's own spin (RollingLaw::kOwnSpin), or none, when every
//! pair of materials and every wall has r0 = 0 (its torque would be zero: its square root,
//! division and two gathers per contact are saved).
enum RollingKernel : int { kRollRelative = 0, kRollOwnSpin = 1, kRollNone = 2 };

//! The particles' arrays the loop reads: (N, 3) velocities [m/s] (pairs) and angular
//! velocities [rad/s] (pairs; walls with the own-spin rolling law), (N,) radii [m] and inverse
//! moments of inertia [1/(kg m^2)] (pairs with the own-spin rolling law).
struct ParticleArrays {
    const double *v, *w, *radius, *inv_inertia;
};

//! The Coulomb coefficient and the rolling-resistance length [m] of a batch's contacts: one
//! value each (one pair of materials), or (kTabled) one per contact, read at the contact's
//! Verlet pair (pairs) or at its place in the batch (walls); and with cohesion each
//! contact's pull-off force [N] (Cohesion::kDmt: 2 pi w R*), read at the same place.
struct FrictionAndAdhesion {
    double mu, r0;
    const double *mu_table = nullptr, *r0_table = nullptr, *pull_off_table = nullptr;
};

//! Normal force of `law`, the tangential sub-model, rolling resistance, over contacts
//! [0, count) of a batch in one `omp simd` loop. Batch: ContactBatch (particle pairs i < j:
//! kinematics from the separations, force on i, j gets minus it, torques on both; tables: the
//! law's per-pair tables, inertia_eff the pairs' effective rolling inertia) or WallContactBatch
//! (the wall has written the kinematics; force and torque on the particle; the wall is a body
//! of infinite mass and radius). Returns the largest overlap - overlap_limit x smaller radius
//! [m] if positive, else 0 (pairs; walls report their overlaps in their scatter).
//! kRolling (RollingKernel): rolling resistance on each body's own spin (RollingLaw::kOwnSpin),
//! on the relative rolling velocity, or none (every r0 of the table is 0). kTabled: mu and r0 per
//! contact (friction's tables). kCohesive: the normal force is the law's repulsive force (the load
//! that Coulomb friction and rolling resistance see) minus the contact's pull-off force, and may
//! pull (Cohesion::kDmt).
// Not inlined: each instantiation is its own function, so that the inliner's budget goes to
// what the loop calls (inlined into ContactModel::evaluate_walls, the wall loops kept the
// static spring as a call, and a call keeps a loop scalar).
template <int kRolling, bool kTabled, bool kCohesive = false, class Law, class Tangential,
          class Batch>
[[gnu::noinline]] double run_contact_law(const Law& law, const Tangential& tangential, Batch& b,
                                         std::size_t count, const ParticleArrays& particles,
                                         const double* const* tables, const double* inertia_eff,
                                         const FrictionAndAdhesion& friction, double dt,
                                         double overlap_limit) {
    constexpr bool kPairs = std::is_same_v<Batch, ContactBatch>;
    constexpr bool kOwnSpin = kRolling == kRollOwnSpin;
    constexpr int kCoefficients = kPairs ? Law::kPairTables : Law::kWallCoefficients;
    const double* v = particles.v;
    const double* w = particles.w;
    const double* radius = particles.radius;
    const double* inv_inertia = particles.inv_inertia;
    // Inputs. Pairs: indices and separations; walls: the particle and the kinematics.
    const std::int32_t *bi = nullptr, *bj = nullptr, *bp = nullptr;
    const double *dx = nullptr, *dy = nullptr, *dz = nullptr;
    const double *bnx = nullptr, *bny = nullptr, *bnz = nullptr, *boverlap = nullptr;
    const double *bvx = nullptr, *bvy = nullptr, *bvz = nullptr;
    const double *bwx = nullptr, *bwy = nullptr, *bwz = nullptr, *stop = nullptr;
    const double *t0 = nullptr, *t1 = nullptr, *t2 = nullptr;  // coefficients
    // Outputs: force, torque on the first body (and, pairs, on the second).
    double *fx = b.fx.data(), *fy = b.fy.data(), *fz = b.fz.data();
    double *tix = nullptr, *tiy = nullptr, *tiz = nullptr;
    double *tjx = nullptr, *tjy = nullptr, *tjz = nullptr;
    if constexpr (kPairs) {
        bi = b.i.data();
        bj = b.j.data();
        bp = b.pair.data();
        dx = b.dx.data();
        dy = b.dy.data();
        dz = b.dz.data();
        t0 = tables[0];
        t1 = kCoefficients > 1 ? tables[1] : nullptr;
        t2 = kCoefficients > 2 ? tables[2] : nullptr;
        tix = b.tix.data();
        tiy = b.tiy.data();
        tiz = b.tiz.data();
        tjx = b.tjx.data();
        tjy = b.tjy.data();
        tjz = b.tjz.data();
    } else {
        bi = b.index.data();
        bnx = b.nx.data();
        bny = b.ny.data();
        bnz = b.nz.data();
        boverlap = b.overlap.data();
        bvx = b.vx.data();
        bvy = b.vy.data();
        bvz = b.vz.data();
        bwx = b.wx.data();
        bwy = b.wy.data();
        bwz = b.wz.data();
        stop = b.stop_rate.data();
        t0 = b.c0.data();
        t1 = b.c1.data();
        t2 = b.c2.data();
        tix = b.tx.data();
        tiy = b.ty.data();
        tiz = b.tz.data();
    }
    const double mu_one = friction.mu, r0_one = friction.r0;
    const double *mu_table = friction.mu_table, *r0_table = friction.r0_table;
    const double* pull_off = friction.pull_off_table;
    const double inv_dt = 1.0 / dt;
    // A local copy of the tangential sub-model: its pointers (the springs) are then loop
    // invariants. Read through the caller's reference they are reloaded at every contact (the
    // loop's stores might alias them), so the springs' stores look like a scatter, which AVX2
    // lacks: the whole loop then ran scalar (3x slower).
    const Tangential tangent = tangential;
    double worst_excess = 0.0;
#pragma omp simd reduction(max : worst_excess)
    for (std::size_t k = 0; k < count; ++k) {
        const std::int32_t i = bi[k];
        const double ri = radius[i];
        double nx, ny, nz, overlap, vx, vy, vz, wx, wy, wz, c0, c1 = 0.0, c2 = 0.0, stop_rate;
        double rj = 0.0;
        std::int32_t j = 0;
        std::size_t slot = k;  // where the contact's tables are: its Verlet pair, or k
        if constexpr (kPairs) {
            j = bj[k];
            const std::int32_t p = bp[k];
            slot = static_cast<std::size_t>(p);
            rj = radius[j];
            const double dist = centre_distance(dx[k], dy[k], dz[k]);
            const double inv = 1.0 / dist;
            nx = dx[k] * inv;
            ny = dy[k] * inv;
            nz = dz[k] * inv;
            overlap = ri + rj - dist;
            const double excess = overlap - overlap_limit * std::min(ri, rj);
            worst_excess = excess > worst_excess ? excess : worst_excess;
            // v_i - v_j - (R_i w_i + R_j w_j) x n
            const double sx = ri * w[3 * i] + rj * w[3 * j];
            const double sy = ri * w[3 * i + 1] + rj * w[3 * j + 1];
            const double sz = ri * w[3 * i + 2] + rj * w[3 * j + 2];
            vx = v[3 * i] - v[3 * j] - (sy * nz - sz * ny);
            vy = v[3 * i + 1] - v[3 * j + 1] - (sz * nx - sx * nz);
            vz = v[3 * i + 2] - v[3 * j + 2] - (sx * ny - sy * nx);
            wx = w[3 * i] - w[3 * j];
            wy = w[3 * i + 1] - w[3 * j + 1];
            wz = w[3 * i + 2] - w[3 * j + 2];
            c0 = t0[p];
            if constexpr (kCoefficients > 1) c1 = t1[p];
            if constexpr (kCoefficients > 2) c2 = t2[p];
            stop_rate = inertia_eff[p] * inv_dt;  // I_eff / dt stops the rolling in one step
        } else {
            nx = bnx[k];
            ny = bny[k];
            nz = bnz[k];
            overlap = boverlap[k];
            vx = bvx[k];
            vy = bvy[k];
            vz = bvz[k];
            wx = bwx[k];
            wy = bwy[k];
            wz = bwz[k];
            c0 = t0[k];
            if constexpr (kCoefficients > 1) c1 = t1[k];
            if constexpr (kCoefficients > 2) c2 = t2[k];
            stop_rate = stop[k];  // the wall's inertia is infinite: the particle's own
        }
        const double vn = vx * nx + vy * ny + vz * nz;
        // The repulsive force: the load of friction and rolling resistance. f_n: with the pull
        // of cohesion.
        const double load = law.normal_force(c0, c1, c2, overlap, vn);
        double f_n = load;
        if constexpr (kCohesive) f_n = load - pull_off[slot];
        double mu = mu_one, r0 = r0_one;
        if constexpr (kTabled) {
            mu = mu_table[slot];
            r0 = r0_table[slot];
        } else {
            (void)slot;
        }
        double ftx, fty, ftz;
        tangent(law, c0, c1, c2, k, nx, ny, nz, overlap, vx - vn * nx, vy - vn * ny, vz - vn * nz,
                mu * load, ftx, fty, ftz);
        fx[k] = f_n * nx + ftx;
        fy[k] = f_n * ny + fty;
        fz[k] = f_n * nz + ftz;
        // The tangential force acts at -R_i n on i and, reversed (pairs), at +R_j n on j.
        const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
        if constexpr (kRolling == kRollNone) {
            // r0 = 0: the rolling torque is a zero (the sum below differs from that with it
            // only where the torque is a zero, in its sign).
            tix[k] = -ri * cx;
            tiy[k] = -ri * cy;
            tiz[k] = -ri * cz;
            if constexpr (kPairs) {
                tjx[k] = -rj * cx;
                tjy[k] = -rj * cy;
                tjz[k] = -rj * cz;
            }
            (void)r0;
            (void)stop_rate;
        } else if constexpr (kOwnSpin) {
            // The paper's form: on each body its own spin perpendicular to n, capped by its own
            // I w / dt (the wall, of infinite inertia, feels none).
            // (Indexed as w[3 * i + d]: through a pointer w + 3 * i, GCC does not see the
            // gathers, and the loop stayed scalar.)
            const double wix = w[3 * i], wiy = w[3 * i + 1], wiz = w[3 * i + 2];
            const double wni = wix * nx + wiy * ny + wiz * nz;
            const double uix = wix - wni * nx, uiy = wiy - wni * ny, uiz = wiz - wni * nz;
            const double stop_i = kPairs ? inv_dt / inv_inertia[i] : stop_rate;
            const double fri =
                rolling_resistance_factor(uix * uix + uiy * uiy + uiz * uiz, r0 * load, stop_i);
            tix[k] = -ri * cx + fri * uix;
            tiy[k] = -ri * cy + fri * uiy;
            tiz[k] = -ri * cz + fri * uiz;
            if constexpr (kPairs) {
                const double wjx = w[3 * j], wjy = w[3 * j + 1], wjz = w[3 * j + 2];
                const double wnj = wjx * nx + wjy * ny + wjz * nz;
                const double ujx = wjx - wnj * nx, ujy = wjy - wnj * ny, ujz = wjz - wnj * nz;
                const double frj = rolling_resistance_factor(ujx * ujx + ujy * ujy + ujz * ujz,
                                                             r0 * load, inv_dt / inv_inertia[j]);
                tjx[k] = -rj * cx + frj * ujx;
                tjy[k] = -rj * cy + frj * ujy;
                tjz[k] = -rj * cz + frj * ujz;
            }
        } else {
            // Rolling resistance on the relative angular velocity perpendicular to n.
            const double wn = wx * nx + wy * ny + wz * nz;
            const double ux = wx - wn * nx, uy = wy - wn * ny, uz = wz - wn * nz;
            const double fr =
                rolling_resistance_factor(ux * ux + uy * uy + uz * uz, r0 * load, stop_rate);
            tix[k] = -ri * cx + fr * ux;
            tiy[k] = -ri * cy + fr * uy;
            tiz[k] = -ri * cz + fr * uz;
            if constexpr (kPairs) {
                tjx[k] = -rj * cx - fr * ux;
                tjy[k] = -rj * cy - fr * uy;
                tjz[k] = -rj * cz - fr * uz;
            }
        }
    }
    return worst_excess;
}

}  // namespace tumbler
