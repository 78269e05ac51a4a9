//! Contact parameters and the analytic collision relations.
#include <pybind11/pybind11.h>

#include "contact/restitution.h"
#include "core/contact_params.h"

namespace py = pybind11;

namespace tumbler::bindings {

void export_contact(py::module_& m) {
    py::class_<ContactParams>(m, "ContactParams")
        .def(py::init<>())
        .def_readwrite("k_n", &ContactParams::k_n)
        .def_readwrite("e_pp", &ContactParams::e_pp)
        .def_readwrite("e_pw", &ContactParams::e_pw)
        .def_readwrite("mu", &ContactParams::mu)
        .def_readwrite("mu_wall", &ContactParams::mu_wall)
        .def_readwrite("gamma_s", &ContactParams::gamma_s)
        .def_readwrite("k_s", &ContactParams::k_s)
        .def_readwrite("rolling_r0", &ContactParams::rolling_r0);
    m.def("damping_ratio_for_restitution", &damping_ratio_for_restitution, py::arg("e"),
          "Damping ratio x = gamma / (2 sqrt(k m_eff)) giving restitution e with the clamped law.");
    m.def("restitution_for_damping_ratio", &restitution_for_damping_ratio, py::arg("x"));
    m.def("contact_duration_for_damping_ratio", &contact_duration_for_damping_ratio, py::arg("x"),
          "Force-carrying contact duration in units of sqrt(m_eff / k).");
}

}  // namespace tumbler::bindings
