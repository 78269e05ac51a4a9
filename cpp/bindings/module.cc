//! The compiled module tumbler._core: one export function per concern, called here.
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace tumbler::bindings {
void export_contact(py::module_& m);
void export_engine(py::module_& m);
}  // namespace tumbler::bindings

PYBIND11_MODULE(_core, m) {
    m.doc() = "tumbler's C++ DEM core (use the tumbler package, not this module directly)";
    tumbler::bindings::export_contact(m);
    tumbler::bindings::export_engine(m);
}
