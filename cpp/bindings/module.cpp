/// @file module.cpp
/// @brief saucepan._core: the pybind11 bindings of the C++ core, one file per module of the core (common.h lists
///        them); this one makes the module, calls each, and adds the module-wide thread and version calls. The
///        bindings are the only files that include Python headers; errors.cpp is the one place where the core's
///        exception family maps to Python built-ins.
#include "common.h"

#include <Eigen/Core>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace py = pybind11;
using namespace saucepan;

PYBIND11_MODULE(_core, m)
{
    m.doc() = "Saucepan's C++ core: blending (Nagasawa et al. 2019, section 4), fitting (eq. 2), OpenVDB output.";
    bindings::bindErrors(m);
    bindings::bindMaterial(m);
    bindings::bindBlend(m);
    bindings::bindFit(m);
    bindings::bindVdb(m);
    bindings::bindMpm(m);
    m.def("eigen_version", [] {
        return std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
               std::to_string(EIGEN_MINOR_VERSION);
    });
    m.def("set_num_threads", [](int n) {
#ifdef _OPENMP
        if (n < 1) throw DomainError("threads: must be >= 1, got " + std::to_string(n));
        omp_set_num_threads(n);
#endif
    }, py::arg("n"));
    m.def("openmp_max_threads", [] {
#ifdef _OPENMP
        return omp_get_max_threads();
#else
        return 1;
#endif
    });
}
