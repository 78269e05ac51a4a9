#pragma once
//! Hertz-Mindlin, the second contact-law type (contact_law.h).
//!
//! Normal: Hertz's elastic force of two spheres, F_e = k_hz delta^{3/2} with
//! k_hz = (4/3) E* sqrt(R*), plus Tsuji's viscoelastic dashpot, F_d = -alpha sqrt(m* k_hz)
//! delta^{1/4} v_n (Tsuji, Tanaka & Ishida 1992; LAMMPS `pair granular` hertz/material with
//! damping tsuji has the same form). The dashpot scales with the overlap so that the collision
//! is self-similar: the restitution depends on alpha alone, not on the impact speed. Like the
//! linear law the force is clamped (never attractive), so the contact ends when the force,
//! not the overlap, returns to zero; alpha(e) is found by integrating that clamped collision
//! in dimensionless form (hertz_restitution), not from a fit.
//! Tangential: Mindlin's no-slip spring k_t = 8 G* sqrt(R* delta) on the accumulated
//! tangential displacement, capped by Coulomb (mu |F_n| between particles, mu_wall |F_n| at
//! walls), at the walls (one history slot per particle and wall, as for the linear law) and
//! between particles (one per Verlet pair, contact/pair_history.h); gamma_s is not used.
//! Rolling: the same as the linear law's.
//! Material: Young's modulus Y and Poisson's ratio nu, the walls of the same material:
//! E* = Y / (2 (1 - nu^2)), G = Y / (2 (1 + nu)), G* = G / (2 (2 - nu)); m*, R* the pair's
//! effective mass and radius (a wall: the particle's own).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "contact/linear_law.h"
#include "contact/wall_contact_batch.h"
#include "core/contact_params.h"

namespace tumbler {

//! The dimensionless clamped Tsuji collision x'' = -f, f = max(0, x^{3/2} + alpha x^{1/4} x'),
//! x(0) = 0, x'(0) = 1 (overlap in units of (m* v^2 / k_hz)^{2/5}, time in units of
//! (m*^2 / (k_hz^2 v))^{1/5}): its restitution and its force-carrying duration.
struct HertzCollision {
    double restitution;
    double duration;
};
HertzCollision hertz_collision(double alpha);
//! alpha giving restitution e in (0, 1]; throws std::invalid_argument if e is below what the
//! model can reach (the restitution of alpha = 1e3).
double hertz_damping_for_restitution(double e);
//! Duration of the elastic (alpha = 0) collision in the units above: 2 (5/4)^{2/5} (2/5)
//! B(2/5, 1/2) = 3.2181...; t_c = 2.868 (m*^2 / (R* E*^2 v))^{1/5} in SI units.
double hertz_elastic_duration();

class HertzMindlin {
  public:
    // Per-contact coefficients: c0 = k_hz = (4/3) E* sqrt(R*) [N/m^{3/2}], c1 = the damping
    // alpha sqrt(m* k_hz) [kg s^-1 m^-1/4], c2 = 8 G* sqrt(R*) [N/m^{3/2}] (walls only).
    static constexpr int kPairTables = 2;        //!< k_hz and the damping per Verlet pair
    static constexpr int kWallCoefficients = 3;  //!< and the Mindlin stiffness at walls
    static constexpr bool kPairHistory = true;   //!< Mindlin's spring between particles too

    HertzMindlin() = default;
    explicit HertzMindlin(const ContactParams& p) {
        const double nu = p.poisson_ratio;
        e_star_ = p.youngs_modulus / (2.0 * (1.0 - nu * nu));
        g_star_ = p.youngs_modulus / (2.0 * (1.0 + nu)) / (2.0 * (2.0 - nu));
        mindlin_per_hertz_ = 6.0 * g_star_ / e_star_;
        alpha_pp_ = hertz_damping_for_restitution(p.e_pp);
        alpha_pw_ = hertz_damping_for_restitution(p.e_pw);
        duration_pp_ = std::min(hertz_elastic_duration(), hertz_collision(alpha_pp_).duration);
        duration_pw_ = std::min(hertz_elastic_duration(), hertz_collision(alpha_pw_).duration);
    }

    void pair_coefficients(const double* mass, const double* radius, std::int32_t i, std::int32_t j,
                           std::size_t p, double* const* tables) const {
        const double m_eff = mass[i] * mass[j] / (mass[i] + mass[j]);
        const double r_eff = radius[i] * radius[j] / (radius[i] + radius[j]);
        const double k_hz = (4.0 / 3.0) * e_star_ * std::sqrt(r_eff);
        tables[0][p] = k_hz;
        tables[1][p] = alpha_pp_ * std::sqrt(m_eff * k_hz);
    }
    void wall_coefficients(WallContactBatch& b, std::size_t count, const double* mass,
                           const double* radius) const {
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            const double root_r = std::sqrt(radius[i]);
            b.c0[k] = (4.0 / 3.0) * e_star_ * root_r;
            b.c1[k] = alpha_pw_ * std::sqrt(mass[i] * b.c0[k]);
            b.c2[k] = 8.0 * g_star_ * root_r;
        }
    }

    double normal_force(double k_hz, double damping, double, double overlap, double v_n) const {
        const double root = std::sqrt(std::max(overlap, 0.0));  // touching: overlap > 0
        return std::max(0.0, k_hz * overlap * root - damping * std::sqrt(root) * v_n);
    }
    double normal_damping(double, double damping, double, double overlap) const {
        return damping * std::sqrt(std::sqrt(std::max(overlap, 0.0)));
    }
    //! Mindlin: k_t = 8 G* a, a = sqrt(R* delta) the contact radius.
    double wall_spring(double, double, double k_t, double overlap) const {
        return k_t * std::sqrt(std::max(overlap, 0.0));
    }
    //! The same between particles, from the pair's k_hz: 8 G* sqrt(R*) = (6 G* / E*) k_hz, so
    //! the pairs need no third table.
    double pair_spring(double k_hz, double, double, double overlap) const {
        return mindlin_per_hertz_ * k_hz * std::sqrt(std::max(overlap, 0.0));
    }

    //! Hertz's contact time at the impact speed s.speed, of the lightest pair (with the largest
    //! effective radius, so a lower bound) and of the lightest particle at a wall; the
    //! damped duration if shorter; and the periods of the Mindlin spring at the wall and
    //! between those particles, at the peak overlap of that impact, on the contact point.
    double contact_time(const ContactTimeScales& s) const {
        constexpr double kPi = 3.14159265358979323846;
        const double k_pp = (4.0 / 3.0) * e_star_ * std::sqrt(s.r_pair);
        const double k_pw = (4.0 / 3.0) * e_star_ * std::sqrt(s.r_wall);
        const double pp = duration_pp_ * time_unit(s.m_pair, k_pp, s.speed);
        const double pw = duration_pw_ * time_unit(s.m_wall, k_pw, s.speed);
        // The Mindlin spring's period at the peak overlap of an elastic impact,
        // (5 m v^2 / (4 k_hz))^{2/5}, on the contact point: effective mass 2/7 m (a pair:
        // 2/7 m*, each sphere's contact point moving 7/2 F / m).
        const auto tangential = [&](double m, double r, double k_hz) {
            const double peak = std::pow(1.25 * m * s.speed * s.speed / k_hz, 0.4);
            const double k_t = 8.0 * g_star_ * std::sqrt(r * peak);
            return kPi * std::sqrt((2.0 / 7.0) * m / k_t);
        };
        return std::min(
            {pp, pw, tangential(s.m_wall, s.r_wall, k_pw), tangential(s.m_pair, s.r_pair, k_pp)});
    }

    double pair_energy(double ri, double rj, double overlap) const {
        const double k_hz = (4.0 / 3.0) * e_star_ * std::sqrt(ri * rj / (ri + rj));
        return 0.4 * k_hz * overlap * overlap * std::sqrt(overlap);
    }
    double wall_normal_energy(double r, double overlap) const {
        return 0.4 * (4.0 / 3.0) * e_star_ * std::sqrt(r) * overlap * overlap * std::sqrt(overlap);
    }
    double pair_spring_energy(double ri, double rj, double overlap, double s2) const {
        return 0.5 * 8.0 * g_star_ * std::sqrt(ri * rj / (ri + rj) * overlap) * s2;
    }
    //! The Mindlin spring at the current overlap (a spring whose contact has ended holds 0).
    double wall_spring_energy(double r, double overlap, double s2) const {
        return overlap > 0.0 ? 0.5 * 8.0 * g_star_ * std::sqrt(r * overlap) * s2 : 0.0;
    }

  private:
    //! (m^2 / (k_hz^2 v))^{1/5} [s]
    static double time_unit(double m, double k_hz, double v) {
        return std::pow(m * m / (k_hz * k_hz * v), 0.2);
    }
    double e_star_ = 0.0;             //!< [Pa]
    double g_star_ = 0.0;             //!< [Pa]
    double mindlin_per_hertz_ = 0.0;  //!< 6 G* / E*
    double alpha_pp_ = 0.0, alpha_pw_ = 0.0;
    double duration_pp_ = 0.0, duration_pw_ = 0.0;  //!< in units of time_unit
};

}  // namespace tumbler
