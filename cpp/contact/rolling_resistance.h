#pragma once
//! Rolling resistance (paper appendix): a torque r0 |F_n| opposing the relative rolling angular
//! velocity, capped so that within one step it can stop the rolling but never reverse it.
#include <algorithm>

#include "core/vec3.h"

namespace tumbler {

//! Torque on i [N m]. w_rel: angular velocity of i minus the partner's [rad/s];
//! inertia_eff: 1 / (1/I_i + 1/I_j), or I_i at a wall [kg m^2]. The partner gets minus this.
inline Vec3 rolling_resistance_torque(const Vec3& w_rel, const Vec3& n, double r0, double f_n,
                                      double inertia_eff, double dt) {
    const Vec3 w_roll = w_rel - w_rel.dot(n) * n;
    // The paper's cap F_rmax = (2/5) m R w / dt, written as a torque for a pair of bodies:
    // a torque I_eff w / dt stops the relative rolling in one step. Below the cap the torque
    // is r0 |F_n| along -w_roll^; comparing squares spares the root when the cap applies.
    const double stop_rate = inertia_eff / dt;
    const double w2 = w_roll.squaredNorm();
    const double resist = r0 * f_n;
    if (stop_rate * stop_rate * w2 <= resist * resist) return -stop_rate * w_roll;
    return (-resist / std::sqrt(w2)) * w_roll;
}

}  // namespace tumbler
