#pragma once
//! Per-contact inputs shared by every sub-law, in one plain struct.
#include "core/vec3.h"

namespace tumbler {

struct ContactKinematics {
    Vec3 n;          //!< unit normal, pointing from the partner (particle j or wall) to particle i
    double overlap;  //!< R_i + R_j - |r_ij| > 0 [m]
    Vec3 v_rel;      //!< velocity of i's surface minus the partner's, at the contact point [m/s]
    Vec3 w_rel;      //!< angular velocity of i minus the partner's [rad/s]
};

//! Component of v perpendicular to the unit vector n.
inline Vec3 tangential_part(const Vec3& v, const Vec3& n) { return v - v.dot(n) * n; }

}  // namespace tumbler
