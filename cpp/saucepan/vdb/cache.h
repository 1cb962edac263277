/// @file cache.h
/// @brief Per-frame OpenVDB caches of a bake: the surface (a level set from the particles, with velocity and mixture
///        grids on the same transform) and the raw particles (a PointDataGrid). Files are written under a temporary
///        name and renamed into place, so a reader never sees a half-written frame.
#pragma once

#include "../errors.h"

#include <cstdint>
#include <string>
#include <vector>

namespace saucepan {
namespace vdb {

/// @brief How the surface is made from the particles (docs/surfacing.md has the measurements behind the defaults).
struct SurfaceSettings {
    double voxelSize = 0.00025;       ///< [m]
    double particleSpacing = 0.0005;  ///< the particles' spacing at rest [m]: each stands for spacing^3 of sauce
    double smoothingRadius = 0.0003;  ///< standard deviation of the Gaussian that smooths the particle density [m]
    double halfWidth = 3.0;           ///< narrow-band half width [voxels]
    bool keepVolume = true;           ///< choose the density level so that the surface encloses the particles'
                                      ///< volume (else the level 1/2: where a flat, uniformly filled face lies)
};

/// @brief What writeSurface did and how long each half took.
struct SurfaceResult {
    std::uint64_t activeVoxels = 0; ///< active voxels of `surface`
    double level = 0;               ///< the density level the surface was drawn at [-] (volume fraction)
    double particleVolume = 0;      ///< the particles' volume, N spacing^3 [m^3]
    double enclosedVolume = 0;      ///< volume where the smoothed density exceeds the level [m^3]
    double buildSeconds = 0;        ///< wall time of rasterizing, smoothing, redistancing and sampling [s]
    double writeSeconds = 0;        ///< wall time of writing the file [s]
};

/// @brief Write a surface file with grids `surface` (FloatGrid, class level set, negative inside, world units),
///        `velocity` (Vec3fGrid, [m/s]) and `mix_<label>` (FloatGrid per constituent, mixing ratio [-]), all on one
///        transform. The surface is an isosurface of the particles' volume fraction: each particle's volume
///        (spacing^3) is splatted trilinearly onto the voxels, smoothed by a Gaussian (tools::Filter), and the
///        level where the enclosed volume equals the particles' is turned into a narrow-band signed distance
///        (first order from the density's gradient, then tools::LevelSetTracker normalisation). Velocity and mixture are density-weighted averages of the particles',
///        smoothed the same way, so they vary smoothly over the surface.
/// @param x #N by 3 positions [m]; @param v #N by 3 velocities [m/s]; @param mix #N by K mixing ratios
/// @param cancel polled through every step (OpenVDB's filters and tracker take it as their interrupter, our loops
///        check it per block of work, the writer per MiB): a stop throws Cancelled and leaves no file
SurfaceResult writeSurface(const std::string& path, const double* x, const double* v, const float* mix,
                           std::size_t n, const std::vector<std::string>& labels, const SurfaceSettings& s,
                           const CancelToken* cancel = nullptr);

/// @brief How far the unit normal of a level set strays from its neighbourhood: for every voxel of the zero band
///        (|phi| <= voxel/2), the angle between its normal (central differences) and the mean normal of the band
///        voxels within @a radius [m]. A sphere of 3 mm at 0.25 mm voxels gives about 2 degrees.
struct NormalDeviation {
    std::size_t count = 0;   ///< voxels of the zero band
    double median = 0;       ///< [degrees]
    double p90 = 0;          ///< 90th percentile [degrees]
    double volume = 0;       ///< enclosed volume (tools::levelSetVolume) [m^3]
};
NormalDeviation normalDeviation(const std::string& path, const std::string& gridName, double radius);

/// @brief The adaptivity writeSurfaceMesh uses unless told otherwise [-] (0: one vertex per voxel the surface crosses;
///        up to 1: flat regions merged into larger polygons). docs/surfacing.md has the triangle counts and errors
///        behind it.
constexpr double kMeshAdaptivity = 0.05;

/// @brief What writeSurfaceMesh wrote and how long each part took.
struct MeshResult {
    std::uint64_t vertices = 0;          ///< vertices written
    std::uint64_t triangles = 0;         ///< triangles written (volumeToMesh's quads split in two)
    std::vector<std::string> properties; ///< per-vertex properties after x y z, in file order
    double readSeconds = 0;              ///< wall time of reading the surface file [s]
    double meshSeconds = 0;              ///< wall time of tools::volumeToMesh and splitting the quads [s]
    double sampleSeconds = 0;            ///< wall time of sampling velocity and mixture at the vertices [s]
    double writeSeconds = 0;             ///< wall time of writing the PLY file [s]
};

/// @brief Polygonise the level set @a gridName of the surface file @a vdbPath (tools::volumeToMesh, isovalue 0,
///        @a adaptivity in [0, 1]) and write it to @a plyPath as a binary little-endian PLY, through a temporary
///        file renamed into place: vertices `x y z` [m] (float), then, sampled trilinearly at each vertex from the
///        grids of the same file (over the active voxels, so a thin band's background does not leak in),
///        `vx vy vz` [m/s] if it has a Vec3f grid `velocity`, and `mix_<label>` [-] for each label of
///        @a mixLabels in that order (the bake's material order), or, if it is empty, for every FloatGrid
///        `mix_<label>` of the file, sorted by name (a file keeps no order of its grids). Faces are triangles
///        (`list uchar int vertex_indices`), counter-clockwise seen from outside, so that their normals point out
///        of the inside (negative values). Throws IoError if a file cannot be read or written or lacks a grid it
///        should have, DomainError if @a adaptivity is outside [0, 1]. @a cancel is checked between the steps,
///        through the sampling and per MiB written (a stop throws Cancelled and leaves no file); OpenVDB's
///        volumeToMesh takes no interrupter, so a stop during it waits for it to end.
MeshResult writeSurfaceMesh(const std::string& vdbPath, const std::string& plyPath,
                            double adaptivity = kMeshAdaptivity, const std::string& gridName = "surface",
                            const std::vector<std::string>& mixLabels = {}, const CancelToken* cancel = nullptr);

/// @brief Write a points file: one PointDataGrid `particles` with attributes P, v [m/s], id, mix_<label>.
///        @a cancel is checked between the attributes and per MiB written (a stop throws Cancelled, no file).
/// @return the number of points written
std::uint64_t writePoints(const std::string& path, const double* x, const double* v, const float* mix,
                          const std::uint64_t* ids, std::size_t n, const std::vector<std::string>& labels,
                          double voxelSize, const CancelToken* cancel = nullptr);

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
