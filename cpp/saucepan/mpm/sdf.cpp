#include "sdf.h"
#include "../errors.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace saucepan {
namespace mpm {

Vec3 Sdf::gradient(const Vec3& x) const
{
    const double e = 1e-5; // [m]
    Vec3 g;
    for (int a = 0; a < 3; ++a) {
        Vec3 p = x, m = x;
        p[a] += e;
        m[a] -= e;
        g[a] = (phi(p) - phi(m)) / (2 * e);
    }
    const double n = g.norm();
    return n > 0 ? Vec3(g / n) : Vec3(0, 0, 1);
}

PlaneSdf::PlaneSdf(const Vec3& point, const Vec3& normal) : mPoint(point), mNormal(normal.normalized())
{
    if (!(normal.norm() > 0)) throw DomainError("plane: normal must not be zero");
}
double PlaneSdf::phi(const Vec3& x) const { return (x - mPoint).dot(mNormal); }
Vec3 PlaneSdf::gradient(const Vec3&) const { return mNormal; }
void PlaneSdf::bounds(Vec3& lo, Vec3& hi) const
{
    const double inf = std::numeric_limits<double>::infinity();
    lo = Vec3::Constant(-inf);
    hi = Vec3::Constant(inf);
}

BoxSdf::BoxSdf(const Vec3& lo, const Vec3& hi) : mCenter(0.5 * (lo + hi)), mHalf(0.5 * (hi - lo))
{
    if ((mHalf.array() <= 0).any()) throw DomainError("box: max must exceed min on every axis");
}
double BoxSdf::phi(const Vec3& x) const
{
    const Vec3 q = (x - mCenter).cwiseAbs() - mHalf;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}
void BoxSdf::bounds(Vec3& lo, Vec3& hi) const
{
    lo = mCenter - mHalf;
    hi = mCenter + mHalf;
}

SphereSdf::SphereSdf(const Vec3& center, double radius) : mCenter(center), mRadius(radius)
{
    if (!(radius > 0)) throw DomainError("sphere: radius must be > 0 [m]");
}
double SphereSdf::phi(const Vec3& x) const { return (x - mCenter).norm() - mRadius; }
Vec3 SphereSdf::gradient(const Vec3& x) const
{
    const Vec3 d = x - mCenter;
    const double n = d.norm();
    return n > 0 ? Vec3(d / n) : Vec3(0, 0, 1);
}
void SphereSdf::bounds(Vec3& lo, Vec3& hi) const
{
    lo = mCenter - Vec3::Constant(mRadius);
    hi = mCenter + Vec3::Constant(mRadius);
}

CylinderSdf::CylinderSdf(const Vec3& a, const Vec3& b, double radius) : mBase(a), mRadius(radius)
{
    mLength = (b - a).norm();
    if (!(mLength > 0)) throw DomainError("cylinder: the two end points must differ");
    if (!(radius > 0)) throw DomainError("cylinder: radius must be > 0 [m]");
    mAxis = (b - a) / mLength;
}
double CylinderSdf::phi(const Vec3& x) const
{
    const Vec3 d = x - mBase;
    const double t = d.dot(mAxis);
    const double r = (d - t * mAxis).norm();
    const double dr = r - mRadius;
    const double dz = std::max(-t, t - mLength);
    return std::sqrt(std::max(dr, 0.0) * std::max(dr, 0.0) + std::max(dz, 0.0) * std::max(dz, 0.0)) +
           std::min(std::max(dr, dz), 0.0);
}
void CylinderSdf::bounds(Vec3& lo, Vec3& hi) const
{
    const Vec3 b = mBase + mLength * mAxis;
    lo = mBase.cwiseMin(b) - Vec3::Constant(mRadius);
    hi = mBase.cwiseMax(b) + Vec3::Constant(mRadius);
}

GridSdf::GridSdf(const Vec3& origin, double voxel, int nx, int ny, int nz, std::vector<float> values,
                 double background)
    : mOrigin(origin), mVoxel(voxel), mBackground(background), mNumVoxels{nx, ny, nz}, mValues(std::move(values))
{
    if (static_cast<long long>(nx) * ny * nz != static_cast<long long>(mValues.size()) || nx < 2 || ny < 2 || nz < 2)
        throw DomainError("grid sdf: values do not match the grid size");
    mInsideLo = origin + Vec3::Constant(voxel * (std::max({nx, ny, nz}) + 1));
    mInsideHi = origin;
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                if (mValues[(static_cast<std::size_t>(k) * ny + j) * nx + i] < 0) {
                    const Vec3 p = origin + voxel * Vec3(i, j, k);
                    mInsideLo = mInsideLo.cwiseMin(p);
                    mInsideHi = mInsideHi.cwiseMax(p);
                }
}
double GridSdf::phi(const Vec3& x) const
{
    const Vec3 g = (x - mOrigin) / mVoxel;
    int i0[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        if (!(g[a] >= 0 && g[a] <= mNumVoxels[a] - 1)) return mBackground;
        i0[a] = std::min(static_cast<int>(g[a]), mNumVoxels[a] - 2);
        f[a] = g[a] - i0[a];
    }
    auto at = [&](int i, int j, int k) {
        return static_cast<double>(mValues[(static_cast<std::size_t>(k) * mNumVoxels[1] + j) * mNumVoxels[0] + i]);
    };
    double v = 0;
    for (int c = 0; c < 8; ++c) {
        const int di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
        v += (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]) *
             at(i0[0] + di, i0[1] + dj, i0[2] + dk);
    }
    return v;
}
void GridSdf::bounds(Vec3& lo, Vec3& hi) const
{
    lo = mInsideLo - Vec3::Constant(mVoxel);
    hi = mInsideHi + Vec3::Constant(mVoxel);
}

RigidMotion::RigidMotion(std::vector<double> times, std::vector<Vec3> positions, std::vector<Quat> rotations)
    : mTimes(std::move(times)), mPositions(std::move(positions)), mRotations(std::move(rotations))
{
    if (mTimes.empty() || mTimes.size() != mPositions.size() || mTimes.size() != mRotations.size())
        throw DomainError("motion: times, positions and rotations need the same, non-zero count");
    for (std::size_t i = 1; i < mTimes.size(); ++i)
        if (!(mTimes[i] > mTimes[i - 1]))
            throw DomainError("motion: keyframe times must increase, got " + saucepan::internal::fmt(mTimes[i - 1]) +
                              " then " + saucepan::internal::fmt(mTimes[i]));
    for (auto& q : mRotations) {
        if (!(q.norm() > 0)) throw DomainError("motion: a rotation quaternion is zero");
        q.normalize();
    }
}

std::size_t RigidMotion::segment(double t) const
{
    const auto it = std::upper_bound(mTimes.begin(), mTimes.end(), t);
    const std::size_t i = static_cast<std::size_t>(it - mTimes.begin());
    return i == 0 ? 0 : std::min(i - 1, mTimes.size() - 2);
}

void RigidMotion::pose(double t, Quat& R, Vec3& T) const
{
    if (mTimes.size() == 1 || t <= mTimes.front()) {
        R = mRotations.front();
        T = mPositions.front();
        return;
    }
    if (t >= mTimes.back()) {
        R = mRotations.back();
        T = mPositions.back();
        return;
    }
    const std::size_t i = segment(t);
    const double s = (t - mTimes[i]) / (mTimes[i + 1] - mTimes[i]);
    R = mRotations[i].slerp(s, mRotations[i + 1]);
    T = (1 - s) * mPositions[i] + s * mPositions[i + 1];
}

void RigidMotion::velocity(double t, Vec3& v, Vec3& omega) const
{
    v.setZero();
    omega.setZero();
    if (mTimes.size() == 1 || t < mTimes.front() || t >= mTimes.back()) return;
    const std::size_t i = segment(t);
    const double dt = mTimes[i + 1] - mTimes[i];
    v = (mPositions[i + 1] - mPositions[i]) / dt;
    const Eigen::AngleAxisd aa(mRotations[i + 1] * mRotations[i].conjugate());
    double angle = aa.angle();
    if (angle > M_PI) angle -= 2 * M_PI;
    omega = aa.axis() * (angle / dt);
}

} // namespace mpm
} // namespace saucepan
