#include "contact/contact_model.h"

namespace tumbler {

namespace {
template <class Law, bool kRatio>
double run_pairs(const Law& law, ContactBatch& b, std::size_t count, const double* v,
                 const double* w, const double* radius, const double* inertia_eff,
                 const double* const* tables, const ContactParams& p, double dt,
                 double overlap_limit) {
    const ViscousCoulomb<kRatio> tangential{p.gamma_s, p.mu};
    return run_contact_law(law, tangential, b, count, ParticleArrays{v, w, radius}, tables,
                           inertia_eff, p.rolling_r0, dt, overlap_limit);
}
}  // namespace

ContactModel::ContactModel(const ContactParams& p) : params_(p) {
    validate(p);
    if (p.law == ContactLaw::kHertzMindlin)
        hertz_ = HertzMindlin(p);
    else
        linear_ = LinearSpringDashpot(p);
}

void ContactModel::update_pairs(const std::int32_t* row, const std::int32_t* partner,
                                std::size_t pairs, const double* mass, const double* radius,
                                const double* inv_inertia) {
    inertia_eff_.resize(pairs);
    with_law([&](const auto& law) {
        constexpr int kTables = std::decay_t<decltype(law)>::kPairTables;
        for (int t = 0; t < kTables; ++t) tables_[t].resize(pairs);
        double* tables[2] = {tables_[0].data(), tables_[1].data()};
        for (std::size_t p = 0; p < pairs; ++p) {
            const std::int32_t i = row[p], j = partner[p];
            law.pair_coefficients(mass, radius, i, j, p, tables);
            inertia_eff_[p] = 1.0 / (inv_inertia[i] + inv_inertia[j]);
        }
    });
}

double ContactModel::evaluate_pairs(ContactBatch& b, std::size_t count, const double* v,
                                    const double* w, const double* radius, double dt,
                                    double overlap_limit) const {
    const double* tables[2] = {tables_[0].data(), tables_[1].data()};
    // gamma_s is one value or a multiple of each contact's normal damping: compiled for both.
    return with_law([&](const auto& law) {
        return params_.gamma_s < 0.0
                   ? run_pairs<std::decay_t<decltype(law)>, true>(law, b, count, v, w, radius,
                                                                  inertia_eff_.data(), tables,
                                                                  params_, dt, overlap_limit)
                   : run_pairs<std::decay_t<decltype(law)>, false>(law, b, count, v, w, radius,
                                                                   inertia_eff_.data(), tables,
                                                                   params_, dt, overlap_limit);
    });
}

void ContactModel::evaluate_walls(WallContactBatch& b, std::size_t count, const double* mass,
                                  const double* radius, double dt, bool end_wall) const {
#ifdef TUMBLER_MUTANT_NO_END_WALL_SPRING  // mutation check only: no end-wall friction
    const double mu = end_wall ? 0.0 : params_.mu_wall;
#else
    (void)end_wall;
    const double mu = params_.mu_wall;
#endif
    const StaticSpring tangential{b.sx.data(), b.sy.data(), b.sz.data(), dt, mu};
    with_law([&](const auto& law) {
        law.wall_coefficients(b, count, mass, radius);
        run_contact_law(law, tangential, b, count, ParticleArrays{nullptr, nullptr, radius},
                        nullptr, nullptr, params_.rolling_r0, dt, 0.0);
    });
}

}  // namespace tumbler
