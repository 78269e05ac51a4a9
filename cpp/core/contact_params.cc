#include "core/contact_params.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace tumbler {

namespace {
void require(bool ok, const std::string& message) {
    if (!ok) throw std::invalid_argument(message);
}
}  // namespace

void validate(const ContactParams& p) {
    require(std::isfinite(p.k_n) && p.k_n > 0.0, "k_n must be finite and > 0 [N/m]");
    require(std::isfinite(p.e_pp) && p.e_pp > 0.0 && p.e_pp <= 1.0, "e_pp must be in (0, 1]");
    require(std::isfinite(p.e_pw) && p.e_pw > 0.0 && p.e_pw <= 1.0, "e_pw must be in (0, 1]");
    require(std::isfinite(p.mu) && p.mu >= 0.0, "mu must be finite and >= 0");
    require(std::isfinite(p.mu_wall) && p.mu_wall >= 0.0, "mu_wall must be finite and >= 0");
    require(std::isfinite(p.gamma_s),
            "gamma_s must be finite (negative: -gamma_s x the pair's gamma_n)");
    require(std::isfinite(p.k_s), "k_s must be finite (or negative for 2/7 k_n)");
    require(std::isfinite(p.rolling_r0) && p.rolling_r0 >= 0.0,
            "rolling_r0 must be finite and >= 0 [m]");
    require(p.rolling_law == RollingLaw::kRelative || p.rolling_law == RollingLaw::kOwnSpin,
            "rolling_law must be relative or own_spin");
    require(p.hertz_damping == HertzDamping::kExact || p.hertz_damping == HertzDamping::kPeers,
            "hertz_damping must be exact or peers");
    require(p.tangential_law == TangentialLaw::kLawDefault ||
                p.tangential_law == TangentialLaw::kViscousCoulomb ||
                p.tangential_law == TangentialLaw::kStaticSpring,
            "tangential_law must be law_default, viscous_coulomb or static_spring");
    require(p.cohesion == Cohesion::kNone || p.cohesion == Cohesion::kDmt,
            "cohesion must be none or dmt");
    require(std::isfinite(p.surface_energy) && p.surface_energy >= 0.0,
            "surface_energy must be finite and >= 0 [J/m^2]");
    require(p.law == ContactLaw::kLinear || p.law == ContactLaw::kHertzMindlin,
            "law must be linear or hertz_mindlin");
    require(std::isfinite(p.youngs_modulus) && p.youngs_modulus > 0.0,
            "youngs_modulus must be finite and > 0 [Pa]");
    // nu = 0.5 (incompressible) is excluded too: Y / (1 - nu^2) stays finite, but no granular
    // solid is incompressible and the limit is where rounding would matter.
    require(std::isfinite(p.poisson_ratio) && p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5,
            "poisson_ratio must be in (-1, 0.5)");
}

}  // namespace tumbler
