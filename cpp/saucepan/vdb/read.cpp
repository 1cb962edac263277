/// @file read.cpp
/// @brief Reading any OpenVDB file: its grid names, and the active voxels of a FloatGrid, read.h.
#include "read.h"
#include "io.h"
#include "../errors.h"

#include <openvdb/openvdb.h>

namespace saucepan {
namespace vdb {

using internal::ensureInitialized;
using internal::readFloatGrid;

std::vector<std::string> gridNames(const std::string& path)
{
    ensureInitialized();
    std::vector<std::string> names;
    try {
        openvdb::io::File file(path);
        file.open();
        for (auto it = file.beginName(); it != file.endName(); ++it) names.push_back(it.gridName());
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError("cannot read '" + path + "': " + e.what());
    }
    return names;
}

LevelSetData readLevelSet(const std::string& path, const std::string& gridName, bool insideOnly)
{
    const openvdb::FloatGrid::Ptr grid = readFloatGrid(path, gridName);
    LevelSetData out;
    out.voxelSize = grid->voxelSize()[0];
    out.isLevelSet = grid->getGridClass() == openvdb::GRID_LEVEL_SET;
    const auto& xform = grid->transform();
    const std::size_t n = grid->activeVoxelCount();
    out.x.reserve(3 * n);
    out.phi.reserve(n);
    for (auto it = grid->cbeginValueOn(); it; ++it) {
        const float value = *it;
        if (insideOnly && !(value < 0.0f)) continue;
        if (it.isVoxelValue()) {
            const openvdb::Vec3d w = xform.indexToWorld(it.getCoord());
            out.x.insert(out.x.end(), {w[0], w[1], w[2]});
            out.phi.push_back(value);
        } else { // an active tile: every voxel of it
            const openvdb::CoordBBox box = it.getBoundingBox();
            for (auto c = box.begin(); c; ++c) {
                const openvdb::Vec3d w = xform.indexToWorld(*c);
                out.x.insert(out.x.end(), {w[0], w[1], w[2]});
                out.phi.push_back(value);
            }
        }
    }
    return out;
}

} // namespace vdb
} // namespace saucepan
