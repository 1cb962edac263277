/// @file levelset.h
/// @brief Level sets made by OpenVDB: a sphere written to a file, and a triangle mesh turned into a signed distance
///        field for colliders and fill volumes. OpenVDB's headers are included only by the translation units of
///        vdb/ (levelset.cpp, surface.cpp, points.cpp, mesh.cpp, read.cpp, io.cpp) and by the internal io.h they
///        share; this header and the other public ones of vdb/ include none, so the MPM core and the bindings
///        recompile fast (OpenVDB's tools take over a minute to compile).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace saucepan {
namespace vdb {

/// @brief Writes a narrow-band level set of a sphere (a FloatGrid of class level set, negative inside, world units)
///        named @a gridName to @a path, through a temporary file renamed into place.
/// @param radius    sphere radius [m]
/// @param voxelSize voxel size [m]
/// @param halfWidth narrow-band half width [voxels]
/// @return the number of active voxels written
std::uint64_t writeSphereLevelSet(const std::string& path, const std::string& gridName, const double center[3],
                                  double radius, double voxelSize, double halfWidth = 3.0);

/// @brief The OpenVDB library version, e.g. "10.0.1".
std::string libraryVersion();

} // namespace vdb
} // namespace saucepan

#include "../errors.h"
#include "../mpm/sdf.h"

namespace saucepan {
namespace vdb {

/// @brief A closed triangle mesh turned into a signed distance field by OpenVDB (tools::meshToSignedDistanceField),
///        sampled on a dense grid over its bounds plus a margin, for colliders and fill volumes.
/// @param vertices  #V by 3 positions [m], row major
/// @param triangles #T by 3 vertex indices, row major
/// @param voxel     voxel size [m]
/// @param cancel    polled by OpenVDB's meshToVolume (its interrupter) and once per layer of the sampling; a stop
///                  throws Cancelled
std::shared_ptr<mpm::GridSdf> meshToSdf(const std::vector<double>& vertices, const std::vector<int>& triangles,
                                        double voxel, const CancelToken* cancel = nullptr);

} // namespace vdb
} // namespace saucepan
