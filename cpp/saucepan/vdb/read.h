/// @file read.h
/// @brief Reading OpenVDB files, ours or any: the names of their grids (gridNames) and the active voxels of a
///        FloatGrid (readLevelSet).
#pragma once

#include "../errors.h"

#include <string>
#include <vector>

namespace saucepan {
namespace vdb {

/// @brief The names of the grids in an OpenVDB file; throws IoError.
std::vector<std::string> gridNames(const std::string& path);

/// @brief What readLevelSet found: the active voxels of a FloatGrid, in tree order.
struct LevelSetData {
    std::vector<double> x;   ///< N by 3 world positions of the voxel centres [m]
    std::vector<float> phi;  ///< N values (for a level set: signed distance [m], negative inside)
    double voxelSize = 0.0;  ///< the grid's voxel size along x [m]
    bool isLevelSet = false; ///< the grid's class is level set
};

/// @brief Read the active voxels of FloatGrid @a gridName of a file (our surface files, or any); throws IoError.
///        With @a insideOnly, only voxels with a negative value. Interior tiles beyond the narrow band are inactive
///        and not returned: the band holds the whole boundary, where every extreme of a linear function over the
///        inside lies (a front, a height).
LevelSetData readLevelSet(const std::string& path, const std::string& gridName = "surface", bool insideOnly = false);

} // namespace vdb
} // namespace saucepan
