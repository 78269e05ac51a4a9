#pragma once
//! The drum's cylindrical wall: radius R_d about the z axis, rotating at Omega about +z.
//! Treated as a body of infinite mass and radius (paper section 2).
#include <cmath>

#include "contact/contact_kinematics.h"

namespace tumbler {

struct CylinderWall {
    double radius = 0.0;  //!< R_d [m]
    double omega = 0.0;   //!< angular velocity about +z [rad/s]; > 0 counter-clockwise from +z

    //! Kinematics of sphere (x, v, w, R) against the wall; false if they do not touch.
    bool contact(const Vec3& x, const Vec3& v, const Vec3& w, double r,
                 ContactKinematics& c) const {
        const double rho2 = x[0] * x[0] + x[1] * x[1];
        const double reach = radius - r;
        if (rho2 <= reach * reach) return false;
        const double rho = std::sqrt(rho2);
        c.overlap = rho + r - radius;
        c.n = Vec3(-x[0] / rho, -x[1] / rho, 0.0);  // inward, from the wall to the particle
        // The wall point touched, at radius R_d, moves with Omega z^ x r_c.
        const Vec3 wall_velocity(omega * radius * c.n[1], -omega * radius * c.n[0], 0.0);
        c.v_rel = v - r * w.cross(c.n) - wall_velocity;
        c.w_rel = w - Vec3(0.0, 0.0, omega);
        return true;
    }
};

//! Flat end walls at z = -L/2 (normal +z) and z = +L/2 (normal -z), turning with the drum.
struct EndWalls {
    double half_length = 0.0;  //!< L/2 [m]
    double omega = 0.0;        //!< [rad/s]

    //! side 0: the wall at -L/2, side 1: the wall at +L/2.
    bool contact(int side, const Vec3& x, const Vec3& v, const Vec3& w, double r,
                 ContactKinematics& c) const {
        const double gap = side == 0 ? x[2] + half_length : half_length - x[2];
        if (gap >= r) return false;
        c.overlap = r - gap;
        c.n = Vec3(0.0, 0.0, side == 0 ? 1.0 : -1.0);
        const Vec3 wall_velocity(-omega * x[1], omega * x[0], 0.0);
        c.v_rel = v - r * w.cross(c.n) - wall_velocity;
        c.w_rel = w - Vec3(0.0, 0.0, omega);
        return true;
    }
};

}  // namespace tumbler
