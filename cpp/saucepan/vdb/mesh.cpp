/// @file mesh.cpp
/// @brief writeSurfaceMesh: a surface file's level set polygonised (tools::volumeToMesh) into a binary PLY with the
///        velocity and mixture sampled at its vertices, mesh.h.
#include "mesh.h"
#include "io.h"
#include "../errors.h"
#include "../parallel.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;
using internal::ensureInitialized;

namespace {

/// Appends @a u to @a out as 4 little-endian bytes (PLY's binary_little_endian, whatever this machine's order).
inline void putLittleEndian(char*& out, std::uint32_t u)
{
    for (int b = 0; b < 4; ++b) *out++ = static_cast<char>((u >> (8 * b)) & 0xffu);
}

/// Trilinear interpolation at index-space point @a u (voxel centres at integer coordinates) over the active voxels
/// of the 8 around it, the weights renormalised: tools::BoxSampler's value where all 8 are active (inside the narrow
/// band, where a surface vertex lies for a half width of 2 or more), and no pull towards the inactive background
/// (zero) where the band is thinner. Zero if none is active.
template <typename Accessor> typename Accessor::ValueType sampleActive(const Accessor& acc, const openvdb::Vec3d& u)
{
    using T = typename Accessor::ValueType;
    const openvdb::Coord base(static_cast<int>(std::floor(u[0])), static_cast<int>(std::floor(u[1])),
                              static_cast<int>(std::floor(u[2])));
    const openvdb::Vec3d f = u - base.asVec3d();
    T sum = openvdb::zeroVal<T>();
    double weight = 0;
    for (int c = 0; c < 8; ++c) {
        T value;
        if (!acc.probeValue(base.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1), value)) continue;
        const double w = ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) * ((c & 4) ? f[2] : 1 - f[2]);
        sum = sum + value * static_cast<float>(w);
        weight += w;
    }
    return weight > 0 ? T(sum * static_cast<float>(1.0 / weight)) : openvdb::zeroVal<T>();
}

inline void putFloat(char*& out, float f)
{
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    putLittleEndian(out, u);
}

} // namespace

MeshResult writeSurfaceMesh(const std::string& vdbPath, const std::string& plyPath, double adaptivity,
                            const std::string& gridName, const std::vector<std::string>& mixLabels,
                            const CancelToken* cancel)
{
    using Clock = std::chrono::steady_clock;
    using openvdb::FloatGrid;
    using openvdb::Vec3d;
    using openvdb::Vec3fGrid;
    if (!(adaptivity >= 0 && adaptivity <= 1))
        throw DomainError("mesh adaptivity: must be 0 to 1 [-], got " + fmt(adaptivity));
    const auto t0 = Clock::now();
    ensureInitialized();
    MeshResult r;

    // 1. The level set, and the grids sampled at the vertices: `velocity` and every `mix_<label>`.
    FloatGrid::Ptr surface;
    Vec3fGrid::Ptr velocity;
    std::vector<FloatGrid::Ptr> mixes;
    std::vector<std::string> labels;
    try {
        openvdb::io::File file(vdbPath);
        file.open();
        std::vector<std::string> names; // sorted: the file keeps no order of its grids
        for (auto it = file.beginName(); it != file.endName(); ++it) names.push_back(it.gridName());
        const auto has = [&](const std::string& name) {
            return std::find(names.begin(), names.end(), name) != names.end();
        };
        if (!has(gridName)) {
            file.close();
            throw IoError("'" + vdbPath + "': has no grid '" + gridName + "'");
        }
        for (const auto& l : mixLabels)
            if (!has("mix_" + l)) {
                file.close();
                throw IoError("'" + vdbPath + "': has no grid 'mix_" + l + "'");
            }
        surface = openvdb::GridBase::grid<FloatGrid>(file.readGrid(gridName));
        if (has("velocity")) velocity = openvdb::GridBase::grid<Vec3fGrid>(file.readGrid("velocity"));
        if (mixLabels.empty()) {
            for (const auto& name : names)
                if (name.rfind("mix_", 0) == 0 && name != gridName) labels.push_back(name.substr(4));
        } else {
            labels = mixLabels;
        }
        for (const auto& l : labels) {
            auto g = openvdb::GridBase::grid<FloatGrid>(file.readGrid("mix_" + l));
            if (!g) {
                file.close();
                throw IoError("'" + vdbPath + "': grid 'mix_" + l + "' is not a FloatGrid");
            }
            mixes.push_back(g);
        }
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + vdbPath + "': " + e.what());
    }
    if (!surface) throw IoError("'" + vdbPath + "': grid '" + gridName + "' is not a FloatGrid");
    if (velocity) r.properties = {"vx", "vy", "vz"};
    for (const auto& l : labels) r.properties.push_back("mix_" + l);
    checkCancel(cancel, "meshing");
    const auto t1 = Clock::now();

    // 2. Polygons of the zero isosurface, in world coordinates [m]. volumeToMesh winds them clockwise seen from
    //    outside (Houdini's convention); the PLY's readers (Blender among them) take counter-clockwise as the front,
    //    so each polygon is reversed. A quad is split along its shorter diagonal (the better-shaped pair).
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*surface, points, tris, quads, /*isovalue=*/0.0, adaptivity); // no interrupter
    checkCancel(cancel, "meshing");
    std::vector<openvdb::Vec3I> faces;
    faces.reserve(tris.size() + 2 * quads.size());
    for (const auto& t : tris) faces.emplace_back(t[0], t[2], t[1]);
    for (const auto& q : quads) {
        if ((points[q[0]] - points[q[2]]).lengthSqr() <= (points[q[1]] - points[q[3]]).lengthSqr()) {
            faces.emplace_back(q[0], q[2], q[1]);
            faces.emplace_back(q[0], q[3], q[2]);
        } else {
            faces.emplace_back(q[1], q[3], q[2]);
            faces.emplace_back(q[1], q[0], q[3]);
        }
    }
    r.vertices = points.size();
    r.triangles = faces.size();
    const auto t2 = Clock::now();

    // 3. Per vertex: position [m], then the trilinear samples of velocity [m/s] and of the mixing ratios [-].
    const std::size_t nv = points.size(), k = mixes.size();
    const std::size_t stride = 3 + (velocity ? 3 : 0) + k; // floats per vertex
    std::vector<float> data(nv * stride);
    saucepan::internal::FirstError errors; // std::bad_alloc from an accessor (parallel.h)
#pragma omp parallel if (nv >= 20000) // a small mesh samples faster than a thread team starts on a busy machine
    {
        std::unique_ptr<Vec3fGrid::ConstAccessor> va;
        std::vector<FloatGrid::ConstAccessor> ma;
        errors.guard([&] {
            if (velocity) va = std::make_unique<Vec3fGrid::ConstAccessor>(velocity->getConstAccessor());
            for (auto& g : mixes) ma.push_back(g->getConstAccessor());
        });
#pragma omp for schedule(static)
        for (long long i = 0; i < static_cast<long long>(nv); ++i)
            errors.guard([&] { // (returns at once after an error: then the accessors may be missing)
                if (stopRequested(cancel)) return; // checked after the loop
                const Vec3d p(points[static_cast<std::size_t>(i)]);
                float* row = data.data() + static_cast<std::size_t>(i) * stride;
                row[0] = static_cast<float>(p[0]), row[1] = static_cast<float>(p[1]);
                row[2] = static_cast<float>(p[2]);
                std::size_t c = 3;
                if (va) {
                    const openvdb::Vec3f u = sampleActive(*va, velocity->transform().worldToIndex(p));
                    row[c++] = u[0], row[c++] = u[1], row[c++] = u[2];
                }
                for (std::size_t j = 0; j < k; ++j)
                    row[c++] = sampleActive(ma[j], mixes[j]->transform().worldToIndex(p));
            });
    }
    errors.rethrow();
    checkCancel(cancel, "meshing");
    const auto t3 = Clock::now();

    // 4. The file: a binary little-endian PLY (Turk, "The PLY polygon file format", 1994).
    std::string header = "ply\nformat binary_little_endian 1.0\n"
                         "comment saucepan surface mesh: x y z [m], vx vy vz [m/s], mix_<label> mixing ratio [-]\n"
                         "comment from grid '" + gridName + "', isovalue 0, adaptivity " + fmt(adaptivity) + "\n"
                         "element vertex " + std::to_string(nv) + "\n"
                         "property float x\nproperty float y\nproperty float z\n";
    for (const auto& name : r.properties) header += "property float " + name + "\n";
    header += "element face " + std::to_string(faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
    std::string body(data.size() * 4 + faces.size() * 13, '\0');
    char* w = body.data();
    for (float f : data) putFloat(w, f);
    for (const auto& f : faces) {
        *w++ = 3;
        for (int a = 0; a < 3; ++a) putLittleEndian(w, static_cast<std::uint32_t>(f[a]));
    }
    internal::writeFileAtomically(plyPath, [&](std::ostream& os) {
        os.write(header.data(), static_cast<std::streamsize>(header.size()));
        os.write(body.data(), static_cast<std::streamsize>(body.size()));
    }, cancel);
    const auto t4 = Clock::now();
    r.readSeconds = std::chrono::duration<double>(t1 - t0).count();
    r.meshSeconds = std::chrono::duration<double>(t2 - t1).count();
    r.sampleSeconds = std::chrono::duration<double>(t3 - t2).count();
    r.writeSeconds = std::chrono::duration<double>(t4 - t3).count();
    return r;
}

} // namespace vdb
} // namespace saucepan
