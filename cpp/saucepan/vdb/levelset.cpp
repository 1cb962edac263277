/// @file levelset.cpp
/// @brief Level sets made here: a sphere written to a file, a triangle mesh turned into an SDF (levelset.h).
#include "levelset.h"
#include "io.h"
#include "../errors.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>

#include <cmath>

namespace saucepan {
namespace vdb {

using saucepan::internal::fmt;

using internal::ensureInitialized;

std::uint64_t writeSphereLevelSet(const std::string& path, const std::string& gridName, const double center[3],
                                  double radius, double voxelSize, double halfWidth)
{
    ensureInitialized();
    if (!(radius > 0)) throw DomainError("sphere: radius must be > 0 [m], got " + fmt(radius));
    if (!(voxelSize > 0)) throw DomainError("sphere: voxel size must be > 0 [m], got " + fmt(voxelSize));
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        static_cast<float>(radius), openvdb::Vec3f(center[0], center[1], center[2]), static_cast<float>(voxelSize),
        static_cast<float>(halfWidth));
    grid->setName(gridName);
    internal::writeAtomically(path, {grid});
    return grid->activeVoxelCount();
}

std::string libraryVersion() { return openvdb::getLibraryVersionString(); }

std::shared_ptr<mpm::GridSdf> meshToSdf(const std::vector<double>& vertices, const std::vector<int>& triangles,
                                        double voxel, const CancelToken* cancel)
{
    ensureInitialized();
    if (!(voxel > 0)) throw DomainError("mesh: voxel size must be > 0 [m], got " + fmt(voxel));
    if (vertices.size() % 3 != 0 || vertices.empty()) throw DomainError("mesh: vertices must be an (n, 3) array");
    if (triangles.size() % 3 != 0 || triangles.empty()) throw DomainError("mesh: triangles must be an (n, 3) array");
    const int nv = static_cast<int>(vertices.size() / 3);
    auto xform = openvdb::math::Transform::createLinearTransform(voxel);
    std::vector<openvdb::Vec3s> pts(nv);
    mpm::Vec3 lo = mpm::Vec3::Constant(1e300), hi = -lo;
    for (int i = 0; i < nv; ++i) {
        const mpm::Vec3 p(vertices[3 * i], vertices[3 * i + 1], vertices[3 * i + 2]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
        pts[i] = openvdb::Vec3s(p[0], p[1], p[2]); // world space, as the function takes them
    }
    std::vector<openvdb::Vec3I> tris(triangles.size() / 3);
    for (std::size_t t = 0; t < tris.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            const int v = triangles[3 * t + k];
            if (v < 0 || v >= nv)
                throw DomainError("mesh: triangle " + std::to_string(t) + " names vertex " + std::to_string(v) +
                                  ", but there are " + std::to_string(nv));
        }
        tris[t] = openvdb::Vec3I(triangles[3 * t], triangles[3 * t + 1], triangles[3 * t + 2]);
    }
    const std::vector<openvdb::Vec4I> quads;
    const float exterior = 4.0f; // [voxels]
    const float interior = static_cast<float>((hi - lo).maxCoeff() / voxel + 2); // fill the whole inside
    internal::Interrupter interrupter(cancel); // meshToVolume polls it through its passes and the inside's fill
    auto grid = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(interrupter, *xform, pts, tris, quads,
                                                                                exterior, interior);
    checkCancel(cancel, "mesh voxelisation");
    const double margin = 3 * voxel;
    const mpm::Vec3 origin = lo - mpm::Vec3::Constant(margin);
    int n[3];
    for (int a = 0; a < 3; ++a) n[a] = static_cast<int>(std::ceil((hi[a] - lo[a] + 2 * margin) / voxel)) + 1;
    std::vector<float> values(static_cast<std::size_t>(n[0]) * n[1] * n[2]);
    auto acc = grid->getConstAccessor();
    for (int k = 0; k < n[2]; ++k) {
        checkCancel(cancel, "mesh voxelisation");
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i) {
                const openvdb::Vec3d w(origin[0] + i * voxel, origin[1] + j * voxel, origin[2] + k * voxel);
                values[(static_cast<std::size_t>(k) * n[1] + j) * n[0] + i] =
                    openvdb::tools::BoxSampler::sample(acc, xform->worldToIndex(w));
            }
    }
    return std::make_shared<mpm::GridSdf>(origin, voxel, n[0], n[1], n[2], std::move(values),
                                          static_cast<double>(grid->background()));
}

} // namespace vdb
} // namespace saucepan
