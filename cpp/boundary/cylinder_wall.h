#pragma once
//! The drum's walls: the rotating cylinder and, optionally, flat end walls turning with it.
//! Treated as bodies of infinite mass and radius (paper section 2). Each wall answers two
//! questions: does a particle touch it (cheap, asked of every particle every step), and the
//! contact kinematics of the particles that do, written into a WallContactBatch.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "contact/wall_contact_batch.h"

namespace tumbler {

//! Velocity of a particle's surface at its contact point relative to the wall's, v - R w x n -
//! v_wall, and its angular velocity relative to the wall's (Omega about z), into batch entry k
//! (whose normal is set).
struct RelativeMotion {
    double *nx, *ny, *nz, *vx, *vy, *vz, *wx, *wy, *wz;
    explicit RelativeMotion(WallContactBatch& b)
        : nx(b.nx.data()),
          ny(b.ny.data()),
          nz(b.nz.data()),
          vx(b.vx.data()),
          vy(b.vy.data()),
          vz(b.vz.data()),
          wx(b.wx.data()),
          wy(b.wy.data()),
          wz(b.wz.data()) {}
    void write(std::size_t k, const double* v, const double* w, double r, double wall_vx,
               double wall_vy, double omega) const {
        vx[k] = v[0] - r * (w[1] * nz[k] - w[2] * ny[k]) - wall_vx;
        vy[k] = v[1] - r * (w[2] * nx[k] - w[0] * nz[k]) - wall_vy;
        vz[k] = v[2] - r * (w[0] * ny[k] - w[1] * nx[k]);
        wx[k] = w[0];
        wy[k] = w[1];
        wz[k] = w[2] - omega;
    }
};

//! Radius R_d about the z axis, rotating at Omega about +z.
struct CylinderWall {
    double radius = 0.0;  //!< R_d [m]
    double omega = 0.0;   //!< angular velocity about +z [rad/s]; > 0 counter-clockwise from +z

    //! rho2 = x^2 + y^2 of the centre [m^2], r the sphere's radius [m].
    bool touches(double rho2, double r) const {
        const double reach = radius - r;
        return rho2 > reach * reach;
    }
    //! Overlap [m] of a sphere centred at (x, y, .) of radius r; <= 0 when apart.
    double overlap(double x, double y, double r) const {
        return std::sqrt(x * x + y * y) + r - radius;
    }
    //! Kinematics of the batch's contacts [0, count) (b.index set). x, v, w: (N, 3) positions
    //! [m], velocities [m/s], angular velocities [rad/s]; r: (N,) radii [m].
    void kinematics(WallContactBatch& b, std::size_t count, const double* x, const double* v,
                    const double* w, const double* r) const {
        const RelativeMotion out(b);
        const std::int32_t* index = b.index.data();
        double* overlap = b.overlap.data();
#pragma omp simd
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = index[k];  // 32-bit indices: the loads vectorise as gathers
            const double px = x[3 * i], py = x[3 * i + 1];
            const double rho = std::sqrt(px * px + py * py);
            overlap[k] = rho + r[i] - radius;
            out.nx[k] = -px / rho;  // inward, from the wall to the particle
            out.ny[k] = -py / rho;
            out.nz[k] = 0.0;
            // The wall point touched, at radius R_d, moves with Omega z^ x r_c.
#ifdef TUMBLER_MUTANT_HALF_WALL_SPEED  // mutation check only (tests/mutation_check.py)
            out.write(k, v + 3 * i, w + 3 * i, r[i], 0.5 * omega * radius * out.ny[k],
                      -0.5 * omega * radius * out.nx[k], omega);
#else
            out.write(k, v + 3 * i, w + 3 * i, r[i], omega * radius * out.ny[k],
                      -omega * radius * out.nx[k], omega);
#endif
        }
    }
};

//! Flat end walls at z = -L/2 (side 0, normal +z) and z = +L/2 (side 1, normal -z).
struct EndWalls {
    double half_length = 0.0;  //!< L/2 [m]
    double omega = 0.0;        //!< [rad/s]

    double overlap(int side, double z, double r) const {
        return r - (side == 0 ? z + half_length : half_length - z);
    }
    bool touches(int side, double z, double r) const { return overlap(side, z, r) > 0.0; }
    void kinematics(int side, WallContactBatch& b, std::size_t count, const double* x,
                    const double* v, const double* w, const double* r) const {
        const RelativeMotion out(b);
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            b.overlap[k] = overlap(side, x[3 * i + 2], r[i]);
            out.nx[k] = out.ny[k] = 0.0;
            out.nz[k] = side == 0 ? 1.0 : -1.0;
            out.write(k, v + 3 * i, w + 3 * i, r[i], -omega * x[3 * i + 1], omega * x[3 * i],
                      omega);
        }
    }
};

}  // namespace tumbler
