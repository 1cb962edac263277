/// @file vdb.cpp
/// @brief Bindings of vdb/: the OpenVDB caches (surface, points, mesh) and reading any file. The long calls release
///        the GIL and take a CancelToken.
#include "common.h"

#include "../saucepan/vdb/levelset.h"
#include "../saucepan/vdb/mesh.h"
#include "../saucepan/vdb/points.h"
#include "../saucepan/vdb/read.h"
#include "../saucepan/vdb/surface.h"

#include <array>

namespace saucepan {
namespace bindings {

void bindVdb(py::module_& m)
{
    m.def(
        "write_sphere_level_set",
        [](const std::string& path, const std::string& name, std::array<double, 3> c, double r, double vs,
           double hw) {
            py::gil_scoped_release release;
            return vdb::writeSphereLevelSet(path, name, c.data(), r, vs, hw);
        },
        py::arg("path"), py::arg("grid_name"), py::arg("center"), py::arg("radius"), py::arg("voxel_size"),
        py::arg("half_width") = 3.0, "Write a sphere level set [m] to an OpenVDB file; returns active voxels.");
    m.def(
        "write_surface",
        [](const std::string& path, F64 x, F64 v, F32 mix, const std::vector<std::string>& labels,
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
        py::arg("keep_volume") = true, py::arg("cancel") = kNoCancel,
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
        [](const std::string& path, F64 x, F64 v, F32 mix,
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
        py::arg("labels"), py::arg("voxel_size"), py::arg("cancel") = kNoCancel,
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
        py::arg("cancel") = kNoCancel,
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
}

} // namespace bindings
} // namespace saucepan
