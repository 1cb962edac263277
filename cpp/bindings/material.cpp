/// @file material.cpp
/// @brief Bindings of material.h: HerschelBulkley, the parameters every other module passes around.
#include "common.h"

#include "../saucepan/material.h"

namespace saucepan {
namespace bindings {

void bindMaterial(py::module_& m)
{
    py::class_<HerschelBulkley>(m, "HerschelBulkley",
                                "Herschel-Bulkley parameters in simple-shear (rheometer) space, eq. (1).")
        .def(py::init([](double h, double eta, double sigmaY) { return HerschelBulkley{h, eta, sigmaY}; }),
             py::arg("h"), py::arg("eta"), py::arg("sigma_y"))
        .def_readwrite("h", &HerschelBulkley::h, "Herschel-Bulkley power [-]")
        .def_readwrite("eta", &HerschelBulkley::eta, "consistency [Pa s^h]")
        .def_readwrite("sigma_y", &HerschelBulkley::sigmaY, "yield stress [Pa]")
        .def("stress",
             [](const HerschelBulkley& p, F64 rate) { return mapArray(rate, [&](double r) { return p.stress(r); }); },
             py::arg("rate"), "Shear stress [Pa] at shear rate [1/s], eq. (1).")
        .def("__repr__", [](const HerschelBulkley& p) {
            return "HerschelBulkley(h=" + internal::fmt(p.h) + ", eta=" + internal::fmt(p.eta) +
                   ", sigma_y=" + internal::fmt(p.sigmaY) + ")";
        });
}

} // namespace bindings
} // namespace saucepan
