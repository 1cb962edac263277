/// @file common.h
/// @brief What the binding files of saucepan._core share: the numpy array types they take, the helpers that check
///        and make arrays and reprs, and the bind functions module.cpp calls, one per module of the core.
#pragma once

#include "../saucepan/errors.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <exception>
#include <initializer_list>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace saucepan {
namespace bindings {

namespace py = pybind11;

/// A float64 (float32) array argument: any array-like, converted to a C-contiguous array if it is not one.
using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;

/// The default of every cancel= argument: no CancelToken (None in Python).
inline const CancelToken* const kNoCancel = nullptr;

namespace gil {
/// Whether Python is finalising (no thread may take the GIL back then).
inline bool pythonFinalizing() noexcept
{
#if PY_VERSION_HEX >= 0x030D0000
    return Py_IsFinalizing() != 0;
#else
    return _Py_IsFinalizing() != 0;
#endif
}

/// Takes the GIL back after withoutGil's call, by a plain call and never from a destructor. If Python finalises
/// already, this thread waits for the process to end instead (as Python 3.14 does itself): Python 3.11 would end it
/// with pthread_exit, a forced unwind out of whatever called, and one that leaves a noexcept function (such as
/// py::gil_scoped_release's destructor) is std::terminate ("terminate called without an active exception",
/// SIGABRT: a bake stopped while a worker thread was still in the core, issue 31).
inline void retakeGil(PyThreadState* state)
{
    if (pythonFinalizing())
        for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
    PyEval_RestoreThread(state); // (may still end this thread if finalising starts now: no noexcept frame is above)
}
} // namespace gil

/// @brief @a fn() with the GIL released: every long call of the core goes through it. Whatever @a fn throws (a
///        Cancelled on a stop) is caught here, kept, and rethrown once the GIL is held again, so no exception is in
///        flight while the GIL is taken back and none crosses a noexcept frame (gil::retakeGil says why
///        py::gil_scoped_release is not used).
template <typename Fn> auto withoutGil(Fn&& fn) -> decltype(fn())
{
    using Result = decltype(fn());
    PyThreadState* state = PyEval_SaveThread();
    std::exception_ptr error;
    if constexpr (std::is_void_v<Result>) {
        try {
            fn();
        } catch (...) {
            error = std::current_exception();
        }
        gil::retakeGil(state);
        if (error) std::rethrow_exception(error);
    } else {
        std::optional<Result> result;
        try {
            result.emplace(fn());
        } catch (...) {
            error = std::current_exception();
        }
        gil::retakeGil(state);
        if (error) std::rethrow_exception(error);
        return std::move(*result);
    }
}

/// Throws DomainError naming @a name unless @a a is an (@a n, @a cols) array.
inline void checkRows(const py::array& a, py::ssize_t n, py::ssize_t cols, const char* name)
{
    if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != cols)
        throw DomainError(std::string(name) + ": must be an (n, " + std::to_string(cols) + ") array");
}

/// A numpy view of @a a, C-contiguous with @a shape (its product is a.size()), zero-copy: it keeps @a owner, the
/// Python object that holds @a a, alive.
template <typename T> py::array arrayView(const py::object& owner, std::vector<T>& a, std::vector<py::ssize_t> shape)
{
    std::vector<py::ssize_t> strides(shape.size());
    py::ssize_t stride = sizeof(T);
    for (std::size_t d = shape.size(); d-- > 0;) {
        strides[d] = stride;
        stride *= shape[d];
    }
    return py::array_t<T>(std::move(shape), std::move(strides), a.data(), owner);
}

/// "Name(field=value, ...)", the repr of a result class; the values as given (numbers through internal::fmt).
inline std::string reprOf(const char* name, std::initializer_list<std::pair<const char*, std::string>> fields)
{
    std::string out = std::string(name) + "(";
    bool first = true;
    for (const auto& [field, value] : fields) {
        out += (first ? "" : ", ") + std::string(field) + "=" + value;
        first = false;
    }
    return out + ")";
}

/// Applies @a fn elementwise to a float array of any shape (a scalar gives a 0-d array, returned as a float).
template <typename Fn> py::object mapArray(F64 x, Fn fn)
{
    py::array_t<double> out(std::vector<py::ssize_t>(x.shape(), x.shape() + x.ndim()));
    const double* in = x.data();
    double* o = out.mutable_data();
    for (py::ssize_t i = 0; i < x.size(); ++i) o[i] = fn(in[i]);
    if (x.ndim() == 0) return py::float_(o[0]);
    return std::move(out);
}

void bindErrors(py::module_& m);   ///< errors.cpp: the exception table and CancelToken (errors.h)
void bindMaterial(py::module_& m); ///< material.cpp: HerschelBulkley (material.h)
void bindBlend(py::module_& m);    ///< blend.cpp: Model, Blender, blend, blend_density, blend_surface_tension (blend.h)
void bindFit(py::module_& m);      ///< fit.cpp: FitResult, fit_herschel_bulkley (fit.h)
void bindVdb(py::module_& m);      ///< vdb.cpp: the OpenVDB caches and their result classes (vdb/)
void bindMpm(py::module_& m);      ///< mpm.cpp: the MPM solver, its SDFs and kernel (mpm/)

} // namespace bindings
} // namespace saucepan
