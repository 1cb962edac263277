/// @file grid.cpp
/// @brief The grid update: node momentum to velocity plus gravity, the boundary conditions (SDF colliders at their
///        pose after the step, the nozzle bore, the domain walls) and the normalisation of eq. (43), Nagasawa 2019.
#include "solver.h"

#include <cmath>
#include <limits>

namespace saucepan {
namespace mpm {

void Simulation::applyBoundary(Vec3& v, const Vec3& n, const Vec3& vWall, Boundary type, double friction) const
{
    if (type == Boundary::Sticky) {
        v = vWall;
        return;
    }
    Vec3 rel = v - vWall;
    const double vn = rel.dot(n);
    if (type == Boundary::Separate && vn >= 0) return; // leaving the wall
    rel -= vn * n;
    if (friction > 0) rel = internal::coulomb(rel, friction * std::abs(vn)); // by friction * |normal speed removed|
    v = rel + vWall;
}

namespace internal {

PosedCollider poseCollider(const Collider& c, double tPose, double tVelocity)
{
    PosedCollider pc{&c, {}, {}, {}, {}, {}, {}, {}};
    c.motion.pose(tPose, pc.R, pc.T);
    pc.Rinv = pc.R.conjugate();
    c.motion.velocity(tVelocity, pc.v, pc.omega);
    Vec3 llo, lhi;
    c.sdf->bounds(llo, lhi);
    pc.lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    pc.hi = -pc.lo;
    const bool unbounded = !llo.allFinite() || !lhi.allFinite();
    if (unbounded) {
        pc.lo = Vec3::Constant(-std::numeric_limits<double>::infinity());
        pc.hi = -pc.lo;
    } else {
        for (int k = 0; k < 8; ++k) {
            const Vec3 corner((k & 1) ? lhi[0] : llo[0], (k & 2) ? lhi[1] : llo[1], (k & 4) ? lhi[2] : llo[2]);
            const Vec3 w = pc.R * corner + pc.T;
            pc.lo = pc.lo.cwiseMin(w);
            pc.hi = pc.hi.cwiseMax(w);
        }
    }
    return pc;
}

} // namespace internal

namespace {

/// The bore of an emitting nozzle: the nodes within 1.5 cells behind its disk move at its speed.
struct Bore {
    Vec3 center;    // [m]
    Vec3 direction; // unit flow direction
    Vec3 velocity;  // [m/s]
    double radius;  // [m]
};

} // namespace

void Simulation::gridUpdate(double dt)
{
    const double dx = mDomain.dx;
    const std::size_t K = mNumMaterials; // constituents
    const bool mixing = mMixingNodes;
    mPosedColliders.clear();
    for (const Collider& c : mColliders) mPosedColliders.push_back(internal::poseCollider(c, mTime + dt, mTime));
    const std::vector<internal::PosedCollider>& posed = mPosedColliders;
    std::vector<Bore> bores;
    for (const Emitter& e : mEmitters)
        if (mTime >= e.start && mTime < e.stop)
            bores.push_back({e.center, e.direction, e.speed * e.direction, e.radius});

    // Integrator::Projection: record at each node the boundary conditions applied, as the normals the pressure must
    // not change the velocity along (pressure.cpp). The explicit path does none of this.
    const bool record = mSettings.integrator == Integrator::Projection;
    // A node inside a collider, or on its surface to round-off, takes its condition, as a node on a domain wall
    // does. Without the surface's own nodes a sticky plane laid through a plane of nodes (a floor at z = 0.02 m
    // with 1 mm cells) would touch no node the sauce reaches, since a particle's stencil ends 1 + l cells from it:
    // a film on it slid freely with "explicit" and sank into it with "projection".
    const double onSurface = 1e-6 * dx; // [m]
#pragma omp parallel for schedule(dynamic, 4)
    for (long long t = 0; t < static_cast<long long>(mActiveBlocks.size()); ++t)
        forBlockNodes(static_cast<std::size_t>(t), [&](int gi, int gj, int gk, std::size_t n) {
            const double m = mNodeMass[n];
            if (m <= 0) return;
            Vec3 normals[4];
            int numNormals = 0;
            bool fixed = false;
            Vec3 firstWall = Vec3::Zero(); // the first slip condition's wall velocity [m/s] and friction [-]
            double firstFriction = 0;
            // a condition that acts on the velocity @a v now: sticky fixes it, slip (and separate moving in)
            // fixes its normal part
            auto note = [&](const Vec3& v, const Vec3& nrm, const Vec3& vWall, Boundary type, double friction) {
                if (!record) return;
                if (type == Boundary::Sticky) fixed = true;
                else if (type == Boundary::Slip || (v - vWall).dot(nrm) < 0) {
                    if (numNormals == 0) firstWall = vWall, firstFriction = friction;
                    if (numNormals < 4) normals[numNormals++] = nrm;
                    else fixed = true;
                }
            };
            Vec3 v = mNodeVelocity[n] / m + dt * mDomain.gravity; // momentum to velocity, plus gravity [m/s]
            const int idx[3] = {gi - mNodeOffset[0], gj - mNodeOffset[1], gk - mNodeOffset[2]}; // logical index
            const Vec3 xi = mDomain.lo + dx * Vec3(idx[0], idx[1], idx[2]); // node position [m]
            for (const internal::PosedCollider& pc : posed) {
                if ((xi.array() < pc.lo.array() - dx).any() || (xi.array() > pc.hi.array() + dx).any()) continue;
                const Vec3 local = pc.Rinv * (xi - pc.T);
                const Sdf& sdf = *pc.collider->sdf;
                if (sdf.phi(local) >= onSurface) continue;
                const Vec3 normal = pc.R * sdf.gradient(local);
                const Vec3 vc = pc.v + pc.omega.cross(xi - pc.T); // the collider's velocity at the node
                note(v, normal, vc, pc.collider->type, pc.collider->friction);
                applyBoundary(v, normal, vc, pc.collider->type, pc.collider->friction);
            }
            for (const Bore& b : bores) { // the nozzle drives the material in its bore
                const Vec3 d = xi - b.center;
                const double along = d.dot(b.direction);
                if (along > 0 || along < -1.5 * dx) continue;
                if ((d - along * b.direction).norm() <= b.radius) {
                    v = b.velocity;
                    fixed = true;
                }
            }
            for (int a = 0; a < 3; ++a) { // the domain's walls: nodes on or beyond them
                if (mPeriodic[a]) continue;
                Vec3 normal = Vec3::Zero();
                if (idx[a] <= 0) {
                    normal[a] = 1;
                    const Wall& w = mDomain.walls[2 * a];
                    note(v, normal, w.velocity, w.type, w.friction);
                    applyBoundary(v, normal, w.velocity, w.type, w.friction);
                } else if (idx[a] >= mNumCells[a]) {
                    normal[a] = -1;
                    const Wall& w = mDomain.walls[2 * a + 1];
                    note(v, normal, w.velocity, w.type, w.friction);
                    applyBoundary(v, normal, w.velocity, w.type, w.friction);
                }
            }
            mNodeVelocity[n] = v;
            if (record) { // the subspace left free: Gram-Schmidt on the normals
                NodeConstraint c;
                Vec3 basis[3];
                int rank = 0;
                for (int q = 0; q < numNormals && !fixed; ++q) {
                    Vec3 u = normals[q];
                    for (int r = 0; r < rank; ++r) u -= u.dot(basis[r]) * basis[r];
                    const double len = u.norm();
                    if (len > 1e-6 * normals[q].norm()) basis[rank++] = u / len;
                    if (rank == 3) fixed = true;
                }
                if (fixed) c.kind = 3;
                else if (rank == 1) c = {basis[0], firstWall, 1, static_cast<float>(firstFriction)};
                else if (rank == 2) c = {basis[0].cross(basis[1]).normalized(), Vec3::Zero(), 2, 0.0f};
                mNodeConstraint[n] = c;
            }
            if (mixing) { // eq. (43), Nagasawa 2019: the nodal dynamic mixing ratios
                const double inv = mNodeVolume[n] > 0 ? 1.0 / mNodeVolume[n] : 0.0;
                float* nodeAlpha = &mNodeMixture[n * K];
                for (std::size_t c = 0; c < K; ++c) nodeAlpha[c] = static_cast<float>(nodeAlpha[c] * inv);
            }
        });
}

} // namespace mpm
} // namespace saucepan
