/// @file mesh.h
/// @brief A surface file's level set as a triangle mesh: a binary PLY with the velocity and mixture at its vertices
///        (writeSurfaceMesh), written under a temporary name and renamed into place.
#pragma once

#include "../errors.h"

#include <cstdint>
#include <string>
#include <vector>

namespace saucepan {
namespace vdb {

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

} // namespace vdb
} // namespace saucepan
