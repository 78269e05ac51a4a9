#pragma once
//! Material and contact parameters (SI) and the per-pair coefficients derived from them.
#include <cmath>

namespace tumbler {

//! What the user sets. The paper's values live in one place: tumbler.ContactParams.paper().
struct ContactParams {
    double k_n = 6.0e4;     //!< normal spring constant [N/m]
    double e_pp = 0.831;    //!< particle-particle normal restitution, in (0, 1]
    double e_pw = 0.97;     //!< particle-wall normal restitution, in (0, 1]
    double mu = 0.19;       //!< particle-particle Coulomb coefficient, >= 0
    double mu_wall = 0.6;   //!< particle-wall Coulomb coefficient, >= 0
    double gamma_s = -1.0;  //!< pp tangential damping [kg/s]; < 0: -gamma_s x the pair's gamma_n
    double k_s = -1.0;      //!< wall tangential spring [N/m]; < 0 means 2/7 k_n
    double rolling_r0 = 2.5e-5;  //!< rolling-resistance length r0 [m], >= 0

    double wall_tangential_stiffness() const { return k_s < 0.0 ? (2.0 / 7.0) * k_n : k_s; }
};

//! Throws std::invalid_argument naming the first parameter out of range.
void validate(const ContactParams& p);

}  // namespace tumbler
