#pragma once
//! Material and contact parameters (SI). The defaults are in core/defaults.h.
#include <cmath>

#include "core/defaults.h"

namespace tumbler {

//! Which contact law the engine runs (contact/contact_model.h: one case per law).
enum class ContactLaw : int {
    kLinear = 0,        //!< the paper's linear spring-dashpot (contact/linear_law.h)
    kHertzMindlin = 1,  //!< Hertz normal, Mindlin tangential at walls (contact/hertz_mindlin.h)
};

//! Which angular velocity rolling resistance acts on (docs/model.md, "Rolling resistance").
enum class RollingLaw : int {
    //! The relative rolling velocity of the two bodies (w_i - w_j, or w_i - Omega at the
    //! wall), perpendicular to n: equal and opposite torques, frame-independent.
    kRelative = 0,
    //! The paper's appendix: on each body its own spin perpendicular to n (w_i, w_j; at the
    //! wall w_i), capped by that body's I w / dt: it only ever slows that body's own rolling.
    kOwnSpin = 1,
};

//! How Hertz-Mindlin's damping coefficient alpha follows from the restitution e
//! (contact/hertz_mindlin.h; docs/model.md, "Hertz-Mindlin").
enum class HertzDamping : int {
    //! alpha such that the clamped Tsuji collision restitutes exactly e (found by integration).
    kExact = 0,
    //! The peers' closed form (LIGGGHTS' hertz model, MercuryDPM, Yade): the damping
    //! 2 sqrt(5/6) beta sqrt(S_n m*) with beta = ln e / sqrt(ln^2 e + pi^2), S_n = 2 E* sqrt(R*
    //! delta), i.e. alpha = sqrt(5) |beta|; its collisions restitute more than e.
    kPeers = 1,
};

//! The tangential sub-model between particles (docs/model.md, "Contact laws"); at the walls it
//! is always the static spring.
enum class TangentialLaw : int {
    //! The law's own: viscous Coulomb for the linear law, Mindlin's spring for Hertz-Mindlin.
    kLawDefault = 0,
    kViscousCoulomb = 1,  //!< paper eq. 2: viscous, capped by Coulomb; no history
    kStaticSpring = 2,    //!< a spring with history per pair, capped by Coulomb (paper eq. 3)
};

//! The adhesive sub-model (docs/model.md, "Cohesion").
enum class Cohesion : int {
    kNone = 0,
    //! Derjaguin-Muller-Toporov: a constant pull 2 pi w R* while the bodies touch (w the pair's
    //! work of adhesion, R* the effective radius; a wall: the bead's).
    kDmt = 1,
};

//! What the user sets. The paper's values live in one place: tumbler.ContactParams.paper().
struct ContactParams {
    ContactLaw law = ContactLaw::kLinear;
    double k_n = defaults::kNormalStiffness;   //!< linear law: normal spring constant [N/m]
    double e_pp = defaults::kRestitutionPair;  //!< particle-particle normal restitution, (0, 1]
    double e_pw = defaults::kRestitutionWall;  //!< particle-wall normal restitution, (0, 1]
    double mu = defaults::kFrictionPair;       //!< particle-particle Coulomb coefficient, >= 0
    double mu_wall = defaults::kFrictionWall;  //!< particle-wall Coulomb coefficient, >= 0
    //! pp tangential damping [kg/s]; < 0: -gamma_s x the contact's normal damping
    double gamma_s = -defaults::kTangentialDampingRatio;
    double k_s = -1.0;  //!< linear law: wall tangential spring [N/m]; < 0 means 2/7 k_n
    double rolling_r0 = defaults::kRollingLength;       //!< rolling-resistance length r0 [m], >= 0
    RollingLaw rolling_law = RollingLaw::kOwnSpin;      //!< what the rolling torque acts on
    double youngs_modulus = defaults::kYoungsModulus;   //!< Hertz-Mindlin: Y [Pa], > 0
    double poisson_ratio = defaults::kPoissonRatio;     //!< Hertz-Mindlin: nu in (-1, 0.5)
    HertzDamping hertz_damping = HertzDamping::kExact;  //!< Hertz-Mindlin: alpha from e
    TangentialLaw tangential_law = TangentialLaw::kLawDefault;  //!< between particles
    Cohesion cohesion = Cohesion::kNone;                        //!< the adhesive part
    //! One material's surface energy gamma [J/m^2], >= 0: its work of adhesion w = 2 gamma.
    double surface_energy = 0.0;

    double wall_tangential_stiffness() const {
        return k_s < 0.0 ? defaults::kWallSpringRatio * k_n : k_s;
    }
};

//! Throws std::invalid_argument naming the first parameter out of range.
void validate(const ContactParams& p);

}  // namespace tumbler
