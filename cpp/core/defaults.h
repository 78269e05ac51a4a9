#pragma once
//! The defaults of the engine and of the contact laws, defined here once. The bindings export
//! them (`_core.defaults`) and python/tumbler reads them from there, so C++, Python and the
//! configs cannot disagree. SI units.

namespace tumbler::defaults {

// --- time step and blow-up detection -------------------------------------------------------
//! Automatic dt = dt_fraction x the contact time (docs/model.md, "Time step and blow-ups").
inline constexpr double kDtFraction = 1.0 / 25.0;
//! An overlap above this fraction of the smaller radius counts as a blow-up.
inline constexpr double kMaxOverlapFraction = 0.25;

// --- contact parameters (the paper's values, Dury & Ristow 1998, and docs/model.md's choices)
inline constexpr double kNormalStiffness = 6.0e4;       //!< k_n [N/m]
inline constexpr double kRestitutionPair = 0.831;       //!< e_pp
inline constexpr double kRestitutionWall = 0.97;        //!< e_pw
inline constexpr double kFrictionPair = 0.19;           //!< mu
inline constexpr double kFrictionWall = 0.6;            //!< mu_wall
inline constexpr double kRollingLength = 2.5e-5;        //!< rolling_r0 [m]
inline constexpr double kTangentialDampingRatio = 1.0;  //!< gamma_s / gamma_n between particles
//! Wall static-friction spring k_s / k_n of the linear law: 2/7, the ratio that makes the
//! tangential and normal oscillations of a sphere at a wall equally fast.
inline constexpr double kWallSpringRatio = 2.0 / 7.0;

// --- Hertz-Mindlin material (a soft glass-like solid; stiff enough that the static overlaps of
// the paper's beds stay below about 1 % of a radius) ---------------------------------------
inline constexpr double kYoungsModulus = 5.0e8;  //!< Y [Pa]
inline constexpr double kPoissonRatio = 0.25;    //!< nu, in (-1, 0.5)
//! The slowest impact a speed-dependent contact time (Hertz: t_c ~ v^{-1/5}) is resolved at,
//! for beds without gravity, rotation or motion when dt is chosen [m/s].
inline constexpr double kMinImpactSpeed = 0.01;

}  // namespace tumbler::defaults
