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
    if (friction > 0) { // Coulomb: the tangential speed drops by friction * |normal speed removed|
        const double vt = rel.norm();
        const double drop = friction * std::abs(vn);
        rel = vt > drop ? Vec3(rel * (1 - drop / vt)) : Vec3::Zero();
    }
    v = rel + vWall;
}

void Simulation::gridUpdate(double dt)
{
    const double dx = mDomain.dx;
    const bool mixing = !mGvol.empty();
    struct PosedCollider {
        const Collider* c;
        Quat R, Rinv;
        Vec3 T, v, omega, lo, hi;
    };
    std::vector<PosedCollider> posed;
    for (const Collider& c : mColliders) {
        PosedCollider pc{&c, {}, {}, {}, {}, {}, {}, {}};
        c.motion.pose(mTime + dt, pc.R, pc.T); // the collider where the material will be after this step
        pc.Rinv = pc.R.conjugate();
        c.motion.velocity(mTime, pc.v, pc.omega);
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
        posed.push_back(pc);
    }
    struct ActiveEmitter {
        Vec3 c, n, v;
        double r;
    };
    std::vector<ActiveEmitter> nozzles;
    for (const Emitter& e : mEmitters)
        if (mTime >= e.start && mTime < e.stop) nozzles.push_back({e.center, e.direction, e.speed * e.direction, e.radius});

#pragma omp parallel for schedule(dynamic, 4)
    for (long long t = 0; t < static_cast<long long>(mTouched.size()); ++t)
        forBlockNodes(mTouched[t], [&](int gi, int gj, int gk, std::size_t n) {
                const double m = mGm[n];
                if (m <= 0) return;
                Vec3 v = mGv[n] / m + dt * mDomain.gravity;
                const int idx[3] = {gi - mOffset[0], gj - mOffset[1], gk - mOffset[2]}; // logical node index
                const Vec3 xi = mDomain.lo + dx * Vec3(idx[0], idx[1], idx[2]);
                for (const PosedCollider& pc : posed) {
                    if ((xi.array() < pc.lo.array() - dx).any() || (xi.array() > pc.hi.array() + dx).any()) continue;
                    const Vec3 local = pc.Rinv * (xi - pc.T);
                    if (pc.c->sdf->phi(local) >= 0) continue;
                    const Vec3 normal = pc.R * pc.c->sdf->gradient(local);
                    const Vec3 vc = pc.v + pc.omega.cross(xi - pc.T); // the collider's velocity at the node
                    applyBoundary(v, normal, vc, pc.c->type, pc.c->friction);
                }
                for (const ActiveEmitter& e : nozzles) { // the nozzle drives the material in its bore
                    const Vec3 d = xi - e.c;
                    const double along = d.dot(e.n);
                    if (along > 0 || along < -1.5 * dx) continue;
                    if ((d - along * e.n).norm() <= e.r) v = e.v;
                }
                for (int a = 0; a < 3; ++a) {
                    if (mPeriodic[a]) continue;
                    Vec3 normal = Vec3::Zero();
                    if (idx[a] <= 0) {
                        normal[a] = 1;
                        const Wall& w = mDomain.walls[2 * a];
                        applyBoundary(v, normal, w.velocity, w.type, w.friction);
                    } else if (idx[a] >= mCells[a]) {
                        normal[a] = -1;
                        const Wall& w = mDomain.walls[2 * a + 1];
                        applyBoundary(v, normal, w.velocity, w.type, w.friction);
                    }
                }
                mGv[n] = v;
                if (mixing) { // eq. (43): nodal dynamic mixing ratios
                    const double inv = mGvol[n] > 0 ? 1.0 / mGvol[n] : 0.0;
                    float* ga = &mGa[n * mK];
                    for (std::size_t c = 0; c < mK; ++c) ga[c] = static_cast<float>(ga[c] * inv);
                }
            });
}

} // namespace mpm
} // namespace saucepan
