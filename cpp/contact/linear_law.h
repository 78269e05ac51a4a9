#pragma once
//! The paper's contact law (Dury & Ristow 1998; docs/model.md, "Contact laws") as a contact-law
//! type (contact_law.h): linear spring-dashpot normal force, clamped so that it never attracts
//! (normal_force.h), with gamma_n = 2 x sqrt(k_n m_eff) and the damping ratio x inverted from the
//! restitution for the clamped law (restitution.h); the wall's static-friction spring is k_s (2/7
//! k_n unless set). The template for a new law: copy this type and change what differs.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "contact/normal_force.h"
#include "contact/restitution.h"
#include "contact/wall_contact_batch.h"
#include "core/materials.h"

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

//! What the laws read of the particles to set up their coefficients: (N,) masses [kg], radii
//! [m] and material ids (indices into the MaterialTable).
struct ParticleMaterials {
    const double* mass;
    const double* radius;
    const std::int32_t* material;
};

//! kTabled: each pair of materials its own coefficients (a MaterialTable that is not
//! uniform), carried per Verlet pair and per wall contact; otherwise the one material's as
//! constants of the law, as before materials existed (the same floating-point operations).
template <bool kTabled_>
class LinearSpringDashpotLaw {
  public:
    static constexpr bool kTabled = kTabled_;  //!< per-contact tables of the pair table
    // Per-contact coefficients: c0 = gamma_n [kg/s]; tabled also c1 = k_n [N/m] and c2 = the
    // static-friction spring k_s [N/m] (at walls; between particles with the static spring).
    static constexpr int kPairTables = kTabled ? 3 : 1;
    static constexpr int kWallCoefficients = kTabled ? 3 : 1;
    //! The law's own tangential part between particles: viscous friction, no history.
    static constexpr bool kPairHistory = false;

    LinearSpringDashpotLaw() = default;
    explicit LinearSpringDashpotLaw(const MaterialTable& t) : table_(t) {
        for (int a = 0; a < t.n_materials(); ++a) {
            for (int b = 0; b < t.n_materials(); ++b) {
                const PairCoefficients& c = t.pair(a, b);
                pair_.push_back(
                    {c.k_n, damping_ratio_for_restitution(c.restitution), c.wall_spring()});
            }
            for (int w = 0; w < t.n_wall_materials(); ++w) {
                const PairCoefficients& c = t.wall(a, w);
                wall_.push_back(
                    {c.k_n, damping_ratio_for_restitution(c.restitution), c.wall_spring()});
            }
        }
        // The one material's constants (the single-material loop): the pair (0, 0) and the
        // cylinder's wall material, the same for every wall when the table is uniform.
        const Class& pp = pair_[0];
        const Class& pw = wall_[t.wall_index(0, t.wall_materials()[0])];
        k_n_ = pp.k_n;
        x_pp_ = pp.x;
        x_pw_ = pw.x;
        k_s_ = pw.k_s;
        k_s_pair_ = pp.k_s;
        gamma_scale_ = 2.0 * x_pw_ * std::sqrt(pw.k_n);
    }

    //! gamma_n (and, tabled, k_n) of Verlet pair p (particles i, j) into tables[.][p].
    void pair_coefficients(const ParticleMaterials& in, std::int32_t i, std::int32_t j,
                           std::size_t p, double* const* tables) const {
        const double m_eff = in.mass[i] * in.mass[j] / (in.mass[i] + in.mass[j]);
        if constexpr (kTabled) {
            const Class& c = pair_[table_.index(in.material[i], in.material[j])];
            tables[0][p] = 2.0 * c.x * std::sqrt(c.k_n * m_eff);
            tables[1][p] = c.k_n;
            tables[2][p] = c.k_s;
        } else {
            tables[0][p] = 2.0 * x_pp_ * std::sqrt(k_n_ * m_eff);
        }
    }
    //! The wall's mass is infinite: the particle's own sets the damping. wall_material: the
    //! wall's index in the MaterialTable (used when tabled).
    void wall_coefficients(WallContactBatch& b, std::size_t count, const ParticleMaterials& in,
                           int wall_material) const {
        if constexpr (kTabled) {
            for (std::size_t k = 0; k < count; ++k) {
                const std::int32_t i = b.index[k];
                const Class& c = wall_[table_.wall_index(in.material[i], wall_material)];
                b.c0[k] = 2.0 * c.x * std::sqrt(c.k_n) * std::sqrt(in.mass[i]);
                b.c1[k] = c.k_n;
                b.c2[k] = c.k_s;
            }
        } else {
            (void)wall_material;
            for (std::size_t k = 0; k < count; ++k)
                b.c0[k] = gamma_scale_ * std::sqrt(in.mass[b.index[k]]);
        }
    }

    double normal_force(double gamma_n, double k_n, double, double overlap, double v_n) const {
        return tumbler::normal_force(kTabled ? k_n : k_n_, gamma_n, overlap, v_n);
    }
    double normal_damping(double gamma_n, double, double, double) const { return gamma_n; }
    double wall_spring(double, double, double k_s, double) const { return kTabled ? k_s : k_s_; }
    //! With the static spring between particles (TangentialLaw::kStaticSpring): k_s of the
    //! pair's entry, 2/7 k_n unless set.
    double pair_spring(double, double, double k_s, double) const {
        return kTabled ? k_s : k_s_pair_;
    }

    //! Docs/model.md, "Time step": the damped contact time of the lightest pair and of the
    //! lightest particle at a wall, and the period of the wall's tangential spring on the
    //! contact point (effective mass 2/7 m of a sphere rolling without slip), the shortest
    //! over the pairs of materials. Independent of the impact speed.
    //! pair_spring: particles carry the static spring too (its period on the pair's contact
    //! point, effective mass 2/7 m*, counts then).
    double contact_time(const ContactTimeScales& s, bool pair_spring = false) const {
        constexpr double kPi = 3.14159265358979323846;
        double shortest = std::numeric_limits<double>::infinity();
        for (const Class& c : pair_) {
            shortest = std::min(shortest, tumbler::contact_time(c.k_n, s.m_pair, c.x));
            if (pair_spring && c.k_s > 0.0)
                shortest = std::min(shortest, kPi * std::sqrt((2.0 / 7.0) * s.m_pair / c.k_s));
        }
        for (const Class& c : wall_) {
            const double tangential = c.k_s > 0.0 ? kPi * std::sqrt((2.0 / 7.0) * s.m_wall / c.k_s)
                                                  : std::numeric_limits<double>::infinity();
            shortest =
                std::min({shortest, tumbler::contact_time(c.k_n, s.m_wall, c.x), tangential});
        }
        return shortest;
    }

    // Elastic energies [J] (diagnostics) of a contact between materials a and b (a wall:
    // material a at wall material w): the normal spring, and the wall's static-friction
    // spring stretched by |s| = sqrt(s2).
    double pair_energy(int a, int b, double, double, double overlap) const {
        return 0.5 * pair_[table_.index(a, b)].k_n * overlap * overlap;
    }
    double wall_normal_energy(int a, int w, double, double overlap) const {
        return 0.5 * wall_[table_.wall_index(a, w)].k_n * overlap * overlap;
    }
    double wall_spring_energy(int a, int w, double, double, double s2) const {
        return 0.5 * wall_[table_.wall_index(a, w)].k_s * s2;
    }
    double pair_spring_energy(int a, int b, double, double, double, double s2) const {
        return 0.5 * pair_[table_.index(a, b)].k_s * s2;
    }

  private:
    //! One pair of materials: k_n [N/m], the damping ratio x and (walls) k_s [N/m].
    struct Class {
        double k_n, x, k_s;
    };
    MaterialTable table_;
    std::vector<Class> pair_, wall_;  //!< MaterialTable::index / wall_index order
    double k_n_ = 0.0;                //!< [N/m]
    double x_pp_ = 0.0;               //!< damping ratio between particles
    double x_pw_ = 0.0;               //!< at the walls
    double k_s_ = 0.0;                //!< wall static-friction spring [N/m]
    double k_s_pair_ = 0.0;           //!< the static spring between particles, if used [N/m]
    double gamma_scale_ = 0.0;        //!< wall gamma_n = gamma_scale sqrt(m) [kg/s]
};

//! The paper's law with one material (and, tabled, with a pair table).
using LinearSpringDashpot = LinearSpringDashpotLaw<false>;

}  // namespace tumbler
