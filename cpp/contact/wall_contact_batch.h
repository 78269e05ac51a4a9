#pragma once
//! Particle-wall contacts evaluated as a batch, like the particle pairs (contact_batch.h): the
//! wall (boundary/cylinder_wall.h) writes the kinematics of its touching particles as
//! structure-of-arrays, and the composed law runs over them in one loop the compiler
//! vectorises: spring-dashpot normal force + static-friction spring with history, truncated at
//! Coulomb (paper eq. 3) + rolling resistance. A wall is a body of infinite mass and radius.
#include <cstdint>
#include <vector>

#include "contact/normal_force.h"
#include "contact/rolling_resistance.h"
#include "contact/tangential_force.h"
#include "core/shared_array.h"

namespace tumbler {

struct WallContactBatch {
    AlignedVector<std::int32_t> index;  //!< the touching particle
    // Kinematics, written by the wall: unit normal from the wall to the particle, overlap [m],
    // velocity of the particle's surface relative to the wall at the contact [m/s], angular
    // velocity relative to the wall's [rad/s].
    AlignedVector<double> nx, ny, nz, overlap, vx, vy, vz, wx, wy, wz;
    // The contact's static-friction spring [m] (in and out), the particle's normal damping
    // [kg/s] and stopping rate I / dt [N m s] (in), the force [N] and torque [N m] (out).
    AlignedVector<double> sx, sy, sz, gamma_n, stop_rate, fx, fy, fz, tx, ty, tz;
    AlignedVector<std::uint8_t> touching;  //!< per particle of the block being checked
    //! Particles per batch: a block of particles is checked against the wall at once.
    static constexpr std::size_t kCapacity = 1024;

    WallContactBatch() {
        index.resize(kCapacity);
        touching.resize(kCapacity);
        for (auto* a : {&nx, &ny, &nz,      &overlap,   &vx, &vy, &vz, &wx, &wy, &wz, &sx,
                        &sy, &sz, &gamma_n, &stop_rate, &fx, &fy, &fz, &tx, &ty, &tz})
            a->resize(kCapacity);
    }
};

//! Wall coefficients shared by every contact of a batch.
struct WallLaw {
    double k_n;          //!< [N/m]
    double gamma_scale;  //!< gamma_n = gamma_scale sqrt(m) [kg/s]: 2 x sqrt(k_n m), x from e_pw
    double k_s;          //!< static-friction spring [N/m]
    double mu;           //!< Coulomb coefficient at the wall
    double r0;           //!< rolling-resistance length [m]
    double dt;           //!< [s]
};

//! Evaluate wall contacts [0, count). radius: (N,) per particle [m].
inline void evaluate_wall_contacts(WallContactBatch& b, std::size_t count, const double* radius,
                                   const WallLaw& law) {
    const std::int32_t* index = b.index.data();
    const double *nx = b.nx.data(), *ny = b.ny.data(), *nz = b.nz.data();
    const double *vx = b.vx.data(), *vy = b.vy.data(), *vz = b.vz.data();
    const double *wx = b.wx.data(), *wy = b.wy.data(), *wz = b.wz.data();
    const double* overlap = b.overlap.data();
    const double *gamma_n = b.gamma_n.data(), *stop_rate = b.stop_rate.data();
    double *sx = b.sx.data(), *sy = b.sy.data(), *sz = b.sz.data();
    double *fx = b.fx.data(), *fy = b.fy.data(), *fz = b.fz.data();
    double *tx = b.tx.data(), *ty = b.ty.data(), *tz = b.tz.data();
#pragma omp simd
    for (std::size_t k = 0; k < count; ++k) {
        const std::int32_t i = index[k];
#ifndef TUMBLER_MUTANT_TANGENTIAL_AT_CENTRE
        const double r = radius[i];
#endif
        const double vn = vx[k] * nx[k] + vy[k] * ny[k] + vz[k] * nz[k];
        const double f_n = normal_force(law.k_n, gamma_n[k], overlap[k], vn);
        double ftx, fty, ftz;
        static_friction_spring(sx[k], sy[k], sz[k], nx[k], ny[k], nz[k], vx[k] - vn * nx[k],
                               vy[k] - vn * ny[k], vz[k] - vn * nz[k], law.dt, law.k_s,
                               law.mu * f_n, ftx, fty, ftz);
        // Rolling resistance on the angular velocity relative to the wall, perpendicular to n;
        // the wall's inertia is infinite, so the cap uses the particle's own.
        const double wn = wx[k] * nx[k] + wy[k] * ny[k] + wz[k] * nz[k];
        const double ux = wx[k] - wn * nx[k], uy = wy[k] - wn * ny[k], uz = wz[k] - wn * nz[k];
        const double fr =
            rolling_resistance_factor(ux * ux + uy * uy + uz * uz, law.r0 * f_n, stop_rate[k]);
        fx[k] = f_n * nx[k] + ftx;
        fy[k] = f_n * ny[k] + fty;
        fz[k] = f_n * nz[k] + ftz;
        // The tangential force acts at -R n from the centre.
#ifdef TUMBLER_MUTANT_TANGENTIAL_AT_CENTRE  // mutation check only: no lever arm
        const double r = 0.0 * radius[i];
#endif
        tx[k] = -r * (ny[k] * ftz - nz[k] * fty) + fr * ux;
        ty[k] = -r * (nz[k] * ftx - nx[k] * ftz) + fr * uy;
        tz[k] = -r * (nx[k] * fty - ny[k] * ftx) + fr * uz;
    }
}

}  // namespace tumbler
