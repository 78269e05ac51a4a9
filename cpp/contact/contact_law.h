#pragma once
//! The composed particle-wall law, built from the sub-laws. (The particle-particle law, composed
//! from the same sub-laws, runs over batches of contacts: contact_batch.h.)
#include "contact/contact_kinematics.h"
#include "contact/normal_force.h"
#include "contact/rolling_resistance.h"
#include "contact/tangential_force.h"

namespace tumbler {

//! Coefficients of one contact, resolved from ContactParams and the pair's masses.
struct PairCoefficients {
    double k_n;          //!< [N/m]
    double gamma_n;      //!< [kg/s]
    double mu;           //!< Coulomb coefficient
    double r0;           //!< rolling-resistance length [m]
    double inertia_eff;  //!< [kg m^2]
};

//! Output of one contact evaluation, as felt by particle i.
struct ContactResult {
    Vec3 force;       //!< total force on i [N]
    Vec3 torque;      //!< torque on i about its centre [N m]
    Vec3 tangential;  //!< tangential force on i [N]; the partner's lever arm needs it
    Vec3 rolling;     //!< rolling-resistance torque on i [N m]; the partner gets minus this
    double normal;    //!< normal force magnitude [N]
};

//! Particle-wall: spring-dashpot + static-friction spring with history + rolling resistance.
inline ContactResult particle_wall_contact(const ContactKinematics& c, const PairCoefficients& p,
                                           double k_s, Vec3& spring, double radius_i, double dt) {
    ContactResult r;
    r.normal = normal_force(p.k_n, p.gamma_n, c.overlap, c.v_rel.dot(c.n));
    r.tangential =
        static_friction_spring(spring, c.n, tangential_part(c.v_rel, c.n), dt, k_s, p.mu, r.normal);
    r.rolling = rolling_resistance_torque(c.w_rel, c.n, p.r0, r.normal, p.inertia_eff, dt);
    r.force = r.normal * c.n + r.tangential;
    r.torque = -radius_i * c.n.cross(r.tangential) + r.rolling;
    return r;
}

}  // namespace tumbler
