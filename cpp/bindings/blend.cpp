/// @file blend.cpp
/// @brief Bindings of blend.h: the blending models (eq. 18), the Blender, one-off blends and mixture densities.
#include "common.h"

#include "../saucepan/blend.h"

#include <tuple>

namespace saucepan {
namespace bindings {

namespace {

/// (name, h [-], eta [Pa s^h], sigma_y [Pa]) rows, as Python gives constituents.
using Rows = std::vector<std::tuple<std::string, double, double, double>>;

std::vector<Constituent> toConstituents(const Rows& rows)
{
    std::vector<Constituent> out;
    for (const auto& [name, h, eta, sigmaY] : rows) out.push_back({name, {h, eta, sigmaY}});
    return out;
}

/// (n, 3) rows of h [-], eta [Pa s^h], sigma_y [Pa].
py::array_t<double> toArray(const std::vector<HerschelBulkley>& v)
{
    py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t(3)});
    auto m = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < v.size(); ++i) m(i, 0) = v[i].h, m(i, 1) = v[i].eta, m(i, 2) = v[i].sigmaY;
    return a;
}

} // namespace

void bindBlend(py::module_& m)
{
    py::class_<blend::Model>(m, "Model", "A blending model: a map F of eq. (18).")
        .def_static("by_name", &blend::Model::byName, py::arg("name"))
        .def_static("names", &blend::Model::names)
        .def_static("general", &blend::Model::general, py::arg("q"), py::arg("p"), py::arg("f_terms"),
                    "The section 4.5 family: F = (h^q, eta^f(h), sigma_Y^p), f(h) = sum c h^k over (k, c) terms; "
                    "q = 0 or p = 0 mean ln.")
        .def_readonly("name", &blend::Model::name)
        .def_readonly("q", &blend::Model::q)
        .def_readonly("p", &blend::Model::p)
        .def_readonly("f_terms", &blend::Model::fTerms)
        .def_property_readonly("eta_warp", [](const blend::Model& mo) {
            switch (mo.etaWarp) {
            case blend::EtaWarp::Log: return "log";
            case blend::EtaWarp::Refutas: return "refutas";
            default: return "power";
            }
        })
        .def("f", [](const blend::Model& mo, F64 h) { return mapArray(h, [&](double x) { return mo.f(x); }); },
             py::arg("h"), "The exponent f(h) of eq. (30) [-].")
        .def("describe", &blend::Model::describe)
        .def("__repr__", [](const blend::Model& mo) { return "<Model " + mo.name + ": " + mo.describe() + ">"; });

    py::class_<blend::Blender>(m, "Blender", "A fixed set of constituents under one model; F(M_i) cached.")
        .def(py::init([](const Rows& rows, const blend::Model& model) {
                 return blend::Blender(toConstituents(rows), model);
             }),
             py::arg("constituents"), py::arg("model"),
             "constituents: list of (name, h [-], eta [Pa s^h], sigma_y [Pa]).")
        .def_property_readonly("size", &blend::Blender::size)
        .def("blend", &blend::Blender::blend, py::arg("weights"), "Blend with mass weights (>= 0, sum > 0).")
        .def(
            "blend_many",
            [](const blend::Blender& b, F64 alpha) {
                if (alpha.ndim() != 2 || static_cast<std::size_t>(alpha.shape(1)) != b.size())
                    throw DomainError("blend_many: alpha must be an (n, " + std::to_string(b.size()) + ") array");
                const std::size_t n = alpha.shape(0);
                std::vector<HerschelBulkley> out(n);
                withoutGil([&] { b.blendMany(alpha.data(), n, out.data()); });
                return toArray(out);
            },
            py::arg("alpha"),
            "Blend n rows of mass fractions (n by size; rows normalised) in parallel; returns (n, 3): h, eta, sigma_y.");

    m.def(
        "blend",
        [](const Rows& rows, const std::vector<double>& w, const blend::Model& model) {
            return blend::blendOnce(toConstituents(rows), w, model);
        },
        py::arg("constituents"), py::arg("weights"), py::arg("model"),
        "Blend constituents (name, h, eta, sigma_y) with mass weights; zero-weight constituents are dropped (eq. 5).");
    m.def("blend_density", &blend::density, py::arg("fractions"), py::arg("densities"),
          "Density [kg/m^3] of a volume-additive mixture: 1/rho = sum_i fractions[i] / densities[i] (section 4), "
          "fractions: mass fractions [-] (>= 0, not all zero), densities [kg/m^3] (> 0), one each per constituent.");
    m.def("blend_surface_tension", &blend::surfaceTension, py::arg("fractions"), py::arg("surface_tensions"),
          "Surface tension gamma [N/m] of a mixture, the mean by mass fraction: sum_i fractions[i] "
          "surface_tensions[i] / sum_i fractions[i] (the solver's rule per particle); fractions: mass fractions [-] "
          "(>= 0, not all zero), surface_tensions [N/m] (>= 0), one each per constituent.");
    m.def("nonlinear_h_domain", &blend::nonlinearHDomain,
          "The open interval of h where the paper's f(h) of eq. (31) is negative.");
    m.attr("SIGMA_Y_FLOOR") = blend::kSigmaYFloor;
}

} // namespace bindings
} // namespace saucepan
