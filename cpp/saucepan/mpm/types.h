/// @file types.h
/// @brief The solver's small fixed-size types, in one place: 3-vectors, 3x3 matrices and rotations (Eigen, double),
///        and the grain of its parallel loops.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace saucepan {
namespace mpm {

using Vec3 = Eigen::Vector3d;    ///< a point [m], a velocity [m/s], ...
using Mat3 = Eigen::Matrix3d;    ///< a tensor: B_p [m^2/s], tau [Pa], grad v [1/s], ... (column major)
using Quat = Eigen::Quaterniond; ///< a rotation (unit quaternion)

/// Particles per chunk of the parallel particle loops (dynamic schedule): small enough that a thread slowed by
/// another process hands its share to the others, large enough that taking a chunk costs nothing measurable.
constexpr int kChunk = 512;

} // namespace mpm
} // namespace saucepan
