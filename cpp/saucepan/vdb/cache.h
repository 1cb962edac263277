/// @file cache.h
/// @brief Per-frame OpenVDB caches of a bake: the surface (a level set from the particles, with velocity and mixture
///        grids on the same transform) and the raw particles (a PointDataGrid). Files are written under a temporary
///        name and renamed into place, so a reader never sees a half-written frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace saucepan {
namespace vdb {

struct SurfaceSettings {
    double voxelSize = 0.0005;      ///< [m]
    double particleRadius = 0.0008; ///< radius of each particle's sphere [m]; about the particle spacing, so that the
                                    ///< spheres leave no gaps between lattice neighbours
    double erode = 0.0003;          ///< distance the surface is moved in after rasterizing [m]; radius - spacing/2
                                    ///< puts it back where the particles' volume ends
    double halfWidth = 3.0;         ///< narrow-band half width [voxels]
    int smoothing = 1;              ///< iterations of LevelSetFilter mean-curvature smoothing
};

/// @brief What writeSurface did and how long each half took.
struct SurfaceResult {
    std::uint64_t activeVoxels = 0; ///< active voxels of `surface`
    double buildSeconds = 0;        ///< wall time of rasterizing, rebuilding, filtering and sampling [s]
    double writeSeconds = 0;        ///< wall time of writing the file [s]
};

/// @brief Write a surface file with grids `surface` (FloatGrid, class level set, negative inside, world units),
///        `velocity` (Vec3fGrid, [m/s]) and `mix_<label>` (FloatGrid per constituent, mixing ratio [-]), all on one
///        transform: ParticlesToLevelSet (spheres), then LevelSetFilter (offset inwards by @a erode, smoothing).
///        Velocity and mixture are those of the
///        particle closest to each voxel.
/// @param x #N by 3 positions [m]; @param v #N by 3 velocities [m/s]; @param mix #N by K mixing ratios
SurfaceResult writeSurface(const std::string& path, const double* x, const double* v, const float* mix,
                           std::size_t n, const std::vector<std::string>& labels, const SurfaceSettings& s);

/// @brief Write a points file: one PointDataGrid `particles` with attributes P, v [m/s], id, mix_<label>.
/// @return the number of points written
std::uint64_t writePoints(const std::string& path, const double* x, const double* v, const float* mix,
                          const std::uint64_t* ids, std::size_t n, const std::vector<std::string>& labels,
                          double voxelSize);

/// @brief What readPoints found: every point of every PointDataGrid leaf, in file order.
struct PointsData {
    std::vector<double> x;           ///< N by 3 positions [m]
    std::vector<float> v;            ///< N by 3 velocities [m/s] (zeros if the file has no `v`)
    std::vector<std::int64_t> id;    ///< N ids (-1 if the file has no `id`)
    std::vector<std::string> labels; ///< constituents: the `mix_<label>` attributes
    std::vector<float> mix;          ///< N by K mixing ratios
};

/// @brief Read the PointDataGrid @a gridName of a points file (ours, or any with a P attribute); throws IoError.
PointsData readPoints(const std::string& path, const std::string& gridName = "particles");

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
