/// @file fit.cpp
/// @brief Bindings of fit.h: the relative least-squares fit of eq. (2) and its result.
#include "common.h"

#include "../saucepan/fit.h"

namespace saucepan {
namespace bindings {

void bindFit(py::module_& m)
{
    using fit::FitResult;
    py::class_<FitResult>(m, "FitResult", "What fit_herschel_bulkley found: the parameters and how well they fit.")
        .def_property_readonly("h", [](const FitResult& r) { return r.params.h; }, "Herschel-Bulkley power [-]")
        .def_property_readonly("eta", [](const FitResult& r) { return r.params.eta; }, "consistency [Pa s^h]")
        .def_property_readonly("sigma_y", [](const FitResult& r) { return r.params.sigmaY; }, "yield stress [Pa]")
        .def_readonly("relative_error", &FitResult::relativeError,
                      "per point, (model - measured) / measured [-], in the order of the rates")
        .def_readonly("objective", &FitResult::objective, "the sum of squared relative errors of eq. (2) [-]")
        .def("__repr__", [](const FitResult& r) {
            return reprOf("FitResult", {{"h", internal::fmt(r.params.h)}, {"eta", internal::fmt(r.params.eta)},
                                        {"sigma_y", internal::fmt(r.params.sigmaY)},
                                        {"objective", internal::fmt(r.objective)}});
        });

    m.def("fit_herschel_bulkley", &fit::fitHerschelBulkley, py::arg("rates"), py::arg("stresses"),
          py::arg("h_min") = 0.02, py::arg("h_max") = 3.0,
          "Relative least-squares fit of eq. (2) with sigma_y >= 0; returns a FitResult: h [-], eta [Pa s^h], "
          "sigma_y [Pa], relative_error (per point [-]) and objective [-].");
}

} // namespace bindings
} // namespace saucepan
