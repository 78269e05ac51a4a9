#pragma once
//! The linear spring-dashpot collision with a non-attractive (clamped) normal force.
//!
//! With F_n = max(0, k xi - gamma v_n), the contact ends when F_n reaches zero, not when the
//! overlap does, so the textbook e = exp(-pi beta / omega_d) would give too high a restitution.
//! For the clamped law (Schwager & Poeschel 2007) with beta = gamma / (2 m_eff),
//! omega_0 = sqrt(k / m_eff) and x = beta / omega_0, the restitution depends on x alone:
//!   underdamped (x < 1): w = sqrt(1 - x^2), theta = atan2(2 x w, x^2 - w^2), e = exp(-x theta / w)
//!   overdamped  (x > 1): closed form in the exponents r = -x +- sqrt(x^2 - 1).
//! We invert e(x) once per restitution value and set gamma = 2 x sqrt(k m_eff) per pair.

namespace tumbler {

//! Restitution of the clamped law for damping ratio x = beta / omega_0 >= 0.
double restitution_for_damping_ratio(double x);
//! Force-carrying contact duration in units of 1 / omega_0 for damping ratio x.
double contact_duration_for_damping_ratio(double x);
//! Inverse of restitution_for_damping_ratio, for e in (0, 1]; 0 for e == 1.
double damping_ratio_for_restitution(double e);

//! Time-step-defining contact time (docs/model.md, "Time step and blow-ups"):
//! pi / sqrt(k/m_eff - (gamma/2m_eff)^2) [s];
//! in the overdamped range, where that is undefined, the clamped contact duration.
double contact_time(double k_n, double m_eff, double damping_ratio);

}  // namespace tumbler
