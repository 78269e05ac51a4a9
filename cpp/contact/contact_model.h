#pragma once
//! The engine's contact law: the selected law type (contact_law.h), its per-pair tables and the
//! one place that dispatches on ContactLaw. The engine calls it at list rebuilds (pair tables),
//! in the step loop (pair and wall batches) and when it chooses dt (contact time).
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "contact/contact_batch.h"
#include "contact/contact_law.h"
#include "contact/hertz_mindlin.h"
#include "contact/linear_law.h"
#include "contact/wall_contact_batch.h"
#include "core/contact_params.h"
#include "core/materials.h"
#include "core/shared_array.h"

namespace tumbler {

class ContactModel {
  public:
    ContactModel() = default;
    //! Validates p and the materials (std::invalid_argument) and sets up the selected law for
    //! the pair table; without a table, the one material of p (MaterialTable::single).
    explicit ContactModel(const ContactParams& p);
    ContactModel(const ContactParams& p, const MaterialTable& materials);

    const ContactParams& params() const { return params_; }
    const MaterialTable& materials() const { return materials_; }
    //! Whether the pairs of materials differ (the law runs with per-contact tables).
    bool tabled() const { return tabled_; }

    //! f(law) with the selected law type: the one dispatch. A new law adds one case here (and
    //! its tabled variant).
    template <class F>
    decltype(auto) with_law(F&& f) const {
        switch (params_.law) {
            case ContactLaw::kHertzMindlin:
                return tabled_ ? f(hertz_tabled_) : f(hertz_);
            case ContactLaw::kLinear:
            default:
                return tabled_ ? f(linear_tabled_) : f(linear_);
        }
    }

    //! The law's tables for Verlet pairs [0, pairs) (row[p], partner[p]) and each pair's
    //! effective rolling inertia (and, tabled, its mu and r0); at list rebuilds. particles:
    //! masses, radii and materials; inv_inertia (N,) [1/(kg m^2)].
    void update_pairs(const std::int32_t* row, const std::int32_t* partner, std::size_t pairs,
                      const ParticleMaterials& particles, const double* inv_inertia);
    //! Whether the selected law keeps a tangential spring per pair (then the engine keeps a
    //! PairHistory aligned with its Verlet list).
    bool has_pair_history() const { return pair_spring_; }
    //! The law over pair contacts [0, count), found among Verlet pairs [first_pair, last_pair).
    //! particles: v, w (N, 3) [m/s], [rad/s], radius and inv_inertia (N,) [m],
    //! [1/(kg m^2)]. springs: with has_pair_history(), the
    //! (pairs, 3) springs of the list: those of the batch's contacts are advanced, those of the
    //! other pairs of the range (not touching: the contact ended) set to zero; otherwise unused.
    //! Returns the largest overlap - overlap_limit x smaller radius [m] if positive, else 0.
    double evaluate_pairs(ContactBatch& b, std::size_t count, const ParticleArrays& particles,
                          double dt, double overlap_limit, double* springs, std::int32_t first_pair,
                          std::int32_t last_pair) const;
    //! The law over contacts [0, count) with wall `wall` (a WallId's index: its material is
    //! materials().wall_material(wall)) (kinematics, springs and stop rates set);
    //! particles: w (N, 3) [rad/s] and radius (N,) [m] are read; materials: masses, radii and
    //! material ids.
    void evaluate_walls(WallContactBatch& b, std::size_t count, const ParticleMaterials& materials,
                        const ParticleArrays& particles, std::size_t wall, double dt) const;
    //! f(std::integral_constant<int, RollingKernel>) for the selected rolling law (RollingLaw),
    //! kRollNone when no pair of materials and no wall has a rolling resistance.
    template <class F>
    decltype(auto) with_rolling(F&& f) const {
        if (!rolling_) return f(std::integral_constant<int, kRollNone>{});
        if (params_.rolling_law == RollingLaw::kOwnSpin)
            return f(std::integral_constant<int, kRollOwnSpin>{});
        return f(std::integral_constant<int, kRollRelative>{});
    }
    //! The shortest contact time of the law for these scales [s], over all pairs of materials.
    double contact_time(const ContactTimeScales& s) const {
        return with_law([&](const auto& law) { return law.contact_time(s, pair_spring_); });
    }
    // Elastic energies [J] (diagnostics) of materials a and b (a wall: material a at `wall`, a
    // WallId's index).
    double pair_energy(int a, int b, double ri, double rj, double overlap) const {
        return with_law([&](const auto& law) { return law.pair_energy(a, b, ri, rj, overlap); });
    }
    double wall_normal_energy(int a, std::size_t wall, double r, double overlap) const {
        const int w = materials_.wall_material(wall);
        return with_law([&](const auto& law) { return law.wall_normal_energy(a, w, r, overlap); });
    }
    double wall_spring_energy(int a, std::size_t wall, double r, double overlap, double s2) const {
        const int w = materials_.wall_material(wall);
        return with_law(
            [&](const auto& law) { return law.wall_spring_energy(a, w, r, overlap, s2); });
    }
    //! The tangential spring between particles of a law with pair history, |s|^2 = s2 [m^2].
    double pair_spring_energy(int a, int b, double ri, double rj, double overlap, double s2) const {
        if (!pair_spring_) return 0.0;  // no spring between particles
        return with_law(
            [&](const auto& law) { return law.pair_spring_energy(a, b, ri, rj, overlap, s2); });
    }

  private:
    ContactParams params_;
    MaterialTable materials_;
    bool tabled_ = false;
    bool cohesive_ = false;     //!< Cohesion::kDmt: a pull-off force per contact
    bool pair_spring_ = false;  //!< the static spring between particles (with history)
    bool rolling_ = true;       //!< some pair of materials or wall has r0 > 0
    // Only the selected law is set up (Hertz-Mindlin's costs an integration per pair of
    // materials).
    LinearSpringDashpot linear_;
    LinearSpringDashpotLaw<true> linear_tabled_;
    HertzMindlin hertz_;
    HertzMindlinLaw<true> hertz_tabled_;
    //! Per Verlet pair: the law's tables (kPairTables of them), the effective inertia and,
    //! tabled, the pair's mu and r0 (and with cohesion its pull-off force 2 pi w R* [N]).
    AlignedVector<double> tables_[3], inertia_eff_, mu_, r0_, pull_off_;
};

}  // namespace tumbler
