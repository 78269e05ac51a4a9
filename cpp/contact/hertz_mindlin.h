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
//! Material: the effective moduli E* and G* of each pair of materials (core/materials.h; one
//! material of Young's modulus Y and Poisson's ratio nu: E* = Y / (2 (1 - nu^2)),
//! G = Y / (2 (1 + nu)), G* = G / (2 (2 - nu))); m*, R* the pair's effective mass and radius
//! (a wall: the particle's own).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "contact/linear_law.h"
#include "contact/wall_contact_batch.h"
#include "core/materials.h"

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
//! The peers' alpha for restitution e in (0, 1] (HertzDamping::kPeers): sqrt(5) |ln e| /
//! sqrt(ln^2 e + pi^2).
double hertz_peers_damping(double e);
//! Duration of the elastic (alpha = 0) collision in the units above: 2 (5/4)^{2/5} (2/5)
//! B(2/5, 1/2) = 3.2181...; t_c = 2.868 (m*^2 / (R* E*^2 v))^{1/5} in SI units.
double hertz_elastic_duration();

//! kTabled: each pair of materials its own E*, G* and damping (a MaterialTable that is not
//! uniform), carried per Verlet pair and per wall contact; otherwise the one material's as
//! constants of the law (the same floating-point operations as before materials existed).
template <bool kTabled_>
class HertzMindlinLaw {
  public:
    static constexpr bool kTabled = kTabled_;  //!< per-contact tables of the pair table
    // Per-contact coefficients: c0 = k_hz = (4/3) E* sqrt(R*) [N/m^{3/2}], c1 = the damping
    // alpha sqrt(m* k_hz) [kg s^-1 m^-1/4], c2 = 8 G* sqrt(R*) [N/m^{3/2}] (walls; tabled,
    // pairs too).
    static constexpr int kPairTables = kTabled ? 3 : 2;
    static constexpr int kWallCoefficients = 3;
    static constexpr bool kPairHistory = true;  //!< Mindlin's spring between particles too

    HertzMindlinLaw() = default;
    //! damping: how alpha follows from each pair's restitution.
    explicit HertzMindlinLaw(const MaterialTable& t, HertzDamping damping = HertzDamping::kExact)
        : table_(t) {
        for (int a = 0; a < t.n_materials(); ++a) {
            for (int b = 0; b < t.n_materials(); ++b)
                pair_.push_back(make_class(t.pair(a, b), damping));
            for (int w = 0; w < t.n_wall_materials(); ++w)
                wall_.push_back(make_class(t.wall(a, w), damping));
        }
        // The one material's constants (the single-material loop): the pair (0, 0) and the
        // cylinder's wall material, the same for every wall when the table is uniform.
        const Class& pp = pair_[0];
        const Class& pw = wall_[t.wall_index(0, t.wall_materials()[0])];
        e_star_ = pp.e_star;
        g_star_ = pp.g_star;
        mindlin_per_hertz_ = 6.0 * g_star_ / e_star_;
        alpha_pp_ = pp.alpha;
        alpha_pw_ = pw.alpha;
    }

    void pair_coefficients(const ParticleMaterials& in, std::int32_t i, std::int32_t j,
                           std::size_t p, double* const* tables) const {
        const double m_eff = in.mass[i] * in.mass[j] / (in.mass[i] + in.mass[j]);
        const double r_eff = in.radius[i] * in.radius[j] / (in.radius[i] + in.radius[j]);
        if constexpr (kTabled) {
            const Class& c = pair_[table_.index(in.material[i], in.material[j])];
            const double k_hz = (4.0 / 3.0) * c.e_star * std::sqrt(r_eff);
            tables[0][p] = k_hz;
            tables[1][p] = c.alpha * std::sqrt(m_eff * k_hz);
            tables[2][p] = 8.0 * c.g_star * std::sqrt(r_eff);
        } else {
            const double k_hz = (4.0 / 3.0) * e_star_ * std::sqrt(r_eff);
            tables[0][p] = k_hz;
            tables[1][p] = alpha_pp_ * std::sqrt(m_eff * k_hz);
        }
    }
    //! wall_material: the wall's index in the MaterialTable (used when tabled).
    void wall_coefficients(WallContactBatch& b, std::size_t count, const ParticleMaterials& in,
                           int wall_material) const {
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            const double root_r = std::sqrt(in.radius[i]);
            double e_star = e_star_, g_star = g_star_, alpha = alpha_pw_;
            if constexpr (kTabled) {
                const Class& c = wall_[table_.wall_index(in.material[i], wall_material)];
                e_star = c.e_star;
                g_star = c.g_star;
                alpha = c.alpha;
            } else {
                (void)wall_material;
            }
            b.c0[k] = (4.0 / 3.0) * e_star * root_r;
            b.c1[k] = alpha * std::sqrt(in.mass[i] * b.c0[k]);
            b.c2[k] = 8.0 * g_star * root_r;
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
    //! The same between particles. One material: from the pair's k_hz, 8 G* sqrt(R*) =
    //! (6 G* / E*) k_hz, so the pairs need no third table; tabled, the third table.
    double pair_spring(double k_hz, double, double k_t, double overlap) const {
        if constexpr (kTabled)
            return k_t * std::sqrt(std::max(overlap, 0.0));
        else
            return mindlin_per_hertz_ * k_hz * std::sqrt(std::max(overlap, 0.0));
    }

    //! Hertz's contact time at the impact speed s.speed, of the lightest pair (with the largest
    //! effective radius, so a lower bound) and of the lightest particle at a wall; the
    //! damped duration if shorter; and the periods of the Mindlin spring at the wall and
    //! between those particles, at the peak overlap of that impact, on the contact point; the
    //! shortest over the pairs of materials.
    //! (The pair's Mindlin period counts whatever the tangential part between particles.)
    double contact_time(const ContactTimeScales& s, bool = true) const {
        double shortest = std::numeric_limits<double>::infinity();
        for (const Class& c : pair_)
            shortest = std::min(shortest, class_contact_time(c, s.m_pair, s.r_pair, s.speed));
        for (const Class& c : wall_)
            shortest = std::min(shortest, class_contact_time(c, s.m_wall, s.r_wall, s.speed));
        return shortest;
    }

    // Elastic energies [J] (diagnostics) of a contact between materials a and b (a wall:
    // material a at wall material w).
    double pair_energy(int a, int b, double ri, double rj, double overlap) const {
        const double k_hz =
            (4.0 / 3.0) * pair_[table_.index(a, b)].e_star * std::sqrt(ri * rj / (ri + rj));
        return 0.4 * k_hz * overlap * overlap * std::sqrt(overlap);
    }
    double wall_normal_energy(int a, int w, double r, double overlap) const {
        return 0.4 * (4.0 / 3.0) * wall_[table_.wall_index(a, w)].e_star * std::sqrt(r) * overlap *
               overlap * std::sqrt(overlap);
    }
    double pair_spring_energy(int a, int b, double ri, double rj, double overlap, double s2) const {
        return 0.5 * 8.0 * pair_[table_.index(a, b)].g_star *
               std::sqrt(ri * rj / (ri + rj) * overlap) * s2;
    }
    //! The Mindlin spring at the current overlap (a spring whose contact has ended holds 0).
    double wall_spring_energy(int a, int w, double r, double overlap, double s2) const {
        return overlap > 0.0
                   ? 0.5 * 8.0 * wall_[table_.wall_index(a, w)].g_star * std::sqrt(r * overlap) * s2
                   : 0.0;
    }

  private:
    //! One pair of materials: E*, G* [Pa], the damping alpha and the collision's duration in
    //! units of time_unit (the shorter of the elastic and the damped one).
    struct Class {
        double e_star, g_star, alpha, duration;
    };
    static Class make_class(const PairCoefficients& c, HertzDamping damping) {
        const double alpha = damping == HertzDamping::kPeers
                                 ? hertz_peers_damping(c.restitution)
                                 : hertz_damping_for_restitution(c.restitution);
        return {c.e_star, c.g_star, alpha,
                std::min(hertz_elastic_duration(), hertz_collision(alpha).duration)};
    }
    //! The contact time of one pair of materials for a mass m, radius r (effective) and
    //! impact speed v.
    static double class_contact_time(const Class& c, double m, double r, double v) {
        constexpr double kPi = 3.14159265358979323846;
        const double k_hz = (4.0 / 3.0) * c.e_star * std::sqrt(r);
        const double normal = c.duration * time_unit(m, k_hz, v);
        // The Mindlin spring's period at the peak overlap of an elastic impact,
        // (5 m v^2 / (4 k_hz))^{2/5}, on the contact point: effective mass 2/7 m (a pair:
        // 2/7 m*, each sphere's contact point moving 7/2 F / m).
        const double peak = std::pow(1.25 * m * v * v / k_hz, 0.4);
        const double k_t = 8.0 * c.g_star * std::sqrt(r * peak);
        return std::min(normal, kPi * std::sqrt((2.0 / 7.0) * m / k_t));
    }
    //! (m^2 / (k_hz^2 v))^{1/5} [s]
    static double time_unit(double m, double k_hz, double v) {
        return std::pow(m * m / (k_hz * k_hz * v), 0.2);
    }
    MaterialTable table_;
    std::vector<Class> pair_, wall_;  //!< MaterialTable::index / wall_index order
    double e_star_ = 0.0;             //!< [Pa]
    double g_star_ = 0.0;             //!< [Pa]
    double mindlin_per_hertz_ = 0.0;  //!< 6 G* / E*
    double alpha_pp_ = 0.0, alpha_pw_ = 0.0;
};

using HertzMindlin = HertzMindlinLaw<false>;

}  // namespace tumbler
