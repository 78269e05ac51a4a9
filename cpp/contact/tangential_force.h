#pragma once
//! Tangential laws: viscous friction capped by Coulomb between particles (paper eq. 2), and a
//! static-friction spring with history, truncated at Coulomb, at the walls (paper eq. 3).
#include <algorithm>
#include <cmath>

#include "core/vec3.h"

namespace tumbler {

//! The viscous Coulomb law as a factor: F_t = factor * v_t, with |v_t|^2 = speed2 and the
//! Coulomb limit mu F_n = limit, so that F_t = -min(gamma_s |v_t|, mu F_n) v_t^. Branch-free in
//! effect (both sides are cheap), so a loop over many contacts vectorises.
inline double viscous_coulomb_factor(double speed2, double gamma_s, double limit) {
    // Compare squares: the viscous side, the common one, needs no square root. At zero slip
    // the viscous side is taken, so the Coulomb side's 0/0 is never used.
    return gamma_s * gamma_s * speed2 <= limit * limit ? -gamma_s : -limit / std::sqrt(speed2);
}

//! Force on i [N] from the static-friction spring; `spring` is the contact's accumulated
//! tangential displacement [m], updated in place.
inline Vec3 static_friction_spring(Vec3& spring, const Vec3& n, const Vec3& v_t, double dt,
                                   double k_s, double mu, double f_n) {
    // The contact frame turns with the particle: keep the stored displacement in the current
    // tangent plane without changing its length, then add this step's slip.
    const double stored = spring.norm();
    Vec3 s = spring - spring.dot(n) * n;
    const double projected = s.norm();
    if (projected > 0.0) s *= stored / projected;
    s += v_t * dt;
    Vec3 force = -k_s * s;
    const double limit = mu * f_n;
    const double magnitude = force.norm();
    if (magnitude > limit) {
        // Sliding: the force sits at the Coulomb limit and the spring at the matching stretch.
        force *= (magnitude > 0.0 ? limit / magnitude : 0.0);
        s = -force / k_s;
    }
    spring = s;
    return force;
}

}  // namespace tumbler
