//! Contact parameters, the defaults (core/defaults.h) and the analytic collision relations.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "contact/hertz_mindlin.h"
#include "contact/restitution.h"
#include "core/contact_params.h"
#include "core/defaults.h"
#include "core/materials.h"

namespace py = pybind11;

namespace tumbler::bindings {

namespace {
std::string law_name(ContactLaw law) {
    return law == ContactLaw::kHertzMindlin ? "hertz_mindlin" : "linear";
}
ContactLaw law_from_name(const std::string& name) {
    if (name == "linear") return ContactLaw::kLinear;
    if (name == "hertz_mindlin") return ContactLaw::kHertzMindlin;
    throw std::invalid_argument("law must be 'linear' or 'hertz_mindlin', got '" + name + "'");
}
std::string rolling_name(RollingLaw rolling) {
    return rolling == RollingLaw::kOwnSpin ? "own_spin" : "relative";
}
RollingLaw rolling_from_name(const std::string& name) {
    if (name == "relative") return RollingLaw::kRelative;
    if (name == "own_spin") return RollingLaw::kOwnSpin;
    throw std::invalid_argument("rolling_law must be 'relative' or 'own_spin', got '" + name + "'");
}
}  // namespace

void export_contact(py::module_& m) {
    py::class_<ContactParams>(m, "ContactParams")
        .def(py::init<>())
        .def_property(
            "law", [](const ContactParams& p) { return law_name(p.law); },
            [](ContactParams& p, const std::string& name) { p.law = law_from_name(name); })
        .def_readwrite("k_n", &ContactParams::k_n)
        .def_readwrite("e_pp", &ContactParams::e_pp)
        .def_readwrite("e_pw", &ContactParams::e_pw)
        .def_readwrite("mu", &ContactParams::mu)
        .def_readwrite("mu_wall", &ContactParams::mu_wall)
        .def_readwrite("gamma_s", &ContactParams::gamma_s)
        .def_readwrite("k_s", &ContactParams::k_s)
        .def_readwrite("rolling_r0", &ContactParams::rolling_r0)
        .def_property(
            "rolling_law", [](const ContactParams& p) { return rolling_name(p.rolling_law); },
            [](ContactParams& p, const std::string& name) {
                p.rolling_law = rolling_from_name(name);
            })
        .def_readwrite("youngs_modulus", &ContactParams::youngs_modulus)
        .def_readwrite("poisson_ratio", &ContactParams::poisson_ratio)
        .def_readwrite("surface_energy", &ContactParams::surface_energy)
        .def_property(
            "tangential_law",
            [](const ContactParams& p) {
                switch (p.tangential_law) {
                    case TangentialLaw::kViscousCoulomb:
                        return std::string("viscous_coulomb");
                    case TangentialLaw::kStaticSpring:
                        return std::string("static_spring");
                    default:
                        return std::string("law_default");
                }
            },
            [](ContactParams& p, const std::string& name) {
                if (name == "law_default")
                    p.tangential_law = TangentialLaw::kLawDefault;
                else if (name == "viscous_coulomb")
                    p.tangential_law = TangentialLaw::kViscousCoulomb;
                else if (name == "static_spring")
                    p.tangential_law = TangentialLaw::kStaticSpring;
                else
                    throw std::invalid_argument(
                        "tangential_law must be 'law_default', 'viscous_coulomb' or "
                        "'static_spring', got '" +
                        name + "'");
            })
        .def_property(
            "cohesion",
            [](const ContactParams& p) {
                return std::string(p.cohesion == Cohesion::kDmt ? "dmt" : "none");
            },
            [](ContactParams& p, const std::string& name) {
                if (name == "none")
                    p.cohesion = Cohesion::kNone;
                else if (name == "dmt")
                    p.cohesion = Cohesion::kDmt;
                else
                    throw std::invalid_argument("cohesion must be 'none' or 'dmt', got '" + name +
                                                "'");
            })
        .def_property(
            "hertz_damping",
            [](const ContactParams& p) {
                return std::string(p.hertz_damping == HertzDamping::kPeers ? "peers" : "exact");
            },
            [](ContactParams& p, const std::string& name) {
                if (name == "exact")
                    p.hertz_damping = HertzDamping::kExact;
                else if (name == "peers")
                    p.hertz_damping = HertzDamping::kPeers;
                else
                    throw std::invalid_argument("hertz_damping must be 'exact' or 'peers', got '" +
                                                name + "'");
            });
    py::class_<PairCoefficients>(m, "PairCoefficients")
        .def(py::init<>())
        .def_readwrite("k_n", &PairCoefficients::k_n)
        .def_readwrite("k_s", &PairCoefficients::k_s)
        .def_readwrite("restitution", &PairCoefficients::restitution)
        .def_readwrite("mu", &PairCoefficients::mu)
        .def_readwrite("rolling_r0", &PairCoefficients::rolling_r0)
        .def_readwrite("e_star", &PairCoefficients::e_star)
        .def_readwrite("g_star", &PairCoefficients::g_star)
        .def_readwrite("work_of_adhesion", &PairCoefficients::work_of_adhesion)
        .def("__eq__", [](const PairCoefficients& a, const PairCoefficients& b) { return a == b; })
        .def("__repr__", [](const PairCoefficients& c) {
            return "PairCoefficients(k_n=" + std::to_string(c.k_n) +
                   ", k_s=" + std::to_string(c.k_s) +
                   ", restitution=" + std::to_string(c.restitution) +
                   ", mu=" + std::to_string(c.mu) + ", rolling_r0=" + std::to_string(c.rolling_r0) +
                   ", e_star=" + std::to_string(c.e_star) + ", g_star=" + std::to_string(c.g_star) +
                   ", work_of_adhesion=" + std::to_string(c.work_of_adhesion) + ")";
        });
    py::class_<MaterialTable>(m, "MaterialTable")
        .def(py::init<int, int>(), py::arg("n_materials"), py::arg("n_wall_materials"))
        .def_static("single", &MaterialTable::single, py::arg("contact"))
        .def_property_readonly("n_materials", &MaterialTable::n_materials)
        .def_property_readonly("n_wall_materials", &MaterialTable::n_wall_materials)
        .def("pair", &MaterialTable::pair, py::arg("a"), py::arg("b"))
        .def("wall", &MaterialTable::wall, py::arg("a"), py::arg("w"))
        .def("set_pair", &MaterialTable::set_pair, py::arg("a"), py::arg("b"), py::arg("c"))
        .def("set_wall", &MaterialTable::set_wall, py::arg("a"), py::arg("w"), py::arg("c"))
        .def_property(
            "wall_materials",
            [](const MaterialTable& t) {
                const auto& w = t.wall_materials();
                return py::make_tuple(w[0], w[1], w[2]);
            },
            [](MaterialTable& t, std::array<int, 3> w) { t.set_wall_materials(w); })
        .def_property("mesh_material", &MaterialTable::mesh_material,
                      &MaterialTable::set_mesh_material,
                      "The mesh wall's wall material (-1: the cylinder's).")
        .def("uniform", &MaterialTable::uniform)
        .def("validate", [](const MaterialTable& t) { validate(t); });
    m.def("hertz_peers_damping", &hertz_peers_damping, py::arg("e"),
          "The peers' Hertz damping alpha = sqrt(5) |ln e| / sqrt(ln^2 e + pi^2).");
    m.def("hertz_effective_modulus", &hertz_effective_modulus, py::arg("youngs_modulus"),
          py::arg("poisson_ratio"), "E* = Y / (2 (1 - nu^2)) of two spheres of one material [Pa].");
    m.def("hertz_effective_shear_modulus", &hertz_effective_shear_modulus,
          py::arg("youngs_modulus"), py::arg("poisson_ratio"),
          "G* = G / (2 (2 - nu)), G = Y / (2 (1 + nu)), of two spheres of one material [Pa].");
    // The defaults, defined once in C++ and read by python/tumbler.
    py::dict d;
    d["dt_fraction"] = defaults::kDtFraction;
    d["max_overlap_fraction"] = defaults::kMaxOverlapFraction;
    d["k_n"] = defaults::kNormalStiffness;
    d["e_pp"] = defaults::kRestitutionPair;
    d["e_pw"] = defaults::kRestitutionWall;
    d["mu"] = defaults::kFrictionPair;
    d["mu_wall"] = defaults::kFrictionWall;
    d["rolling_r0"] = defaults::kRollingLength;
    d["gamma_s_ratio"] = defaults::kTangentialDampingRatio;
    d["wall_spring_ratio"] = defaults::kWallSpringRatio;
    d["youngs_modulus"] = defaults::kYoungsModulus;
    d["poisson_ratio"] = defaults::kPoissonRatio;
    d["min_impact_speed"] = defaults::kMinImpactSpeed;
    m.attr("defaults") = d;
    m.def("damping_ratio_for_restitution", &damping_ratio_for_restitution, py::arg("e"),
          "Damping ratio x = gamma / (2 sqrt(k m_eff)) giving restitution e with the clamped law.");
    m.def("restitution_for_damping_ratio", &restitution_for_damping_ratio, py::arg("x"));
    m.def("contact_duration_for_damping_ratio", &contact_duration_for_damping_ratio, py::arg("x"),
          "Force-carrying contact duration in units of sqrt(m_eff / k).");
    m.def(
        "hertz_collision",
        [](double alpha) {
            const HertzCollision c = hertz_collision(alpha);
            return py::make_tuple(c.restitution, c.duration);
        },
        py::arg("alpha"),
        "(restitution, duration) of the clamped dimensionless Hertz-Tsuji collision with damping "
        "coefficient alpha; duration in units of (m*^2 / (k_hz^2 v))^(1/5).");
    m.def("hertz_damping_for_restitution", &hertz_damping_for_restitution, py::arg("e"),
          "Tsuji damping coefficient alpha giving restitution e with the clamped Hertz law.");
    m.def("hertz_elastic_duration", &hertz_elastic_duration,
          "Duration of the elastic Hertz collision in units of (m*^2 / (k_hz^2 v))^(1/5).");
}

}  // namespace tumbler::bindings
