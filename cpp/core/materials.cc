#include "core/materials.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace tumbler {

double hertz_effective_modulus(double youngs_modulus, double poisson_ratio) {
    return youngs_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio));
}

double hertz_effective_shear_modulus(double youngs_modulus, double poisson_ratio) {
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio)) / (2.0 * (2.0 - poisson_ratio));
}

MaterialTable::MaterialTable(int n_materials, int n_wall_materials)
    : n_(n_materials), n_wall_(n_wall_materials) {
    // Pair classes are counted in int32 indices per contact; a few hundred is plenty.
    if (n_materials < 1 || n_materials > 256)
        throw std::invalid_argument("n_materials must be in [1, 256], got " +
                                    std::to_string(n_materials));
    if (n_wall_materials < 1 || n_wall_materials > 256)
        throw std::invalid_argument("n_wall_materials must be in [1, 256], got " +
                                    std::to_string(n_wall_materials));
    pair_.resize(static_cast<std::size_t>(n_) * n_);
    wall_.resize(static_cast<std::size_t>(n_) * n_wall_);
}

MaterialTable MaterialTable::single(const ContactParams& p) {
    MaterialTable t(1, 1);
    PairCoefficients c;
    c.k_n = p.k_n;
    c.k_s = -1.0;  // between particles the linear law has no spring (viscous friction)
    c.restitution = p.e_pp;
    c.mu = p.mu;
    c.rolling_r0 = p.rolling_r0;
    c.e_star = hertz_effective_modulus(p.youngs_modulus, p.poisson_ratio);
    c.g_star = hertz_effective_shear_modulus(p.youngs_modulus, p.poisson_ratio);
    c.work_of_adhesion = 2.0 * p.surface_energy;
    t.set_pair(0, 0, c);
    c.k_s = p.k_s;
    c.restitution = p.e_pw;
    c.mu = p.mu_wall;
    t.set_wall(0, 0, c);
    return t;
}

void MaterialTable::check_material(int a) const {
    if (a < 0 || a >= n_)
        throw std::out_of_range("particle material " + std::to_string(a) + " not in [0, " +
                                std::to_string(n_) + ")");
}

void MaterialTable::check_wall_material(int w) const {
    if (w < 0 || w >= n_wall_)
        throw std::out_of_range("wall material " + std::to_string(w) + " not in [0, " +
                                std::to_string(n_wall_) + ")");
}

void MaterialTable::set_pair(int a, int b, const PairCoefficients& c) {
    check_material(a);
    check_material(b);
    pair_[index(a, b)] = c;
    pair_[index(b, a)] = c;
}

void MaterialTable::set_wall(int a, int w, const PairCoefficients& c) {
    check_material(a);
    check_wall_material(w);
    wall_[wall_index(a, w)] = c;
}

void MaterialTable::set_wall_materials(const std::array<int, 3>& w) {
    for (const int m : w) check_wall_material(m);
    wall_materials_ = w;
}

void MaterialTable::set_mesh_material(int w) {
    if (w >= 0) check_wall_material(w);
    mesh_material_ = w < 0 ? -1 : w;
}

bool MaterialTable::uniform() const {
    for (const auto& c : pair_)
        if (c != pair_[0]) return false;
    const PairCoefficients& first = wall(0, wall_materials_[0]);
    for (int a = 0; a < n_; ++a) {
        for (const int w : wall_materials_)
            if (wall(a, w) != first) return false;
        if (mesh_material_ >= 0 && wall(a, mesh_material_) != first) return false;
    }
    // The one-material loop has one stiffness for pairs and walls, as before materials.
    const PairCoefficients& pp = pair_[0];
    return pp.k_n == first.k_n && pp.e_star == first.e_star && pp.g_star == first.g_star;
}

namespace {
void check_entry(const PairCoefficients& c, const std::string& which, bool at_wall) {
    const auto fail = [&](const std::string& what) {
        throw std::invalid_argument(which + ": " + what);
    };
    if (!(std::isfinite(c.k_n) && c.k_n > 0.0)) fail("k_n must be finite and > 0 [N/m]");
    if (at_wall && !std::isfinite(c.k_s)) fail("k_s must be finite (or negative for 2/7 k_n)");
    if (!(std::isfinite(c.restitution) && c.restitution > 0.0 && c.restitution <= 1.0))
        fail("restitution must be in (0, 1]");
    if (!(std::isfinite(c.mu) && c.mu >= 0.0)) fail("mu must be finite and >= 0");
    if (!(std::isfinite(c.rolling_r0) && c.rolling_r0 >= 0.0))
        fail("rolling_r0 must be finite and >= 0 [m]");
    if (!(std::isfinite(c.e_star) && c.e_star > 0.0)) fail("e_star must be finite and > 0 [Pa]");
    if (!(std::isfinite(c.g_star) && c.g_star > 0.0)) fail("g_star must be finite and > 0 [Pa]");
    if (!(std::isfinite(c.work_of_adhesion) && c.work_of_adhesion >= 0.0))
        fail("work_of_adhesion must be finite and >= 0 [J/m^2]");
}
}  // namespace

void validate(const MaterialTable& t) {
    for (int a = 0; a < t.n_materials(); ++a) {
        for (int b = a; b < t.n_materials(); ++b)
            check_entry(t.pair(a, b),
                        "pair of materials " + std::to_string(a) + " and " + std::to_string(b),
                        false);
        for (int w = 0; w < t.n_wall_materials(); ++w)
            check_entry(t.wall(a, w),
                        "material " + std::to_string(a) + " at wall material " + std::to_string(w),
                        true);
    }
}

}  // namespace tumbler
