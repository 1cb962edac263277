/// @file errors.cpp
/// @brief Bindings of errors.h: the one place where the core's exception family maps to Python built-ins, and
///        CancelToken.
#include "common.h"

#include "../saucepan/errors.h"
#include "../saucepan/mpm/solver.h"

namespace saucepan {
namespace bindings {

void bindErrors(py::module_& m)
{
    // The exception table: core type -> Python built-in base.
    static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
    static py::exception<DomainError> domainError(m, "DomainError", PyExc_ValueError);
    static py::exception<IoError> ioError(m, "IoError", PyExc_OSError);
    static py::exception<mpm::InstabilityError> instability(m, "InstabilityError", error.ptr());
    static py::exception<Cancelled> cancelled(m, "Cancelled", error.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const mpm::InstabilityError& e) {
            py::set_error(instability, e.what());
        } catch (const Cancelled& e) {
            py::set_error(cancelled, e.what());
        } catch (const DomainError& e) {
            py::set_error(domainError, e.what());
        } catch (const IoError& e) {
            py::set_error(ioError, e.what());
        } catch (const Error& e) {
            py::set_error(error, e.what());
        }
    });

    py::class_<CancelToken>(m, "CancelToken",
                            "A request to stop, set from any thread (cancel()) and polled by the long calls that take "
                            "it as cancel=: write_surface, write_points, write_mesh, mesh_sdf, Simulation.add_fill. "
                            "They raise Cancelled soon after (docs/scenes.md, Stopping a bake).")
        .def(py::init<>())
        .def("cancel", &CancelToken::cancel, "Ask every call polling this token to stop (any thread).")
        .def("reset", &CancelToken::reset, "Clear a cancel(), so that the token can be used again.")
        .def_property_readonly("cancelled", &CancelToken::cancelled);
}

} // namespace bindings
} // namespace saucepan
