#include "contact/contact_model.h"

#include <algorithm>

namespace tumbler {

namespace {
constexpr double kPi = 3.14159265358979323846;

template <int kRolling, bool kTabled, bool kCohesive, bool kRatio, class Law>
double run_pairs(const Law& law, ContactBatch& b, std::size_t count,
                 const ParticleArrays& particles, const double* inertia_eff,
                 const double* const* tables, const FrictionAndAdhesion& friction, double gamma_s,
                 double dt, double overlap_limit) {
    const ViscousCoulomb<kRatio> tangential{gamma_s};
    return run_contact_law<kRolling, kTabled, kCohesive>(
        law, tangential, b, count, particles, tables, inertia_eff, friction, dt, overlap_limit);
}

//! Pairs with the static spring: the batch's springs gathered from the list's, the law run with
//! the static-friction spring, the springs written back. Every pair of the range not in the
//! batch is not touching: its contact has ended, and its spring is reset.
template <int kRolling, bool kTabled, bool kCohesive, class Law>
double run_pairs_with_history(const Law& law, ContactBatch& b, std::size_t count,
                              const ParticleArrays& particles, const double* inertia_eff,
                              const double* const* tables, const FrictionAndAdhesion& friction,
                              double dt, double overlap_limit, double* springs,
                              std::int32_t first_pair, std::int32_t last_pair) {
    const std::int32_t* bp = b.pair.data();
    double *sx = b.sx.data(), *sy = b.sy.data(), *sz = b.sz.data();
    for (std::size_t k = 0; k < count; ++k) {
        const double* s = springs + 3 * static_cast<std::size_t>(bp[k]);
        sx[k] = s[0];
        sy[k] = s[1];
        sz[k] = s[2];
    }
    std::fill(springs + 3 * static_cast<std::size_t>(first_pair),
              springs + 3 * static_cast<std::size_t>(last_pair), 0.0);
    const PairSpring tangential{sx, sy, sz, dt};
    const double worst = run_contact_law<kRolling, kTabled, kCohesive>(
        law, tangential, b, count, particles, tables, inertia_eff, friction, dt, overlap_limit);
    for (std::size_t k = 0; k < count; ++k) {
        double* s = springs + 3 * static_cast<std::size_t>(bp[k]);
        s[0] = sx[k];
        s[1] = sy[k];
        s[2] = sz[k];
    }
    return worst;
}
}  // namespace

ContactModel::ContactModel(const ContactParams& p) : ContactModel(p, MaterialTable::single(p)) {}

ContactModel::ContactModel(const ContactParams& p, const MaterialTable& materials)
    : params_(p),
      materials_(materials),
      // Cohesion needs each contact's pull-off force: the tabled loop carries it.
      tabled_(!materials.uniform() || p.cohesion != Cohesion::kNone),
      cohesive_(p.cohesion != Cohesion::kNone),
      pair_spring_(
          p.tangential_law == TangentialLaw::kStaticSpring ||
          (p.tangential_law == TangentialLaw::kLawDefault && p.law == ContactLaw::kHertzMindlin)) {
    validate(p);
    validate(materials);
    // Every r0 the loops can read: of each pair of materials and of each material at each wall
    // material (the single-material loops read those of material 0).
    rolling_ = false;
    for (int a = 0; a < materials.n_materials(); ++a) {
        for (int b = 0; b < materials.n_materials(); ++b)
            rolling_ = rolling_ || materials.pair(a, b).rolling_r0 != 0.0;
        for (int w = 0; w < materials.n_wall_materials(); ++w)
            rolling_ = rolling_ || materials.wall(a, w).rolling_r0 != 0.0;
    }
    if (p.law == ContactLaw::kHertzMindlin) {
        if (tabled_)
            hertz_tabled_ = HertzMindlinLaw<true>(materials, p.hertz_damping);
        else
            hertz_ = HertzMindlin(materials, p.hertz_damping);
    } else if (tabled_) {
        linear_tabled_ = LinearSpringDashpotLaw<true>(materials);
    } else {
        linear_ = LinearSpringDashpot(materials);
    }
}

void ContactModel::update_pairs(const std::int32_t* row, const std::int32_t* partner,
                                std::size_t pairs, const ParticleMaterials& particles,
                                const double* inv_inertia) {
    inertia_eff_.resize(pairs);
    if (tabled_) {
        mu_.resize(pairs);
        r0_.resize(pairs);
    }
    if (cohesive_) pull_off_.resize(pairs);
    with_law([&](const auto& law) {
        constexpr int kTables = std::decay_t<decltype(law)>::kPairTables;
        for (int t = 0; t < kTables; ++t) tables_[t].resize(pairs);
        double* tables[3] = {tables_[0].data(), tables_[1].data(), tables_[2].data()};
        for (std::size_t p = 0; p < pairs; ++p) {
            const std::int32_t i = row[p], j = partner[p];
            law.pair_coefficients(particles, i, j, p, tables);
            inertia_eff_[p] = 1.0 / (inv_inertia[i] + inv_inertia[j]);
        }
    });
    if (tabled_)
        for (std::size_t p = 0; p < pairs; ++p) {
            const std::int32_t i = row[p], j = partner[p];
            const PairCoefficients& c =
                materials_.pair(particles.material[i], particles.material[j]);
            mu_[p] = c.mu;
            r0_[p] = c.rolling_r0;
            if (cohesive_) {
                const double ri = particles.radius[i], rj = particles.radius[j];
                pull_off_[p] = 2.0 * kPi * c.work_of_adhesion * (ri * rj / (ri + rj));
            }
        }
}

double ContactModel::evaluate_pairs(ContactBatch& b, std::size_t count,
                                    const ParticleArrays& particles, double dt,
                                    double overlap_limit, double* springs, std::int32_t first_pair,
                                    std::int32_t last_pair) const {
    const double* tables[3] = {tables_[0].data(), tables_[1].data(), tables_[2].data()};
    const PairCoefficients& one = materials_.pair(0, 0);
    const FrictionAndAdhesion friction{one.mu, one.rolling_r0, mu_.data(), r0_.data(),
                                       pull_off_.data()};
    const double gamma_s = params_.gamma_s;
    return with_rolling([&](auto rolling) {
        constexpr int kRolling = decltype(rolling)::value;
        return with_law([&](const auto& law) {
            using Law = std::decay_t<decltype(law)>;
            constexpr bool kTabled = Law::kTabled;
            const auto run = [&](auto cohesive) {
                constexpr bool kCohesive = decltype(cohesive)::value;
                if (pair_spring_)
                    return run_pairs_with_history<kRolling, kTabled, kCohesive>(
                        law, b, count, particles, inertia_eff_.data(), tables, friction, dt,
                        overlap_limit, springs, first_pair, last_pair);
                // gamma_s is one value or a multiple of each contact's normal damping:
                // compiled for both.
                return gamma_s < 0.0 ? run_pairs<kRolling, kTabled, kCohesive, true>(
                                           law, b, count, particles, inertia_eff_.data(), tables,
                                           friction, gamma_s, dt, overlap_limit)
                                     : run_pairs<kRolling, kTabled, kCohesive, false>(
                                           law, b, count, particles, inertia_eff_.data(), tables,
                                           friction, gamma_s, dt, overlap_limit);
            };
            if constexpr (kTabled) {  // cohesion runs only in the tabled loop
                if (cohesive_) return run(std::true_type{});
            }
            return run(std::false_type{});
        });
    });
}

void ContactModel::evaluate_walls(WallContactBatch& b, std::size_t count,
                                  const ParticleMaterials& materials,
                                  const ParticleArrays& particles, std::size_t wall,
                                  double dt) const {
    const WallSpring tangential{b.sx.data(), b.sy.data(), b.sz.data(), dt};
    const int w = materials_.wall_material(wall);
    const PairCoefficients& one = materials_.wall(0, w);
    FrictionAndAdhesion friction{one.mu, one.rolling_r0};
    if (tabled_) {
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            const PairCoefficients& c = materials_.wall(materials.material[i], w);
            b.mu[k] = c.mu;
            b.r0[k] = c.rolling_r0;
            // The wall's radius is infinite: R* is the bead's.
            if (cohesive_) b.pull_off[k] = 2.0 * kPi * c.work_of_adhesion * materials.radius[i];
        }
        friction.mu_table = b.mu.data();
        friction.r0_table = b.r0.data();
        friction.pull_off_table = b.pull_off.data();
    }
    with_rolling([&](auto rolling) {
        constexpr int kRolling = decltype(rolling)::value;
        with_law([&](const auto& law) {
            using Law = std::decay_t<decltype(law)>;
            law.wall_coefficients(b, count, materials, w);
            if constexpr (Law::kTabled) {
                if (cohesive_) {
                    run_contact_law<kRolling, true, true>(law, tangential, b, count, particles,
                                                          nullptr, nullptr, friction, dt, 0.0);
                    return;
                }
            }
            run_contact_law<kRolling, Law::kTabled>(law, tangential, b, count, particles, nullptr,
                                                    nullptr, friction, dt, 0.0);
        });
    });
}

}  // namespace tumbler
