/// @file module.cpp
/// @brief saucepan._core: the pybind11 bindings of the C++ core. The only file that includes Python headers, and the
///        one place where the core's exception family maps to Python built-ins.
#include "../saucepan/blend.h"
#include "../saucepan/errors.h"
#include "../saucepan/fit.h"
#include "../saucepan/limits.h"
#include "../saucepan/mpm/solver.h"
#include "../saucepan/vdb/levelset.h"
#include "../saucepan/vdb/mesh.h"
#include "../saucepan/vdb/points.h"
#include "../saucepan/vdb/read.h"
#include "../saucepan/vdb/surface.h"

#include <Eigen/Core>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace py = pybind11;
using namespace saucepan;

void bindMpm(py::module_& m); // mpm.cpp

namespace {

std::vector<Constituent> toConstituents(const std::vector<std::tuple<std::string, double, double, double>>& rows)
{
    std::vector<Constituent> out;
    for (const auto& [name, h, eta, sigmaY] : rows) out.push_back({name, {h, eta, sigmaY}});
    return out;
}

/// Applies fn elementwise to a float array of any shape (a scalar gives a 0-d array, returned as a float).
template <typename Fn> py::object mapArray(py::array_t<double, py::array::c_style | py::array::forcecast> x, Fn fn)
{
    py::array_t<double> out(std::vector<py::ssize_t>(x.shape(), x.shape() + x.ndim()));
    const double* in = x.data();
    double* o = out.mutable_data();
    for (py::ssize_t i = 0; i < x.size(); ++i) o[i] = fn(in[i]);
    if (x.ndim() == 0) return py::float_(o[0]);
    return std::move(out);
}

py::array_t<double> toArray(const std::vector<HerschelBulkley>& v)
{
    py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t(3)});
    auto m = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < v.size(); ++i) m(i, 0) = v[i].h, m(i, 1) = v[i].eta, m(i, 2) = v[i].sigmaY;
    return a;
}

} // namespace

PYBIND11_MODULE(_core, m)
{
    m.doc() = "Saucepan's C++ core: blending (Nagasawa et al. 2019, section 4), fitting (eq. 2), OpenVDB output.";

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

    py::class_<HerschelBulkley>(m, "HerschelBulkley",
                                "Herschel-Bulkley parameters in simple-shear (rheometer) space, eq. (1).")
        .def(py::init([](double h, double eta, double sigmaY) { return HerschelBulkley{h, eta, sigmaY}; }),
             py::arg("h"), py::arg("eta"), py::arg("sigma_y"))
        .def_readwrite("h", &HerschelBulkley::h, "Herschel-Bulkley power [-]")
        .def_readwrite("eta", &HerschelBulkley::eta, "consistency [Pa s^h]")
        .def_readwrite("sigma_y", &HerschelBulkley::sigmaY, "yield stress [Pa]")
        .def("stress",
             [](const HerschelBulkley& p, py::array_t<double, py::array::c_style | py::array::forcecast> rate) {
                 return mapArray(rate, [&](double r) { return p.stress(r); });
             },
             py::arg("rate"), "Shear stress [Pa] at shear rate [1/s], eq. (1).")
        .def("__repr__", [](const HerschelBulkley& p) {
            return "HerschelBulkley(h=" + internal::fmt(p.h) + ", eta=" + internal::fmt(p.eta) +
                   ", sigma_y=" + internal::fmt(p.sigmaY) + ")";
        });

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
        .def("f",
             [](const blend::Model& mo, py::array_t<double, py::array::c_style | py::array::forcecast> h) {
                 return mapArray(h, [&](double x) { return mo.f(x); });
             },
             py::arg("h"),
             "The exponent f(h) of eq. (30) [-].")
        .def("describe", &blend::Model::describe)
        .def("__repr__", [](const blend::Model& mo) { return "<Model " + mo.name + ": " + mo.describe() + ">"; });

    py::class_<blend::Blender>(m, "Blender", "A fixed set of constituents under one model; F(M_i) cached.")
        .def(py::init([](const std::vector<std::tuple<std::string, double, double, double>>& rows,
                         const blend::Model& model) { return blend::Blender(toConstituents(rows), model); }),
             py::arg("constituents"), py::arg("model"),
             "constituents: list of (name, h [-], eta [Pa s^h], sigma_y [Pa]).")
        .def_property_readonly("size", &blend::Blender::size)
        .def("blend", &blend::Blender::blend, py::arg("weights"), "Blend with mass weights (>= 0, sum > 0).")
        .def(
            "blend_many",
            [](const blend::Blender& b, py::array_t<double, py::array::c_style | py::array::forcecast> alpha) {
                if (alpha.ndim() != 2 || static_cast<std::size_t>(alpha.shape(1)) != b.size())
                    throw DomainError("blend_many: alpha must be an (n, " + std::to_string(b.size()) + ") array");
                const std::size_t n = alpha.shape(0);
                std::vector<HerschelBulkley> out(n);
                {
                    py::gil_scoped_release release;
                    b.blendMany(alpha.data(), n, out.data());
                }
                return toArray(out);
            },
            py::arg("alpha"),
            "Blend n rows of mass fractions (n by size; rows normalised) in parallel; returns (n, 3): h, eta, sigma_y.");

    m.def(
        "blend",
        [](const std::vector<std::tuple<std::string, double, double, double>>& rows, const std::vector<double>& w,
           const blend::Model& model) { return blend::blendOnce(toConstituents(rows), w, model); },
        py::arg("constituents"), py::arg("weights"), py::arg("model"),
        "Blend constituents (name, h, eta, sigma_y) with mass weights; zero-weight constituents are dropped (eq. 5).");
    m.def("blend_density", &blend::density, py::arg("fractions"), py::arg("densities"),
          "Density [kg/m^3] of a volume-additive mixture: 1/rho = sum_i fractions[i] / densities[i] (section 4), "
          "fractions: mass fractions [-] (>= 0, not all zero), densities [kg/m^3] (> 0), one each per constituent.");
    m.def("nonlinear_h_domain", &blend::nonlinearHDomain,
          "The open interval of h where the paper's f(h) of eq. (31) is negative.");
    m.attr("SIGMA_Y_FLOOR") = blend::kSigmaYFloor;
    m.attr("MAX_CONSTITUENTS") = kMaxConstituents; // the most constituents one Simulation accepts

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

    m.def(
        "write_sphere_level_set",
        [](const std::string& path, const std::string& name, std::array<double, 3> c, double r, double vs,
           double hw) {
            py::gil_scoped_release release;
            return vdb::writeSphereLevelSet(path, name, c.data(), r, vs, hw);
        },
        py::arg("path"), py::arg("grid_name"), py::arg("center"), py::arg("radius"), py::arg("voxel_size"),
        py::arg("half_width") = 3.0, "Write a sphere level set [m] to an OpenVDB file; returns active voxels.");
    using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
    using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;
    auto checkRows = [](const py::array& a, py::ssize_t n, py::ssize_t cols, const char* name) {
        if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != cols)
            throw DomainError(std::string(name) + ": must be an (n, " + std::to_string(cols) + ") array");
    };
    m.def(
        "write_surface",
        [checkRows](const std::string& path, F64 x, F64 v, F32 mix, const std::vector<std::string>& labels,
                    double voxel, double spacing, double smoothing, double halfWidth, bool keepVolume,
                    const CancelToken* cancel) {
            const py::ssize_t n = x.ndim() == 2 ? x.shape(0) : 0;
            checkRows(x, n, 3, "positions");
            checkRows(v, n, 3, "velocities");
            checkRows(mix, n, static_cast<py::ssize_t>(labels.size()), "mixture");
            vdb::SurfaceSettings s{voxel, spacing, smoothing, halfWidth, keepVolume};
            vdb::SurfaceResult r;
            {
                py::gil_scoped_release release;
                r = vdb::writeSurface(path, x.data(), v.data(), mix.data(), n, labels, s, cancel);
            }
            py::dict out;
            out["active_voxels"] = r.activeVoxels;
            out["level"] = r.level;
            out["particle_volume"] = r.particleVolume;
            out["enclosed_volume"] = r.enclosedVolume;
            out["surfacing_s"] = r.buildSeconds;
            out["write_s"] = r.writeSeconds;
            return out;
        },
        py::arg("path"), py::arg("positions"), py::arg("velocities"), py::arg("mixture"), py::arg("labels"),
        py::arg("voxel_size"), py::arg("particle_spacing"), py::arg("smoothing_radius"), py::arg("half_width") = 3.0,
        py::arg("keep_volume") = true, py::arg("cancel") = static_cast<const CancelToken*>(nullptr),
        "Write grids surface (level set), velocity and mix_<label> to an OpenVDB file: an isosurface of the "
        "particles' volume fraction (each particle stands for particle_spacing^3 [m^3]) smoothed by a Gaussian of "
        "standard deviation smoothing_radius [m], at the level that encloses the particles' volume (keep_volume) "
        "or 1/2. Returns a dict of active_voxels, level [-], particle_volume and enclosed_volume [m^3], "
        "surfacing_s and write_s (wall times [s]). Releases the GIL; cancel: a CancelToken that stops it (Cancelled, "
        "no file).");
    m.def(
        "normal_deviation",
        [](const std::string& path, const std::string& grid, double radius) {
            vdb::NormalDeviation d;
            {
                py::gil_scoped_release release;
                d = vdb::normalDeviation(path, grid, radius);
            }
            py::dict out;
            out["count"] = d.count;
            out["median"] = d.median;
            out["p90"] = d.p90;
            out["volume"] = d.volume;
            return out;
        },
        py::arg("path"), py::arg("grid") = "surface", py::arg("radius") = 0.001,
        "How rough a level set is: over the voxels of its zero band (|phi| <= voxel/2), the angle [degrees] between "
        "each unit normal and the mean normal of the band within radius [m]; dict of count, median, p90 (90th "
        "percentile) and volume (enclosed [m^3]).");
    m.def(
        "write_points",
        [checkRows](const std::string& path, F64 x, F64 v, F32 mix,
                    py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast> ids,
                    const std::vector<std::string>& labels, double voxel, const CancelToken* cancel) {
            const py::ssize_t n = x.ndim() == 2 ? x.shape(0) : 0;
            checkRows(x, n, 3, "positions");
            checkRows(v, n, 3, "velocities");
            checkRows(mix, n, static_cast<py::ssize_t>(labels.size()), "mixture");
            if (ids.ndim() != 1 || ids.shape(0) != n) throw DomainError("ids: must be an (n,) array");
            py::gil_scoped_release release;
            return vdb::writePoints(path, x.data(), v.data(), mix.data(), ids.data(), n, labels, voxel, cancel);
        },
        py::arg("path"), py::arg("positions"), py::arg("velocities"), py::arg("mixture"), py::arg("ids"),
        py::arg("labels"), py::arg("voxel_size"), py::arg("cancel") = static_cast<const CancelToken*>(nullptr),
        "Write a PointDataGrid 'particles' (P, v, id, mix_<label>) to an OpenVDB file; returns the point count. "
        "Releases the GIL; cancel: a CancelToken that stops it (Cancelled, no file).");
    m.def(
        "read_points",
        [](const std::string& path, const std::string& grid) {
            vdb::PointsData d;
            {
                py::gil_scoped_release release;
                d = vdb::readPoints(path, grid);
            }
            const py::ssize_t n = static_cast<py::ssize_t>(d.id.size());
            const py::ssize_t k = static_cast<py::ssize_t>(d.labels.size());
            py::array_t<double> x({n, py::ssize_t(3)});
            py::array_t<float> v({n, py::ssize_t(3)});
            py::array_t<std::int64_t> id(n);
            py::array_t<float> mix({n, k});
            std::copy(d.x.begin(), d.x.end(), x.mutable_data());
            std::copy(d.v.begin(), d.v.end(), v.mutable_data());
            std::copy(d.id.begin(), d.id.end(), id.mutable_data());
            std::copy(d.mix.begin(), d.mix.end(), mix.mutable_data());
            py::dict out;
            out["positions"] = x;
            out["velocities"] = v;
            out["ids"] = id;
            out["labels"] = d.labels;
            out["mixture"] = mix;
            return out;
        },
        py::arg("path"), py::arg("grid") = "particles",
        "Read a points file: dict of positions [m], velocities [m/s], ids, labels and mixture (N by K).");
    m.def(
        "read_level_set",
        [](const std::string& path, const std::string& grid, bool insideOnly) {
            vdb::LevelSetData d;
            {
                py::gil_scoped_release release;
                d = vdb::readLevelSet(path, grid, insideOnly);
            }
            const py::ssize_t n = static_cast<py::ssize_t>(d.phi.size());
            py::array_t<double> x({n, py::ssize_t(3)});
            py::array_t<float> phi(n);
            std::copy(d.x.begin(), d.x.end(), x.mutable_data());
            std::copy(d.phi.begin(), d.phi.end(), phi.mutable_data());
            py::dict out;
            out["positions"] = x;
            out["values"] = phi;
            out["voxel_size"] = d.voxelSize;
            out["level_set"] = d.isLevelSet;
            return out;
        },
        py::arg("path"), py::arg("grid") = "surface", py::arg("inside_only") = false,
        "Read the active voxels of a FloatGrid (e.g. a surface file's level set 'surface'): dict of positions "
        "(N by 3 voxel centres [m]), values (N; signed distance [m], negative inside), voxel_size [m] and "
        "level_set (the grid class is level set). inside_only keeps the voxels with a negative value.");
    m.def(
        "write_mesh",
        [](const std::string& surfacePath, const std::string& plyPath, double adaptivity, const std::string& grid,
           const std::vector<std::string>& labels, const CancelToken* cancel) {
            vdb::MeshResult r;
            {
                py::gil_scoped_release release;
                r = vdb::writeSurfaceMesh(surfacePath, plyPath, adaptivity, grid, labels, cancel);
            }
            py::dict out;
            out["vertices"] = r.vertices;
            out["triangles"] = r.triangles;
            out["properties"] = r.properties;
            out["read_s"] = r.readSeconds;
            out["mesh_s"] = r.meshSeconds;
            out["sample_s"] = r.sampleSeconds;
            out["write_s"] = r.writeSeconds;
            return out;
        },
        py::arg("surface_path"), py::arg("ply_path"), py::arg("adaptivity") = vdb::kMeshAdaptivity,
        py::arg("grid") = "surface", py::arg("labels") = std::vector<std::string>(),
        py::arg("cancel") = static_cast<const CancelToken*>(nullptr),
        "Polygonise the level set of a surface file (OpenVDB volumeToMesh, isovalue 0, adaptivity 0 to 1) into a "
        "binary little-endian PLY of outward-facing triangles: vertex x y z [m], then vx vy vz [m/s] and "
        "mix_<label> [-] sampled trilinearly from the file's velocity and mix_<label> grids (the labels given, in "
        "their order, or else every mix_ grid by name). Returns a dict of "
        "vertices, triangles, properties (after x y z), read_s, mesh_s, sample_s and write_s (wall times [s]). "
        "Releases the GIL; cancel: a CancelToken checked between the steps and while sampling and writing (OpenVDB's "
        "volumeToMesh itself takes none), a stop raises Cancelled and leaves no file.");
    m.attr("MESH_ADAPTIVITY") = vdb::kMeshAdaptivity; // write_mesh's default [-]
    m.def("vdb_grid_names", &vdb::gridNames, py::arg("path"));
    m.def("openvdb_version", &vdb::libraryVersion);
    m.def("eigen_version", [] {
        return std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
               std::to_string(EIGEN_MINOR_VERSION);
    });
    bindMpm(m);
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
