#pragma once
//! The paper's contact law (Dury & Ristow 1998, SPEC 2) as a contact-law type (contact_law.h):
//! linear spring-dashpot normal force, clamped so that it never attracts (normal_force.h),
//! with gamma_n = 2 x sqrt(k_n m_eff) and the damping ratio x inverted from the restitution for
//! the clamped law (restitution.h); the wall's static-friction spring is k_s (2/7 k_n unless
//! set). The template for a new law: copy this type and change what differs.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "contact/normal_force.h"
#include "contact/restitution.h"
#include "contact/wall_contact_batch.h"
#include "core/contact_params.h"

namespace tumbler {

//! The mass, size and speed scales of the particles present, from which a law derives its
//! shortest contact time (the automatic dt).
struct ContactTimeScales {
    double m_pair;  //!< smallest effective mass of a pair (the two lightest particles) [kg]
    double m_wall;  //!< the lightest particle's mass [kg]
    double r_pair;  //!< largest effective radius of a pair (the two largest particles) [m]
    double r_wall;  //!< the largest radius [m]
    double speed;   //!< impact speed the contact time is resolved at [m/s] (Hertz)
};

class LinearSpringDashpot {
  public:
    // The one per-contact coefficient, c0: gamma_n [kg/s].
    static constexpr int kPairTables = 1;        //!< gamma_n per Verlet pair
    static constexpr int kWallCoefficients = 1;  //!< gamma_n per wall contact
    static constexpr bool kPairHistory = false;  //!< viscous friction between particles

    LinearSpringDashpot() = default;
    explicit LinearSpringDashpot(const ContactParams& p)
        : k_n_(p.k_n),
          x_pp_(damping_ratio_for_restitution(p.e_pp)),
          x_pw_(damping_ratio_for_restitution(p.e_pw)),
          k_s_(p.wall_tangential_stiffness()),
          gamma_scale_(2.0 * x_pw_ * std::sqrt(p.k_n)) {}

    //! gamma_n of Verlet pair p (particles i, j) into tables[0][p].
    void pair_coefficients(const double* mass, const double*, std::int32_t i, std::int32_t j,
                           std::size_t p, double* const* tables) const {
        const double m_eff = mass[i] * mass[j] / (mass[i] + mass[j]);
        tables[0][p] = 2.0 * x_pp_ * std::sqrt(k_n_ * m_eff);
    }
    //! The wall's mass is infinite: the particle's own sets the damping.
    void wall_coefficients(WallContactBatch& b, std::size_t count, const double* mass,
                           const double*) const {
        for (std::size_t k = 0; k < count; ++k)
            b.c0[k] = gamma_scale_ * std::sqrt(mass[b.index[k]]);
    }

    double normal_force(double gamma_n, double, double, double overlap, double v_n) const {
        return tumbler::normal_force(k_n_, gamma_n, overlap, v_n);
    }
    double normal_damping(double gamma_n, double, double, double) const { return gamma_n; }
    double wall_spring(double, double, double, double) const { return k_s_; }

    //! SPEC 2: the damped contact time of the lightest pair and of the lightest particle at a
    //! wall, and the period of the wall's tangential spring on the contact point (effective
    //! mass 2/7 m of a sphere rolling without slip). Independent of the impact speed.
    double contact_time(const ContactTimeScales& s) const {
        constexpr double kPi = 3.14159265358979323846;
        const double pp = tumbler::contact_time(k_n_, s.m_pair, x_pp_);
        const double pw = tumbler::contact_time(k_n_, s.m_wall, x_pw_);
        const double tangential = k_s_ > 0.0 ? kPi * std::sqrt((2.0 / 7.0) * s.m_wall / k_s_)
                                             : std::numeric_limits<double>::infinity();
        return std::min({pp, pw, tangential});
    }

    // Elastic energies [J] (diagnostics): the normal spring of a pair or wall contact, and the
    // wall's static-friction spring stretched by |s| = sqrt(s2).
    double pair_energy(double, double, double overlap) const {
        return 0.5 * k_n_ * overlap * overlap;
    }
    double wall_normal_energy(double, double overlap) const {
        return 0.5 * k_n_ * overlap * overlap;
    }
    double wall_spring_energy(double, double, double s2) const { return 0.5 * k_s_ * s2; }

  private:
    double k_n_ = 0.0;          //!< [N/m]
    double x_pp_ = 0.0;         //!< damping ratio between particles
    double x_pw_ = 0.0;         //!< at the walls
    double k_s_ = 0.0;          //!< wall static-friction spring [N/m]
    double gamma_scale_ = 0.0;  //!< wall gamma_n = gamma_scale sqrt(m) [kg/s]
};

}  // namespace tumbler
