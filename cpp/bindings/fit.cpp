/// @file fit.cpp
/// @brief Bindings of fit.h: the relative least-squares fit of eq. (2).
#include "common.h"

#include "../saucepan/fit.h"

namespace saucepan {
namespace bindings {

void bindFit(py::module_& m)
{
    m.def(
        "fit_herschel_bulkley",
        [](const std::vector<double>& rates, const std::vector<double>& stresses, double hMin, double hMax) {
            fit::FitResult r = fit::fitHerschelBulkley(rates, stresses, hMin, hMax);
            py::dict d;
            d["h"] = r.params.h;
            d["eta"] = r.params.eta;
            d["sigma_y"] = r.params.sigmaY;
            d["relative_error"] = r.relativeError;
            d["objective"] = r.objective;
            return d;
        },
        py::arg("rates"), py::arg("stresses"), py::arg("h_min") = 0.02, py::arg("h_max") = 3.0,
        "Relative least-squares fit of eq. (2) with sigma_y >= 0.");
}

} // namespace bindings
} // namespace saucepan
