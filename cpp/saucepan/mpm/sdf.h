/// @file sdf.h
/// @brief Signed distance fields for colliders and fill volumes (negative inside, metres), and rigid motions.
#pragma once

#include "types.h"

#include <memory>
#include <vector>

namespace saucepan {
namespace mpm {

/// @brief A signed distance field in its local frame: phi < 0 inside [m].
class Sdf {
public:
    virtual ~Sdf() = default;
    /// @brief Signed distance [m] at local point @a x [m].
    virtual double phi(const Vec3& x) const = 0;
    /// @brief Gradient of phi (outward normal where |grad| = 1) [-]; default: central differences.
    virtual Vec3 gradient(const Vec3& x) const;
    /// @brief Local axis-aligned bounds of the inside [m].
    virtual void bounds(Vec3& lo, Vec3& hi) const = 0;
    /// @brief Whether phi is a distance in the sense |phi(x) - phi(y)| <= |x - y| (the analytic shapes' are; a
    ///        sampled grid's need not be), so that phi at one point bounds it over a ball around it.
    virtual bool lipschitz() const { return false; }
};

/// @brief Half-space below a plane through @a point with outward @a normal.
class PlaneSdf : public Sdf {
public:
    PlaneSdf(const Vec3& point, const Vec3& normal);
    double phi(const Vec3& x) const override;
    Vec3 gradient(const Vec3& x) const override;
    void bounds(Vec3& lo, Vec3& hi) const override;
    bool lipschitz() const override { return true; }
private:
    Vec3 mPoint;  ///< a point of the plane [m]
    Vec3 mNormal; ///< its unit outward normal [-]
};

/// @brief Axis-aligned box from @a lo to @a hi (local frame).
class BoxSdf : public Sdf {
public:
    BoxSdf(const Vec3& lo, const Vec3& hi);
    double phi(const Vec3& x) const override;
    void bounds(Vec3& lo, Vec3& hi) const override;
    bool lipschitz() const override { return true; }
private:
    Vec3 mCenter; ///< [m]
    Vec3 mHalf;   ///< half the edge lengths [m]
};

/// @brief Sphere of @a radius [m] about @a center.
class SphereSdf : public Sdf {
public:
    SphereSdf(const Vec3& center, double radius);
    double phi(const Vec3& x) const override;
    Vec3 gradient(const Vec3& x) const override;
    void bounds(Vec3& lo, Vec3& hi) const override;
    bool lipschitz() const override { return true; }
private:
    Vec3 mCenter;   ///< [m]
    double mRadius; ///< [m]
};

/// @brief Solid cylinder between @a a and @a b (axis end points) of @a radius [m].
class CylinderSdf : public Sdf {
public:
    CylinderSdf(const Vec3& a, const Vec3& b, double radius);
    double phi(const Vec3& x) const override;
    void bounds(Vec3& lo, Vec3& hi) const override;
    bool lipschitz() const override { return true; }
private:
    Vec3 mBase;     ///< end point a [m]
    Vec3 mAxis;     ///< unit axis from a to b [-]
    double mLength; ///< |b - a| [m]
    double mRadius; ///< [m]
};

/// @brief A sampled SDF on a regular grid (trilinear), e.g. a triangle mesh turned into a level set by OpenVDB
///        (saucepan::vdb::meshToSdf). Outside the grid it returns the grid's background distance.
class GridSdf : public Sdf {
public:
    GridSdf(const Vec3& origin, double voxel, int nx, int ny, int nz, std::vector<float> values, double background);
    double phi(const Vec3& x) const override;
    void bounds(Vec3& lo, Vec3& hi) const override;
private:
    Vec3 mOrigin;
    double mVoxel, mBackground;
    int mNumVoxels[3];
    std::vector<float> mValues;
    Vec3 mInsideLo, mInsideHi;
};

/// @brief A rigid motion: keyframes of position [m] and rotation (unit quaternion) at times [s], interpolated linearly
///        (slerp), held constant outside. A single keyframe is a static pose.
class RigidMotion {
public:
    RigidMotion() : mTimes{0.0}, mPositions{Vec3::Zero()}, mRotations{Quat::Identity()} {}
    RigidMotion(std::vector<double> times, std::vector<Vec3> positions, std::vector<Quat> rotations);

    /// @brief Pose at time @a t: world = R local + T.
    void pose(double t, Quat& R, Vec3& T) const;
    /// @brief Linear velocity of the origin [m/s] and angular velocity [rad/s] at time @a t (of the keyframe segment).
    void velocity(double t, Vec3& v, Vec3& omega) const;
    bool isStatic() const { return mTimes.size() == 1; }

private:
    std::size_t segment(double t) const;
    std::vector<double> mTimes;
    std::vector<Vec3> mPositions;
    std::vector<Quat> mRotations;
};

} // namespace mpm
} // namespace saucepan
