/// @file grid.cpp
/// @brief The grid update: node momentum to velocity plus gravity, the boundary conditions (SDF colliders at their
///        pose after the step, the nozzle bore, the domain walls) and the normalisation of eq. (43), Nagasawa 2019.
#include <limits>
#include "solver.h"
#include "../parallel.h"

#include <algorithm>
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

/// BoundaryPosition::Surface: a ghost node's sample lies at least this many times sum_a |n_a| cells outside the
/// surface, so that its trilinear cell lies outside a plane (the mirror point alone, as far out as the node is in,
/// made a ghost just inside read the next nodes' velocity as its own: measured unstable; half of this pinned films
/// on tilted planes, 0.67 of Nusselt's speed at 45 degrees)
constexpr double kGhostSample = 1.0;
/// BoundaryPosition::Surface: the coupled solve of the sample nodes' velocities (solveGhostCoupled) stops at this
/// relative residual or after this many iterations
constexpr double kGhostCoupledTolerance = 1e-10;
constexpr int kGhostCoupledIterations = 100;

/// The bore of an emitting nozzle: the nodes within 1.5 cells behind its disk move at its speed.
struct Bore {
    Vec3 center;    // [m]
    Vec3 direction; // unit flow direction
    Vec3 velocity;  // [m/s]
    double radius;  // [m]
};

/// Surface tension: passes of the 27-node (1, 2, 1)^3 / 64 box filter over the volume fraction c before its normal
/// and curvature are taken (docs/solver.md, "Surface tension": what the passes measured).
constexpr int kTensionSmoothing = 1;
/// Surface tension: a node's distance to the c~ = 1/2 surface, (c~ - 1/2) / |grad c~|, is taken at most this many
/// cells either way when its curvature is carried there, and the carrying divides kappa by at most 1 / this factor
/// (the smoothed band is about 2-3 cells either side; 1.5 cells read the 5-cell drop's Laplace pressure 12% high)
constexpr double kTensionReach = 3.0;
constexpr double kTensionCarry = 0.5;
/// Surface tension, height functions (surfaceTensionImpulse): a column walks at most kHeightReach nodes either way
/// from its start; c at or below kHeightAir is air, at or above kHeightSauce sauce, and a peak of c at or above
/// kHeightPeak ends it in the sauce (a column through a small drop's rim never reaches 0.95; the particles' noise
/// keeps c under it inside in places)
constexpr int kHeightReach = 8;
constexpr double kHeightAir = 0.02, kHeightSauce = 0.95, kHeightPeak = 0.6;
/// Surface tension, TensionForce::Balanced: a node without a height curvature takes no pressure where c~ is at
/// least this (the band's inner side, where -div n of a nearly flat c~ is the particles' noise)
constexpr double kBalancedInside = 0.9;
/// Surface tension: the band's integral of the force is taken over this many nodes either way of a node
constexpr int kBandReach = 5;
/// Surface tension: |grad c| below this over dx has no normal (n = 0): c is flat there, inside or outside the sauce.
constexpr double kTensionFlat = 1e-3;
/// Surface tension: the nodes within this many cells of a wetting solid's surface (either side) take its volume
/// fraction rule (wetSolids): the particles' kernels reach 1.5 + 0.25 cells.
constexpr double kWetReach = 2.0;

} // namespace

void Simulation::surfaceTensionImpulse(double dt)
{
    // The continuum surface force (Brackbill, Kothe & Zemach 1992, "A continuum method for modeling surface
    // tension", J. Comput. Phys. 100:335, section 2): the surface tension, a force on the interface, as a volume
    // force in the band where the volume fraction c goes from 1 (sauce) to 0 (air),
    //     f = gamma kappa grad c,    n = grad c / |grad c|,    kappa = -div n            [N/m^3, -, 1/m]
    // (their F_sv = sigma kappa grad c~ / [c], with the jump [c] = 1), in their density-weighted form: the force
    // scaled by rho / <rho>, the density over the mean of the two phases', which for sauce (rho c) against air of no
    // mass is 2 c, so that f = 2 c gamma kappa grad c. Its integral across the band is still gamma kappa (the jump
    // of c^2 is that of c, 1), the Laplace pressure jump, but its acceleration f / (rho c) is bounded where c -> 0:
    // a node at the surface with a little mass is not flung off. On the nodes, by central differences:
    //     c_i = min(1, V_i / dx^3),  V_i = sum_p V0 w_ip  (the nodes' volume of eq. 43's denominator),
    //     c~ = kTensionSmoothing passes of the (1,2,1)^3/64 box filter over c,
    //     g_i = grad c~ (central), n_i = g_i / |g_i|,
    //     kappa_i = the surface's curvature from the heights of c over the columns around the node, over the
    //               band integral I_i (below); where a column has none, -div n (central, from the neighbours'
    //               n) carried to the surface c~ = 1/2,
    //     dv_i = dt 2 c_i gamma_i kappa_i g_i dx^3 / m_i                                                   [m/s]
    // with gamma_i the volume-weighted mean of the particles' gamma_p around the node (a mixture's gamma_p is the
    // mass-fraction mean of its constituents'). Each pass writes its own nodes and gathers from the last pass's, so
    // the result is the same for any thread count.
    const double dx = mDomain.dx, cellVolume = dx * dx * dx; // [m], [m^3]
    const std::size_t slots = mActiveBlocks.size(), nodes = 64 * slots;
    // each active slot's 27 neighbouring blocks (offsets -1..1 per axis, periodic axes wrap), kNoBlock if inactive:
    // a function of the active blocks alone, so built again only when they change
    if (mSlotNeighbourKeys != mActiveBlocks) {
        mSlotNeighbours.assign(27 * slots, kNoBlock);
        for (std::size_t s = 0; s < slots; ++s) {
            int b[3];
            blockCoords(mActiveBlocks[s], b);
            for (int e = 0; e < 27; ++e) {
                int q[3] = {b[0] + e % 3 - 1, b[1] + (e / 3) % 3 - 1, b[2] + e / 9 - 1};
                bool ok = true;
                for (int a = 0; a < 3; ++a)
                    if (q[a] < 0 || q[a] >= mNumBlocks[a]) {
                        if (mPeriodic[a]) q[a] = (q[a] + mNumBlocks[a]) % mNumBlocks[a];
                        else ok = false;
                    }
                if (!ok) continue;
                const std::uint32_t key =
                    static_cast<std::uint32_t>((q[2] * mNumBlocks[1] + q[1]) * mNumBlocks[0] + q[0]);
                const auto it = std::lower_bound(mActiveBlocks.begin(), mActiveBlocks.end(), key);
                if (it != mActiveBlocks.end() && *it == key)
                    mSlotNeighbours[27 * s + e] = static_cast<std::uint32_t>(it - mActiveBlocks.begin());
            }
        }
        mSlotNeighbourKeys = mActiveBlocks;
    }
    // Each pass works slot by slot on a tile: the slot's 4 x 4 x 4 nodes and the shell of one node around them
    // (local coordinates -1..4 per axis), copied from the 27 blocks at once, a node of an inactive block 0. The
    // passes' sums run in the order they did when each node looked its neighbours up, so the bits are the same.
    // tile(s, value, T, zero, faces): T[tileAt(i, j, k)] = value(storage index) of the node at local (i, j, k) of
    // slot s; with faces, only the slot's nodes and the shell's face nodes (what central differences read: the
    // shell's edges and corners are left unset)
    auto tile = [&](std::size_t s, auto&& value, auto* T, auto zero, bool faces) {
        static constexpr int from[3] = {0, 1, 5}, to[3] = {1, 5, 6}, local[3] = {3, 0, 0}; // per offset -1, 0, 1
        const std::uint32_t* around = &mSlotNeighbours[27 * s];
        for (int e = 0; e < 27; ++e) {
            const int ox = e % 3, oy = (e / 3) % 3, oz = e / 9;
            if (faces && (ox != 1) + (oy != 1) + (oz != 1) > 1) continue;
            const std::uint32_t t = around[e];
            const std::size_t base = 64 * static_cast<std::size_t>(t);
            for (int tz = from[oz]; tz < to[oz]; ++tz)
                for (int ty = from[oy]; ty < to[oy]; ++ty)
                    for (int tx = from[ox]; tx < to[ox]; ++tx) {
                        const int lx = local[ox] + tx - from[ox], ly = local[oy] + ty - from[oy],
                                  lz = local[oz] + tz - from[oz];
                        T[(tz * 6 + ty) * 6 + tx] =
                            t == kNoBlock ? zero
                                          : value(base + static_cast<std::size_t>((lz << 4) | (ly << 2) | lx));
                    }
        }
    };
    auto tileAt = [](int i, int j, int k) { return ((k + 1) * 6 + (j + 1)) * 6 + (i + 1); };
    // fn(s) for every active slot, in parallel
    auto forSlots = [&](auto&& fn) {
#pragma omp parallel for schedule(dynamic, 4)
        for (long long t = 0; t < static_cast<long long>(slots); ++t) fn(static_cast<std::size_t>(t));
    };
    auto local = [](int i, int j, int k) { return static_cast<std::size_t>((k << 4) | (j << 2) | i); };
    if (kTensionSmoothing != 1) internal::fitGrid(mTensionFraction, nodes); // c, or a pass's buffer
    internal::fitGrid(mTensionScratch, nodes);
    internal::fitGrid(mTensionGradient, nodes);
    internal::fitGrid(mTensionNormal, nodes);
    internal::fitGrid(mTensionDv, nodes);
    internal::fitGrid(mTensionBand, slots);
    auto fraction = [&](std::size_t q) { return std::min(1.0, mNodeVolume[q] / cellVolume); }; // c_i [-]
    // with solids that wet, c is laid out first and carried into them (wetSolids), and the first pass reads it
    const bool wet = wettingSolids();
    if (wet) {
        internal::fitGrid(mTensionFraction, nodes);
        forSlots([&](std::size_t s) {
            for (std::size_t q = 64 * s; q < 64 * s + 64; ++q) mTensionFraction[q] = fraction(q);
        });
        wetSolids(mTensionFraction); // c inside the solids that wet (Wetting: not Air)
    }
    // c~ = (1,2,1)^3/64 * c, kTensionSmoothing passes (without wetting solids the first gathers c from the volumes);
    // no node outside: c = 0
    for (int pass = 0; pass < kTensionSmoothing; ++pass) {
        const std::vector<double>& in = pass % 2 == 1 ? mTensionScratch : mTensionFraction;
        std::vector<double>& out = pass % 2 == 0 ? mTensionScratch : mTensionFraction;
        forSlots([&](std::size_t s) {
            double T[216];
            if (pass == 0 && !wet) tile(s, fraction, T, 0.0, false);
            else tile(s, [&](std::size_t q) { return in[q]; }, T, 0.0, false);
            double* o = &out[64 * s];
            if (std::all_of(T, T + 216, [](double v) { return v == 0.0; })) { // no sauce near: every sum is 0
                std::fill(o, o + 64, 0.0);
                return;
            }
            // a row's 4 nodes at once (each its own sum, its terms in the order dk, dj, di)
            for (int k = 0; k < 4; ++k)
                for (int j = 0; j < 4; ++j) {
                    double sum[4] = {0, 0, 0, 0};
                    for (int dk = -1; dk <= 1; ++dk)
                        for (int dj = -1; dj <= 1; ++dj)
                            for (int di = -1; di <= 1; ++di) {
                                const double w = (di ? 1.0 : 2.0) * (dj ? 1.0 : 2.0) * (dk ? 1.0 : 2.0) / 64.0;
                                const double* row = &T[tileAt(di, j + dj, k + dk)];
                                for (int i = 0; i < 4; ++i) sum[i] += w * row[i];
                            }
                    for (int i = 0; i < 4; ++i) o[local(i, j, k)] = sum[i];
                }
        });
    }
    if (kTensionSmoothing == 0 && !wet)
        forSlots([&](std::size_t s) {
            for (std::size_t q = 64 * s; q < 64 * s + 64; ++q) mTensionFraction[q] = fraction(q);
        });
    // the smoothed fraction (the weight 2 c_i below takes the raw one from mNodeVolume)
    const std::vector<double>& smooth = kTensionSmoothing % 2 == 1 ? mTensionScratch : mTensionFraction;
    // g = grad c~, n = g / |g|; a slot is in the band if a node of it with mass has n != 0
    forSlots([&](std::size_t s) {
        double T[216];
        tile(s, [&](std::size_t q) { return smooth[q]; }, T, 0.0, true);
        mTensionBand[s] = 0;
        for (int k = 0; k < 4; ++k)
            for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                    const std::size_t n = 64 * s + local(i, j, k);
                    const Vec3 g(T[tileAt(i + 1, j, k)] - T[tileAt(i - 1, j, k)],
                                 T[tileAt(i, j + 1, k)] - T[tileAt(i, j - 1, k)],
                                 T[tileAt(i, j, k + 1)] - T[tileAt(i, j, k - 1)]);
                    if (g[0] == 0 && g[1] == 0 && g[2] == 0) { // c~ flat here: no gradient, no normal (as below)
                        mTensionGradient[n] = mTensionNormal[n] = Vec3::Zero();
                        continue;
                    }
                    mTensionGradient[n] = g / (2 * dx);
                    const double len = g.norm() / (2 * dx); // [1/m]
                    mTensionNormal[n] = len > kTensionFlat / dx ? Vec3(mTensionGradient[n] / len) : Vec3::Zero();
                    // Brackbill, Kothe & Zemach's wall adhesion (1992, section 2.4): on and in a solid
                    // with a contact angle theta, the normal is turned to it, n = -cos(theta) n_s + sin(theta) t,
                    // n_s the solid's outward normal and t the direction along the solid of c~'s own normal, so
                    // that the curvature -div n of the nodes next to the solid bends the surface to meet it at
                    // theta (n points into the sauce: at 0 degrees, a film on the solid, n = -n_s)
                    if (wet && !mTensionWallAngle.empty() && !std::isnan(mTensionWallAngle[n]) &&
                        !mTensionNormal[n].isZero()) {
                        const Vec3& ns = mTensionWall[n];
                        const Vec3 t = mTensionNormal[n] - mTensionNormal[n].dot(ns) * ns;
                        const double theta = mTensionWallAngle[n];
                        if (t.norm() > 1e-6)
                            mTensionNormal[n] = -std::cos(theta) * ns + std::sin(theta) * t.normalized();
                    }
                    if (mNodeMass[n] > 0 && !mTensionNormal[n].isZero()) mTensionBand[s] = 1;
                }
    });
    const double gammaScene = mTensionGammaMax; // [N/m], every constituent's when they are the same
    const double kappaMax = 2.0 / dx;           // [1/m]: a sphere of one cell's radius; beyond it is not resolved
    // The curvature at the surface, by height functions (Cummins, Francois & Kothe 2005, "Estimating curvature
    // from volume fractions", Comput. Struct. 83:425; Popinet 2009, "An accurate adaptive solver for
    // surface-tension-driven interfacial flows", J. Comput. Phys. 228:5838, section 3): along the axis a of
    // grad c~'s largest component (toward the sauce), a column's height is the sum of the fraction c over it,
    // the position of the step from 0 to 1 that holds as much; the heights h of neighbouring columns describe
    // the surface as a graph over the other two axes p, q, and
    //     kappa = (h_pp (1 + h_q^2) + h_qq (1 + h_p^2) - 2 h_pq h_p h_q) / (1 + h_p^2 + h_q^2)^(3/2) / dx      [1/m]
    // by central differences over 3 x 3 columns (h in cells). The heights are of the unsmoothed c (min(1, V_i /
    // dx^3); a column that meets a node a wetting solid set has none): c~'s box filter blurs the surface across,
    // which bends a small sphere's heights more (the 5-cell drop's curvature read +14%), and each node takes the
    // (1, 2, 1)^2 / 16 mean of the curvatures of the 3 x 3 columns around its own (from 5 x 5 heights), for the
    // particles' noise in c. Every node of a column sees the same surface: the force's curvature is the surface's,
    // wherever in the band the weight 2 c puts it, with no carrying. Where a column does not reach both the air and the
    // sauce (a thread or sheet under a few cells, a surface too steep for the axis) the node keeps the divergence
    // curvature carried to the surface (below).
    // A node of slot s at local (i[0], i[1], i[2]); step() moves it one node along axis a (d = +-1) through the
    // slots' neighbour table, false past the active blocks
    struct Cursor {
        std::uint32_t slot;
        int i[3];
    };
    auto step = [&](Cursor& c, int a, int d) {
        c.i[a] += d;
        if (c.i[a] >= 0 && c.i[a] < 4) return true;
        const std::uint32_t t = mSlotNeighbours[27 * c.slot + 13 + d * (a == 0 ? 1 : a == 1 ? 3 : 9)];
        if (t == kNoBlock) return false;
        c.slot = t;
        c.i[a] -= 4 * d;
        return true;
    };
    auto at = [&](const Cursor& c) { return 64 * static_cast<std::size_t>(c.slot) + local(c.i[0], c.i[1], c.i[2]); };
    const double nan = std::numeric_limits<double>::quiet_NaN();
    // c [-] at node q, NaN where a wetting solid set it (wetSolids): the solid's c is there for the contact angle
    // and the box filter, but it is no surface a column could measure (the mirrored sauce ends kWetReach cells
    // inside a solid, a flat false bottom that bent the heights along a neutral floor and lifted drops off it)
    auto raw = [&](std::size_t q) {
        const double c0 = fraction(q);
        return wet && mTensionFraction[q] != c0 ? nan : c0;
    };
    // The height of the column through @a start along sgn e_a [cells from the start]: the column runs from the
    // start back to the air (c <= kHeightAir, or past the active blocks) and on into the sauce (c >=
    // kHeightSauce, or a peak of c >= kHeightPeak: as thick as the sauce gets along it), and its step from 0 to
    // 1 lies at in + 1/2 - sum c, with in the sauce end's offset; NaN if either end is beyond kHeightReach nodes
    auto columnHeight = [&](const Cursor& start, int a, int sgn) {
        const double c0 = raw(at(start));
        if (std::isnan(c0)) return nan;
        double S = c0;
        if (c0 > kHeightAir) {
            Cursor c = start;
            for (int m = 1;; ++m) {
                if (m > kHeightReach) return nan;
                if (!step(c, a, -sgn)) break;
                const double v = raw(at(c));
                if (std::isnan(v)) return nan;
                S += v;
                if (v <= kHeightAir) break;
            }
        }
        int in = 0;
        if (c0 < kHeightSauce) {
            Cursor c = start;
            for (;;) {
                if (++in > kHeightReach || !step(c, a, sgn)) return nan;
                const double v = raw(at(c));
                if (std::isnan(v)) return nan;
                S += v;
                if (v >= kHeightSauce) break;
                if (v >= kHeightPeak) {
                    Cursor next = c;
                    if (!step(next, a, sgn) || !(raw(at(next)) > v)) break;
                }
            }
        }
        return in + 0.5 - S;
    };
    // The column axis of a node with gradient @a g: that of its largest component, and the sign toward the sauce;
    // their index 2 a + (sign > 0) in mTensionNeed, mTensionColumn and mTensionKappa
    auto columnAxis = [](const Vec3& g, int& axis, int& sign) {
        int a = 0;
        for (int b = 1; b < 3; ++b)
            if (std::abs(g[b]) > std::abs(g[a])) a = b;
        axis = a;
        sign = g[a] > 0 ? 1 : -1;
        return 2 * a + (sign > 0);
    };
    // fn(cursor) for the 5 x 5 nodes around @a node across axis a (offsets -2..2 along p, q), in the order p, q;
    // false if one lies past the active blocks
    auto across = [&](const Cursor& node, int a, auto&& fn) {
        const int p = (a + 1) % 3, q = (a + 2) % 3;
        Cursor row = node;
        for (int t = 0; t < 2; ++t)
            if (!step(row, p, -1)) return false;
        for (int dp = -2; dp <= 2; ++dp) {
            Cursor c = row;
            for (int t = 0; t < 2; ++t)
                if (!step(c, q, -1)) return false;
            for (int dq = -2; dq <= 2; ++dq) {
                fn(c, dp, dq);
                if (dq < 2 && !step(c, q, 1)) return false;
            }
            if (dp < 2 && !step(row, p, 1)) return false;
        }
        return true;
    };
    // kappa [1/m] at @a node from the heights along its column axis @a a (sign @a sgn) of the 5 x 5 columns
    // around it (mTensionColumn): the (1, 2, 1)^2 / 16 mean of the curvatures of the 3 x 3 columns around its
    // own; false if a column has no height
    auto heightCurvature = [&](const Cursor& node, int a, int sgn, double& kappa) {
        double H[5][5]; // [p offset + 2][q offset + 2]
        const int e = 2 * a + (sgn > 0);
        if (!across(node, a,
                    [&](const Cursor& c, int dp, int dq) { H[dp + 2][dq + 2] = mTensionColumn[6 * at(c) + e]; }))
            return false;
        for (const auto& r : H)
            for (double h : r)
                if (std::isnan(h)) return false;
        kappa = 0;
        for (int u = 1; u <= 3; ++u)
            for (int v = 1; v <= 3; ++v) {
                const double hp = 0.5 * (H[u + 1][v] - H[u - 1][v]), hq = 0.5 * (H[u][v + 1] - H[u][v - 1]);
                const double hpp = H[u + 1][v] - 2 * H[u][v] + H[u - 1][v];
                const double hqq = H[u][v + 1] - 2 * H[u][v] + H[u][v - 1];
                const double hpq = 0.25 * (H[u + 1][v + 1] - H[u + 1][v - 1] - H[u - 1][v + 1] + H[u - 1][v - 1]);
                const double w = 1 + hp * hp + hq * hq;
                kappa += (u == 2 ? 2.0 : 1.0) * (v == 2 ? 2.0 : 1.0) / 16.0 *
                         (hpp * (1 + hq * hq) + hqq * (1 + hp * hp) - 2 * hpq * hp * hq) / (w * std::sqrt(w));
            }
        kappa /= dx;
        return true;
    };
    // The force's integral across the band along the node's column, I = sum_m c_m (c~_{m+1} - c~_{m-1}), that of
    // 2 c dc~: 1 where c and c~ are one profile, more where the box filter has moved c~'s surface inward of c's (a
    // small sphere: 1.07 at 5 cells a radius). Taken as 1 + sum_m (c_m - c~_m)(c~_{m+1} - c~_{m-1}) over
    // kBandReach nodes either way (the sum of c~ dc~ telescopes to 1 across the band, the rest is nought outside
    // it); kappa / I makes the band's pressure jump gamma kappa.
    auto bandIntegral = [&](const Cursor& node, int a, int sgn) {
        constexpr int W = kBandReach + 1;
        double cs[2 * W + 1], cr[2 * W + 1];
        for (int side = -1; side <= 1; side += 2) {
            Cursor c = node;
            bool inside = true;
            for (int m = 0; m <= W; ++m) {
                if (m && inside) inside = step(c, a, side * sgn);
                const std::size_t q = at(c);
                cs[W + side * m] = inside ? smooth[q] : 0.0;
                cr[W + side * m] = inside ? fraction(q) : 0.0;
            }
        }
        double I = 1;
        for (int m = 1; m < 2 * W; ++m) I += (cr[m] - cs[m]) * (cs[m + 1] - cs[m - 1]);
        return I;
    };
    // Every node of a column sees the same surface, so the curvature is taken once a column, at its node nearest
    // the surface: each node of the band with mass and a normal finds the surface along its column and marks the
    // node at the nearest whole offset as needing the curvature along this axis (mTensionNeed; every mark a 1, so
    // the same for any order), keeping where that curvature will be (mTensionSurface); each marked node then takes
    // the heights of the 5 x 5 columns around it and keeps kappa / I there (mTensionKappa, NaN where a column has
    // none)
    internal::fitGrid(mTensionNeed, 6 * nodes);
    internal::fitGrid(mTensionSurface, nodes);
    internal::fitGrid(mTensionKappa, 6 * nodes);
    internal::fitGrid(mTensionNeedColumn, 6 * nodes);
    internal::fitGrid(mTensionColumn, 6 * nodes);
    forSlots([&](std::size_t s) {
        std::fill(&mTensionNeed[384 * s], &mTensionNeed[384 * s] + 384, std::uint8_t(0));
        std::fill(&mTensionNeedColumn[384 * s], &mTensionNeedColumn[384 * s] + 384, std::uint8_t(0));
    });
    // per slot, whether a node of it is marked in mTensionNeed (needSlot) or mTensionNeedColumn (needColumnSlot):
    // the passes over the marks skip the others
    std::vector<std::uint8_t> needSlot(slots, 0), needColumnSlot(slots, 0);
    // the node of @a node's column at the surface along sgn e_a, @a h cells away; false past the active blocks
    auto surfaceNode = [&](Cursor& c, int a, int sgn, double h) {
        const long r = std::lround(h);
        for (long t = 0; t < std::abs(r); ++t)
            if (!step(c, a, r > 0 ? sgn : -sgn)) return false;
        return true;
    };
    forSlots([&](std::size_t s) {
        if (!mTensionBand[s]) return;
        for (int k = 0; k < 4; ++k)
            for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                    const std::size_t n = 64 * s + local(i, j, k);
                    if (!(mNodeMass[n] > 0) || mTensionNormal[n].isZero()) continue;
                    int a, sgn;
                    const int e = columnAxis(mTensionGradient[n], a, sgn);
                    Cursor c{static_cast<std::uint32_t>(s), {i, j, k}};
                    const double h = columnHeight(c, a, sgn);
                    mTensionColumn[6 * n + e] = h; // its own column's height, kept (2: known)
                    mTensionNeedColumn[6 * n + e] = 2;
                    mTensionSurface[n] = kNoNode;
                    if (std::isnan(h) || !surfaceNode(c, a, sgn, h)) continue;
                    mTensionSurface[n] = 6 * at(c) + e;
                    std::uint8_t& need = mTensionNeed[6 * at(c) + e];
#pragma omp atomic write
                    need = 1;
                    std::uint8_t& any = needSlot[c.slot];
#pragma omp atomic write
                    any = 1;
                }
    });
    // the heights of the 5 x 5 columns around each node that needs the curvature, each column once (a band
    // node's own column, among them when it is within 2 nodes across of a needing node, has its height already:
    // marked 2 above, and left so)
    forSlots([&](std::size_t s) {
        if (!needSlot[s]) return;
        for (std::size_t n = 64 * s; n < 64 * s + 64; ++n)
            for (int e = 0; e < 6; ++e) {
                if (!mTensionNeed[6 * n + e]) continue;
                const int q = static_cast<int>(n - 64 * s);
                across(Cursor{static_cast<std::uint32_t>(s), {q & 3, (q >> 2) & 3, q >> 4}}, e / 2,
                       [&](const Cursor& c, int, int) {
                           std::uint8_t& need = mTensionNeedColumn[6 * at(c) + e];
                           std::uint8_t was;
#pragma omp atomic read
                           was = need;
                           if (was == 2) return; // its height is known
#pragma omp atomic write
                           need = 1;
                           std::uint8_t& any = needColumnSlot[c.slot];
#pragma omp atomic write
                           any = 1;
                       });
            }
    });
    forSlots([&](std::size_t s) {
        if (!needColumnSlot[s]) return;
        for (std::size_t n = 64 * s; n < 64 * s + 64; ++n)
            for (int e = 0; e < 6; ++e) {
                if (mTensionNeedColumn[6 * n + e] != 1) continue;
                const int q = static_cast<int>(n - 64 * s);
                const Cursor c{static_cast<std::uint32_t>(s), {q & 3, (q >> 2) & 3, q >> 4}};
                mTensionColumn[6 * n + e] = columnHeight(c, e / 2, e % 2 ? 1 : -1);
            }
    });
    // TensionForce::Balanced: the traction's integral across the band is the jump of the cells' fraction, 1, so
    // the curvature is not divided by I
    const bool balanced = mSettings.tensionForce == TensionForce::Balanced;
    forSlots([&](std::size_t s) {
        if (!needSlot[s]) return;
        for (int k = 0; k < 4; ++k)
            for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                    const std::size_t n = 64 * s + local(i, j, k);
                    for (int e = 0; e < 6; ++e) {
                        if (!mTensionNeed[6 * n + e]) continue;
                        const Cursor c{static_cast<std::uint32_t>(s), {i, j, k}};
                        const int a = e / 2, sgn = e % 2 ? 1 : -1;
                        double kappa;
                        mTensionKappa[6 * n + e] =
                            heightCurvature(c, a, sgn, kappa)
                                ? std::clamp(balanced ? kappa
                                                      : kappa / std::max(kTensionCarry, bandIntegral(c, a, sgn)),
                                             -kappaMax, kappaMax)
                                : nan;
                    }
                }
    });
    if (balanced) internal::fitGrid(mTensionPressure, nodes);
    if (balanced) internal::fitGrid(mTensionImpulse, nodes); // its traction's impulse (applyBalancedTension)
    forSlots([&](std::size_t s) {
        Vec3* dv = &mTensionDv[64 * s];
        std::fill(dv, dv + 64, Vec3::Zero());
        if (balanced) std::fill(&mTensionPressure[64 * s], &mTensionPressure[64 * s] + 64, 0.0);
        if (!mTensionBand[s]) return; // no node of it with mass has a normal: no force
        Vec3 N[216];
        tile(s, [&](std::size_t q) { return mTensionNormal[q]; }, N, Vec3(Vec3::Zero()), true);
        for (int k = 0; k < 4; ++k)
            for (int j = 0; j < 4; ++j)
                for (int i = 0; i < 4; ++i) {
                    const std::size_t n = 64 * s + local(i, j, k);
                    const double m = mNodeMass[n];
                    if (!(m > 0) || mTensionNormal[n].isZero()) continue;
                    // kappa = -div n, central differences [1/m]
                    const double div = (N[tileAt(i + 1, j, k)][0] - N[tileAt(i - 1, j, k)][0] +
                                        N[tileAt(i, j + 1, k)][1] - N[tileAt(i, j - 1, k)][1] +
                                        N[tileAt(i, j, k + 1)][2] - N[tileAt(i, j, k - 1)][2]) / (2 * dx);
                    const double kappa0 = std::clamp(-div, -kappaMax, kappaMax);
                    const double gamma = mTensionPerParticle
                                             ? (mNodeVolume[n] > 0 ? mNodeGamma[n] / mNodeVolume[n] : 0.0)
                                             : gammaScene; // [N/m]
                    const double weight = 2.0 * std::min(1.0, mNodeVolume[n] / cellVolume); // rho / <rho> = 2 c
                    // The curvature at the node is that of the level set of c~ through it, which lies
                    // d = (c~ - 1/2) / |g| inside the surface c~ = 1/2 (d < 0: outside); carried along n to the
                    // surface as for a sphere, where both principal curvatures are kappa/2 and the level set at
                    // depth d has 2 / (r0 - d):
                    //     kappa_0 = kappa / (1 + kappa d / 2)                                              [1/m]
                    // (exact for a sphere; the parallel surface's mean curvature otherwise, to first order in d).
                    // Without it the force, which the weight 2 c puts mostly on the band's inner side (d > 0,
                    // larger kappa), read the resting 5-cell drop's Laplace pressure 37% high (docs/solver.md,
                    // "Surface tension").
                    const double len = mTensionGradient[n].norm(); // [1/m]
                    const double d = std::clamp((smooth[n] - 0.5) / len, -kTensionReach * dx,
                                                kTensionReach * dx); // [m]
                    double kappa = std::clamp(kappa0 / std::max(kTensionCarry, 1.0 + 0.5 * kappa0 * d),
                                              -kappaMax, kappaMax); // [1/m]
                    // the height-function curvature of the node's column, where it has one
                    const bool heights =
                        mTensionSurface[n] != kNoNode && !std::isnan(mTensionKappa[mTensionSurface[n]]);
                    if (heights) kappa = mTensionKappa[mTensionSurface[n]];
                    if (balanced) { // the pressure gamma kappa whose traction project() applies [Pa]: at the
                        // nodes with a height curvature or on the band's outer side (c~ < 0.9), not deep inside
                        // where the carried curvature of a nearly flat c~ is noise
                        mTensionPressure[n] = heights || smooth[n] < kBalancedInside ? gamma * kappa : 0.0;
                        continue;
                    }
                    // dv = dt f dx^3 / m_i, f = 2 c gamma kappa grad c [N/m^3]
                    dv[local(i, j, k)] = (dt * weight * gamma * kappa * cellVolume / m) * mTensionGradient[n];
                }
    });
}

bool Simulation::wettingSolids() const
{
    for (const Collider& col : mColliders)
        if (col.wetting != Wetting::Air) return true;
    for (const Wall& w : mDomain.walls)
        if (w.wetting != Wetting::Air) return true;
    return false;
}

void Simulation::wetSolids(std::vector<double>& c)
{
    // A solid is air to the volume fraction unless it says otherwise: c = 0 inside it, so that the sauce's surface
    // band runs along the solid as along a free surface and the sauce meets it at the largest angle, 180 degrees
    // (Wetting::Air). Brackbill, Kothe & Zemach (1992, section 2.4, "wall adhesion") set the contact angle by
    // turning the interface normal at the wall; here the volume fraction is carried into the solid instead, before
    // the smoothing, so that normals and curvature follow from it as everywhere else. With d the signed distance
    // to the surface (d > 0 outside, [m]) and n its normal, for the nodes within kWetReach cells of it:
    //     Neutral: c(x) = c0(x) + c0(x - 2 d n)   (the particles mirrored across the surface: a node next to it
    //              has its kernel's missing part back, one inside is the mirror of one outside), so that the
    //              surface continues straight into the solid: the sauce meets it square (90 degrees);
    //              at a contact angle theta other than 90 degrees (through the sauce), the image shifted along the
    //              solid: c(x) = c0(x) + c0(x - 2 d n + 2 d cot(theta) e), e the unit direction along the solid
    //              from the sauce towards the air (-grad c0 at the foot x - d n, less its normal part). A surface
    //              that meets the solid at theta is then continued straight into it (the image of its point at
    //              height d lies on the continuation at depth d), as Afkhami & Bussmann (2008, "Height functions
    //              for applying contact angles to 2D VOF simulations", Int. J. Numer. Meth. Fluids 57:453) continue
    //              the heights into the wall's ghost cells; theta < 90 carries more sauce into the solid (towards
    //              Wet), theta > 90 less (towards Air); the normal on and in the solid is turned to theta too
    //              (surfaceTensionImpulse, Brackbill et al.'s wall adhesion);
    //     Wet:     the same outside, and c = 1 inside: the solid is sauce, the free surface runs on into the
    //              solid's and the sauce's edge spreads along it (a wetting contact, under 90 degrees);
    // c0 the fraction from the particles, limited to 1. Without the mirrored part a node on the surface holds half
    // a node's volume under the sauce, c = 1/2: a dip that reads as a surface along the solid (a drop set down
    // with only the inside mirrored settled at 117 degrees, not 90). The nearest wetting solid decides. Samples
    // read c0 (@a c as it came), the results go to a copy: the same for any thread count.
    if (!wettingSolids()) return;
    const double dx = mDomain.dx;
    mTensionWet.assign(c.begin(), c.end());
    // the normal's wall condition: only with a contact angle somewhere (else no per-node storage at all)
    bool angles = false;
    for (const Collider& col : mColliders) angles = angles || !std::isnan(col.contactAngle);
    for (const Wall& w : mDomain.walls) angles = angles || !std::isnan(w.contactAngle);
    mTensionWall.assign(angles ? c.size() : 0, Vec3::Zero());
    mTensionWallAngle.assign(angles ? c.size() : 0, kNoContactAngle);
    // trilinear, over the active nodes (0 elsewhere) [-]: the corners' storage by nodeAt's search of the active
    // blocks (a cell across blocks, or an axis periodic), one search when the cell lies inside one block
    auto sampleAnywhere = [&](const int l0[3], const double f[3]) {
        std::size_t base = kNoNode;
        bool oneBlock = true;
        for (int a = 0; a < 3; ++a)
            oneBlock = oneBlock && !mPeriodic[a] && ((l0[a] + mNodeOffset[a]) & 3) != 3 &&
                       l0[a] + mNodeOffset[a] + 1 < mNumNodes[a];
        if (oneBlock) {
            base = nodeAt(l0);
            if (base == kNoNode) return 0.0; // the block is inactive: every corner holds no volume
        }
        double sum = 0;
        for (int corner = 0; corner < 8; ++corner) {
            int l[3];
            double w = 1;
            for (int a = 0; a < 3; ++a) {
                const int up = (corner >> a) & 1;
                l[a] = l0[a] + up;
                w *= up ? f[a] : 1 - f[a];
            }
            const std::size_t q = oneBlock ? base + static_cast<std::size_t>(((corner >> 2) & 1) << 4 |
                                                                              ((corner >> 1) & 1) << 2 | (corner & 1))
                                           : nodeAt(l);
            if (q != kNoNode && w > 0) sum += w * c[q];
        }
        return sum;
    };
    bool periodic = false;
    for (int a = 0; a < 3; ++a) periodic = periodic || mPeriodic[a];
    // the same at @a x [m] from the node of slot @a s (block coordinates @a b): the corners through the slots'
    // neighbour table (surfaceTensionImpulse) when they lie in the 27 blocks around s (the same nodes, weights and
    // sum as sampleAnywhere's, without the searches)
    auto sample = [&](std::size_t s, const int b[3], const Vec3& x) {
        const Vec3 g = (x - mDomain.lo) / dx;
        int l0[3];
        double f[3];
        for (int a = 0; a < 3; ++a) {
            const double fl = std::floor(g[a]);
            l0[a] = static_cast<int>(fl);
            f[a] = g[a] - fl;
        }
        if (periodic) return sampleAnywhere(l0, f);
        // per axis and corner side (up 0, 1): the neighbour's offset in the table, the node's bits in the block,
        // and whether the node lies in the domain
        int e[3][2], bits[3][2];
        bool in[3][2];
        for (int a = 0, stride = 1; a < 3; ++a, stride *= 3)
            for (int up = 0; up < 2; ++up) {
                const int gg = l0[a] + up + mNodeOffset[a];
                in[a][up] = gg >= 0 && gg < mNumNodes[a];
                const int rel = (gg >> 2) - b[a];
                if (in[a][up] && (rel < -1 || rel > 1)) return sampleAnywhere(l0, f);
                e[a][up] = (rel + 1) * stride;
                bits[a][up] = (gg & 3) << (2 * a);
            }
        const std::uint32_t* around = &mSlotNeighbours[27 * s];
        double sum = 0;
        for (int corner = 0; corner < 8; ++corner) {
            const int u0 = corner & 1, u1 = (corner >> 1) & 1, u2 = (corner >> 2) & 1;
            double w = 1;
            w *= u0 ? f[0] : 1 - f[0];
            w *= u1 ? f[1] : 1 - f[1];
            w *= u2 ? f[2] : 1 - f[2];
            if (!(w > 0) || !in[0][u0] || !in[1][u1] || !in[2][u2]) continue;
            const std::uint32_t t = around[e[0][u0] + e[1][u1] + e[2][u2]];
            if (t == kNoBlock) continue;
            sum += w * c[64 * static_cast<std::size_t>(t) + static_cast<std::size_t>(bits[0][u0] | bits[1][u1] |
                                                                                      bits[2][u2])];
        }
        return sum;
    };
    // The nearest wetting solid of each node (WetNode): found again only for blocks new since the last substep,
    // or for all when a solid moved; the rest is copied by block key (the same values: a function of the node and
    // the solids alone)
    std::vector<WetSolid> solids;
    for (const internal::PosedCollider& pc : mPosedColliders) {
        WetSolid w{pc.collider->sdf.get(), pc.collider->wetting, pc.collider->contactAngle, {}};
        const double pose[7] = {pc.R.x(), pc.R.y(), pc.R.z(), pc.R.w(), pc.T[0], pc.T[1], pc.T[2]};
        std::copy(pose, pose + 7, w.pose);
        solids.push_back(w);
    }
    for (const Wall& w : mDomain.walls) solids.push_back(WetSolid{nullptr, w.wetting, w.contactAngle, {}});
    const bool same = solids == mWetSolids;
    const std::size_t slots = mActiveBlocks.size();
    if (!same || mWetKeys != mActiveBlocks) {
        std::vector<WetNode> nodes(64 * slots);
        std::vector<std::uint8_t> slotNear(slots, 0);
        saucepan::internal::FirstError errors; // a collider's signed distance may throw (parallel.h)
#pragma omp parallel for schedule(dynamic, 4)
        for (long long t = 0; t < static_cast<long long>(slots); ++t)
            errors.guard([&] {
                const std::size_t slot = static_cast<std::size_t>(t);
                WetNode* out = &nodes[64 * slot];
                if (same) { // the block's nodes as found before, if it was active then
                    const auto it = std::lower_bound(mWetKeys.begin(), mWetKeys.end(), mActiveBlocks[slot]);
                    if (it != mWetKeys.end() && *it == mActiveBlocks[slot]) {
                        const std::size_t old = static_cast<std::size_t>(it - mWetKeys.begin());
                        std::copy(&mWetNodes[64 * old], &mWetNodes[64 * old] + 64, out);
                        slotNear[slot] = mWetSlotNear[old];
                        return;
                    }
                }
                for (int q = 0; q < 64; ++q) out[q] = WetNode{0.0, Vec3::Zero(), kNoContactAngle, Wetting::Air};
                int b[3];
                blockCoords(mActiveBlocks[slot], b);
                // whether a wetting solid may lie within kWetReach cells of one of the block's nodes: if none, each
                // has phi >= kWetReach dx at all of them and no node of the block has one (a collider outside its
                // bounds grown by the reach, or a distance-like phi at the block's centre over the reach and the
                // half diagonal; a wall its nodes are as far from)
                bool near = false;
                {
                    Vec3 lo, hi;
                    for (int a = 0; a < 3; ++a) {
                        lo[a] = mDomain.lo[a] + dx * (4 * b[a] - mNodeOffset[a]);
                        hi[a] = mDomain.lo[a] + dx * (std::min(4 * b[a] + 4, mNumNodes[a]) - 1 - mNodeOffset[a]);
                    }
                    const Vec3 centre = 0.5 * (lo + hi);
                    const double halfDiagonal = 0.5 * (hi - lo).norm(); // [m]
                    const double reach = kWetReach * dx;                // [m]
                    for (const internal::PosedCollider& pc : mPosedColliders) {
                        if (near) break;
                        if (pc.collider->wetting == Wetting::Air) continue;
                        if ((hi.array() < pc.lo.array() - reach).any() || (lo.array() > pc.hi.array() + reach).any())
                            continue;
                        near = !(pc.collider->sdf->lipschitz() &&
                                 pc.collider->sdf->phi(pc.toLocal(centre)) - halfDiagonal > reach * (1 + 1e-9));
                    }
                    for (int a = 0; a < 3 && !near; ++a) {
                        if (mPeriodic[a]) continue;
                        const int i0 = 4 * b[a] - mNodeOffset[a],
                                  i1 = std::min(4 * b[a] + 4, mNumNodes[a]) - 1 - mNodeOffset[a];
                        near = (mDomain.walls[2 * a].wetting != Wetting::Air && i0 * dx < reach) ||
                               (mDomain.walls[2 * a + 1].wetting != Wetting::Air && (mNumCells[a] - i1) * dx < reach);
                    }
                }
                if (!near) return;
                forBlockNodes(slot, [&](int gi, int gj, int gk, std::size_t n) {
                    const int idx[3] = {gi - mNodeOffset[0], gj - mNodeOffset[1], gk - mNodeOffset[2]};
                    const Vec3 xi = mDomain.lo + dx * Vec3(idx[0], idx[1], idx[2]);
                    WetNode& w = out[n - 64 * slot];
                    double d = kWetReach * dx; // [m], the signed distance to the nearest wetting solid (< 0 inside)
                    const internal::PosedCollider* nearest = nullptr; // the nearest if a collider, its local point
                    Vec3 local, normal = Vec3::Zero();
                    Wetting how = Wetting::Air;
                    double theta = kNoContactAngle; // [rad], the nearest solid's contact angle (Neutral; NaN: none)
                    for (const internal::PosedCollider& pc : mPosedColliders) {
                        if (pc.collider->wetting == Wetting::Air || !pc.mayHold(xi, kWetReach * dx)) continue;
                        const Vec3 at = pc.toLocal(xi);
                        const double phi = pc.collider->sdf->phi(at); // [m], < 0 inside
                        if (phi < d)
                            d = phi, nearest = &pc, local = at, how = pc.collider->wetting,
                            theta = pc.collider->contactAngle;
                    }
                    for (int a = 0; a < 3; ++a) {
                        if (mPeriodic[a]) continue;
                        for (int side = 0; side < 2; ++side) {
                            const Wall& wall = mDomain.walls[2 * a + side];
                            const double phi = (side ? mNumCells[a] - idx[a] : idx[a]) * dx; // [m], < 0 beyond it
                            if (wall.wetting != Wetting::Air && phi < d)
                                d = phi, nearest = nullptr, normal = wallNormal(a, side), how = wall.wetting,
                                theta = wall.contactAngle;
                        }
                    }
                    if (how == Wetting::Air) return;
                    if (nearest) normal = nearest->worldGradient(local); // only the nearest solid's normal is needed
                    w = WetNode{d, normal, theta, how};
                    slotNear[slot] = 1;
                });
            });
        errors.rethrow();
        mWetNodes.swap(nodes);
        mWetSlotNear.swap(slotNear);
        mWetKeys = mActiveBlocks;
        mWetSolids = solids;
    }
    // c at each node with a wetting solid near, from c0 around it
#pragma omp parallel for schedule(dynamic, 4)
    for (long long t = 0; t < static_cast<long long>(slots); ++t) {
        const std::size_t slot = static_cast<std::size_t>(t);
        if (!mWetSlotNear[slot]) continue;
        int b[3];
        blockCoords(mActiveBlocks[slot], b);
        forBlockNodes(slot, [&](int gi, int gj, int gk, std::size_t n) {
            const WetNode& w = mWetNodes[n];
            const Wetting how = w.how;
            if (how == Wetting::Air) return;
            const double d = w.d, theta = w.theta; // [m], [rad]
            const Vec3& normal = w.normal;
            if (how == Wetting::Wet && d <= 0) {
                mTensionWet[n] = 1.0;
                return;
            }
            const bool angle = how == Wetting::Neutral && !std::isnan(theta);
            const bool turn = angle && d <= 0; // the normal's wall condition here (surfaceTensionImpulse)
            if (c[n] >= 1.0 && !turn) return; // min(1, c + anything >= 0) is 1 already: as it came
            if (turn) {
                mTensionWall[n] = normal;
                mTensionWallAngle[n] = theta;
            }
            if (c[n] >= 1.0) return;
            if (d == 0) {
                mTensionWet[n] = std::min(1.0, 2 * c[n]);
                return;
            }
            const Vec3 xi = mDomain.lo + dx * Vec3(gi - mNodeOffset[0], gj - mNodeOffset[1], gk - mNodeOffset[2]);
            Vec3 image = xi - 2 * d * normal; // the mirror point [m]
            if (angle && std::abs(std::cos(theta)) > 1e-12) {
                // the image shifted along the solid by 2 d cot(theta) e, e the direction along it from the sauce
                // towards the air at the foot x - d n: -grad c0 there, less its normal part
                const Vec3 foot = xi - d * normal;
                Vec3 g;
                for (int a = 0; a < 3; ++a) {
                    Vec3 h = Vec3::Zero();
                    h[a] = dx;
                    g[a] = (sample(slot, b, foot + h) - sample(slot, b, foot - h)) / (2 * dx); // [1/m]
                }
                g -= g.dot(normal) * normal;
                const double gn = g.norm();
                if (gn > kTensionFlat / dx) image -= 2 * d / std::tan(theta) * g / gn;
            }
            mTensionWet[n] = std::min(1.0, c[n] + sample(slot, b, image));
        });
    }
    c.swap(mTensionWet);
}

void Simulation::gridUpdate(double dt)
{
    const double dx = mDomain.dx;
    const std::size_t K = mNumMaterials; // constituents
    const bool mixing = mMixingNodes;
    const bool tension = mTension;
    mPosedColliders.clear();
    for (const Collider& c : mColliders) mPosedColliders.push_back(internal::poseCollider(c, mTime + dt, mTime));
    if (tension) surfaceTensionImpulse(dt); // mTensionDv: the surface tension's velocity change [m/s]
    const std::vector<internal::PosedCollider>& posed = mPosedColliders;
    std::vector<Bore> bores;
    for (const Emitter& e : mEmitters)
        if (mTime >= e.start && mTime < e.stop)
            bores.push_back({e.center, e.direction, e.speed * e.direction, e.radius});

    // Integrator::Projection: record at each node the boundary conditions applied, as the normals the pressure must
    // not change the velocity along (pressure.cpp). The explicit path does none of this.
    const bool record = mSettings.integrator == Integrator::Projection;
    // BoundaryPosition::Surface: a node strictly inside one solid (and no other) is a ghost whose velocity follows
    // from the sauce outside (ghostCoupling, extrapolateGhosts), so that the condition holds at the surface; every
    // other node in or on a solid takes its condition, as with BoundaryPosition::Nodes.
    const bool ghosts = mSettings.boundaryPosition == BoundaryPosition::Surface;
    // A node inside a collider, or on its surface to round-off, takes its condition, as a node on a domain wall
    // does. Without the surface's own nodes a sticky plane laid through a plane of nodes (a floor at z = 0.02 m
    // with 1 mm cells) would touch no node the sauce reaches, since a particle's stencil ends 1 + l cells from it:
    // a film on it slid freely with "explicit" and sank into it with "projection".
    const double onSurface = 1e-6 * dx; // [m]

    // the conditions at a node: colliders first, then the walls (the order they apply in); the last nozzle bore
    // that holds it (or null), whose velocity it takes
    auto conditionsAt = [&](const Vec3& xi, const int idx[3], Condition* conds, int& numColliders, int& numConds,
                            const Bore*& bore) {
        numConds = 0;
        for (const internal::PosedCollider& pc : posed) {
            if (!pc.mayHold(xi, dx)) continue;
            const Vec3 local = pc.toLocal(xi);
            const double phi = pc.collider->sdf->phi(local);
            if (phi >= onSurface) continue;
            const Vec3 normal = pc.worldGradient(local);
            // the collider's velocity at the node (Nodes) or at the surface point (Surface)
            const Vec3 at = ghosts ? Vec3(xi - phi * normal) : xi;
            if (numConds < 13) // more colliders overlapping at one node are not kept
                conds[numConds++] = {normal, pc.velocityAt(at), phi, pc.collider->type, pc.collider->friction};
        }
        numColliders = numConds;
        for (int a = 0; a < 3; ++a) { // the domain's walls: nodes on or beyond them
            if (mPeriodic[a]) continue;
            const int side = idx[a] <= 0 ? 0 : idx[a] >= mNumCells[a] ? 1 : -1; // the low wall, the high one
            if (side < 0) continue;
            const Wall& w = mDomain.walls[2 * a + side];
            conds[numConds++] = {wallNormal(a, side), w.velocity, (side ? mNumCells[a] - idx[a] : idx[a]) * dx, w.type,
                                 w.friction};
        }
        bore = nullptr;
        for (const Bore& b : bores) {
            const Vec3 d = xi - b.center;
            const double along = d.dot(b.direction);
            if (along > 0 || along < -1.5 * dx) continue;
            if ((d - along * b.direction).norm() <= b.radius) bore = &b;
        }
    };

    if (ghosts) { // the ghost nodes, then their coupling to the sauce outside
        internal::fitGrid(mNodeGhost, mNodeMass.size());
        std::fill(mNodeGhost.begin(), mNodeGhost.end(), std::uint8_t(0));
        mGhosts.clear();
        saucepan::internal::FirstError errors; // an allocation, a collider's signed distance (parallel.h)
#pragma omp parallel
        {
            std::vector<Ghost> found; // this thread's
#pragma omp for schedule(dynamic, 4)
            for (long long t = 0; t < static_cast<long long>(mActiveBlocks.size()); ++t)
                errors.guard([&] {
                    forBlockNodes(static_cast<std::size_t>(t), [&](int gi, int gj, int gk, std::size_t n) {
                    if (!(mNodeMass[n] > 0)) return;
                    const int idx[3] = {gi - mNodeOffset[0], gj - mNodeOffset[1], gk - mNodeOffset[2]};
                    const Vec3 xi = mDomain.lo + dx * Vec3(idx[0], idx[1], idx[2]);
                    Condition conds[16];
                    int numColliders = 0, numConds = 0;
                    const Bore* bore = nullptr;
                    conditionsAt(xi, idx, conds, numColliders, numConds, bore);
                    if (numConds == 1 && !bore && conds[0].phi < -onSurface && conds[0].friction == 0) {
                        Ghost g{};
                        g.node = n;
                        g.idx[0] = idx[0], g.idx[1] = idx[1], g.idx[2] = idx[2];
                        g.condition = conds[0];
                        found.push_back(g);
                        mNodeGhost[n] = 1;
                    }
                }); });
#pragma omp critical(saucepan_ghosts)
            errors.guard([&] { mGhosts.insert(mGhosts.end(), found.begin(), found.end()); });
        }
        errors.rethrow();
        // in node order, so every sum below runs in the same order for any thread count
        std::sort(mGhosts.begin(), mGhosts.end(), [](const Ghost& a, const Ghost& b) { return a.node < b.node; });
        ghostCoupling(dt);
    }

    if (tension) mSlotSolid.assign(mActiveBlocks.size(), std::uint8_t(0));
    saucepan::internal::FirstError errors; // a collider's signed distance may throw (parallel.h)
#pragma omp parallel for schedule(dynamic, 4)
    for (long long t = 0; t < static_cast<long long>(mActiveBlocks.size()); ++t)
        errors.guard([&] { forBlockNodes(static_cast<std::size_t>(t), [&](int gi, int gj, int gk, std::size_t n) {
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
            const bool ghost = ghosts && mNodeGhost[n];
            if (ghosts && !ghost) { // the ghosts' share of the node's mass and momentum (ghostCoupling)
                const auto it = mGhostShares.find(n);
                if (it != mGhostShares.end()) {
                    v = it->second.velocity; // solveGhostCoupled
                }
            }
            if (tension) v += mTensionDv[n]; // before the conditions (and the pressure solve, which balances it)
            if (ghost) {
                fixed = true; // the pressure leaves it to extrapolateGhosts
                if (tension) mSlotSolid[t] = 1;
            } else {
                Condition conds[16];
                int numColliders = 0, numConds = 0;
                const Bore* bore = nullptr;
                conditionsAt(xi, idx, conds, numColliders, numConds, bore);
                if (tension && (numConds > 0 || bore)) mSlotSolid[t] = 1; // this block's thread alone writes it
                for (int c = 0; c < numColliders; ++c) {
                    note(v, conds[c].normal, conds[c].vWall, conds[c].type, conds[c].friction);
                    applyBoundary(v, conds[c].normal, conds[c].vWall, conds[c].type, conds[c].friction);
                }
                if (bore) { // the nozzle drives the material in its bore
                    v = bore->velocity;
                    fixed = true;
                }
                for (int c = numColliders; c < numConds; ++c) {
                    note(v, conds[c].normal, conds[c].vWall, conds[c].type, conds[c].friction);
                    applyBoundary(v, conds[c].normal, conds[c].vWall, conds[c].type, conds[c].friction);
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
                if (fixed) c.kind = NodeConstraint::Kind::Fixed;
                else if (rank == 1)
                    c = {basis[0], firstWall, NodeConstraint::Kind::Plane, static_cast<float>(firstFriction)};
                else if (rank == 2)
                    c = {basis[0].cross(basis[1]).normalized(), Vec3::Zero(), NodeConstraint::Kind::Line, 0.0f};
                mNodeConstraint[n] = c;
            }
            if (mixing) { // eq. (43), Nagasawa 2019: the nodal dynamic mixing ratios
                const double inv = mNodeVolume[n] > 0 ? 1.0 / mNodeVolume[n] : 0.0;
                float* nodeAlpha = &mNodeMixture[n * K];
                for (std::size_t c = 0; c < K; ++c) nodeAlpha[c] = static_cast<float>(nodeAlpha[c] * inv);
            }
        }); });
    errors.rethrow();
    if (tension) tensionBodies();
    if (ghosts) extrapolateGhosts();
}

void Simulation::tensionBodies()
{
    // Momentum. The surface tension on a body of sauce that touches no solid has no net force: the integral of
    // gamma kappa n over a closed surface vanishes (kappa n is the surface Laplacian of the position, whose
    // integral over a closed surface is 0). The discrete force's does not: the curvature's errors, a few per cent
    // from node to node, leave a net force of about 0.4% of gamma times the perimeter, and a drop at rest with no
    // gravity then runs off at a constant acceleration (measured: a 4 mm drop in 1 mm cells at 20 mm/s^2 with
    // "csf", 50 with "balanced", into the domain's walls within 1 s, where its particles piled up and it
    // imploded; docs/solver.md "Momentum"). So each free body's net impulse is taken off all its nodes as one
    // velocity change, F / M: a change of frame, which leaves the body's deformation as the force made it.
    // Bodies: the active slots that hold mass, joined across their 27 neighbours (a body is a set of blocks of 4^3
    // nodes: two drops within a block of each other are one); a body is free if no node of it took a boundary
    // condition (a collider, a wall, a nozzle's bore, a ghost), since a solid takes a net force (the contact
    // line's pull, the pressure on it) that the sauce's own surface does not balance. Serial, in slot order: the
    // same for any thread count.
    const std::size_t slots = mActiveBlocks.size();
    std::vector<std::uint32_t>& parent = mTensionBody; // kNoBlock: a slot with no node of mass
    parent.assign(slots, kNoBlock);
#pragma omp parallel for schedule(static)
    for (long long t = 0; t < static_cast<long long>(slots); ++t) {
        const double* m = &mNodeMass[64 * static_cast<std::size_t>(t)];
        if (std::any_of(m, m + 64, [](double mi) { return mi > 0; })) parent[t] = static_cast<std::uint32_t>(t);
    }
    auto find = [&](std::uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    for (std::size_t s = 0; s < slots; ++s) {
        if (parent[s] == kNoBlock) continue;
        for (int e = 0; e < 27; ++e) {
            const std::uint32_t t = mSlotNeighbours[27 * s + e];
            if (t == kNoBlock || parent[t] == kNoBlock) continue;
            const std::uint32_t a = find(static_cast<std::uint32_t>(s)), b = find(t);
            if (a != b) parent[std::max(a, b)] = std::min(a, b); // the lowest slot is the root
        }
    }
    mTensionBodyFree.assign(slots, std::uint8_t(1));
    for (std::size_t s = 0; s < slots; ++s)
        if (parent[s] != kNoBlock) {
            parent[s] = find(static_cast<std::uint32_t>(s));
            if (mSlotSolid[s]) mTensionBodyFree[parent[s]] = 0;
        }
    mTensionAnyFree = false;
    for (std::size_t s = 0; s < slots; ++s)
        if (parent[s] == s && mTensionBodyFree[s]) mTensionAnyFree = true;
    // "balanced" applies its force in project(), which takes its net off there; nothing to do without a free body
    if (mSettings.tensionForce == TensionForce::Balanced || !mTensionAnyFree) return;
    removeNetImpulse(mTensionDv, true); // the impulse m_i dv_i [N s]
}

void Simulation::removeNetImpulse(const std::vector<Vec3>& perNode, bool velocityChange)
{
    // per body (tensionBodies): the sums of the impulse and of the mass over its nodes, in node order, then v -= F/M
    const std::size_t slots = mActiveBlocks.size();
    std::vector<Vec3> F(slots, Vec3::Zero()); // per body's root [N s]
    std::vector<double> M(slots, 0.0);        // [kg]
    for (std::size_t s = 0; s < slots; ++s) {
        const std::uint32_t body = mTensionBody[s];
        if (body == kNoBlock || !mTensionBodyFree[body]) continue;
        for (std::size_t n = 64 * s; n < 64 * s + 64; ++n)
            if (mNodeMass[n] > 0) {
                F[body] += velocityChange ? Vec3(mNodeMass[n] * perNode[n]) : perNode[n];
                M[body] += mNodeMass[n];
            }
    }
#pragma omp parallel for schedule(static)
    for (long long t = 0; t < static_cast<long long>(slots); ++t) {
        const std::uint32_t body = mTensionBody[t];
        if (body == kNoBlock || !mTensionBodyFree[body] || !(M[body] > 0)) continue;
        const Vec3 dv = F[body] / M[body]; // [m/s]
        for (std::size_t n = 64 * static_cast<std::size_t>(t); n < 64 * static_cast<std::size_t>(t) + 64; ++n)
            if (mNodeMass[n] > 0) mNodeVelocity[n] -= dv;
    }
}

std::size_t Simulation::nodeAt(const int l[3]) const
{
    int g[3];
    for (int a = 0; a < 3; ++a) {
        if (mPeriodic[a]) g[a] = ((l[a] % mNumCells[a]) + mNumCells[a]) % mNumCells[a];
        else {
            g[a] = l[a] + mNodeOffset[a];
            if (g[a] < 0 || g[a] >= mNumNodes[a]) return kNoNode;
        }
    }
    const std::uint32_t key =
        static_cast<std::uint32_t>(((g[2] >> 2) * mNumBlocks[1] + (g[1] >> 2)) * mNumBlocks[0] + (g[0] >> 2));
    const auto it = std::lower_bound(mActiveBlocks.begin(), mActiveBlocks.end(), key);
    if (it == mActiveBlocks.end() || *it != key) return kNoNode;
    return 64 * static_cast<std::size_t>(it - mActiveBlocks.begin()) +
           static_cast<std::size_t>(((g[2] & 3) << 4) | ((g[1] & 3) << 2) | (g[0] & 3));
}

void Simulation::ghostCoupling(double dt)
{
    // A ghost node's velocity is an affine function of the nodes around its sample point outside the solid,
    //     v_g = a_g + sum_j C_gj v_j,    C_gj = w_gj (T - r_n N) (slip) or -w_gj (r T + r_n N) (sticky),
    // with w_gj the trilinear weights of the sample (renormalised over the nodes outside every solid that hold
    // mass), N = n n^T, T = I - N, r = depth / reach, r_n = r (explicit) or 0 (projection: the normal part is the
    // wall's, the pressure's business) and a_g the wall's share: the linear profile from the sample through the
    // condition at the surface (extrapolateGhosts). The
    // ghost's basis function is thereby folded into its neighbours' (the extended B-splines of Höllig, Reif and
    // Wipper 2001, in MPM Yamaguchi, Moriguchi and Terada 2021), so the grid's momentum balance must be taken on
    // that basis: each node j gets C_gj^T of the ghost's momentum and gravity less m_g a_g, and the sample nodes
    // are solved together with the basis' mass, M + sum_g m_g C_g^T C_g (solveGhostCoupled; the row sum of
    // C^T m_g C, GhostShare::mass, is its lumping and preconditioner). Discarding them instead, as for a node fixed by a condition, leaves the wall's
    // traction out of the sauce's balance: a film slides (measured: 3.4 times Nusselt's top speed half a cell off).
    // Serial, in node order: the same sums for any thread count.
    const double dx = mDomain.dx;
    mGhostShares.clear();
    for (Ghost& g : mGhosts) {
        const Condition& c = g.condition;
        // the sample's trilinear cell lies outside a plane when it is sum_a |n_a| cells or more off it
        const double spread = c.normal.cwiseAbs().sum(); // 1 (axis-aligned) to sqrt(3) [-]
        const double depth = -c.phi, reach = std::max(depth, kGhostSample * spread * dx); // [m]
        const Vec3 xi = mDomain.lo + dx * Vec3(g.idx[0], g.idx[1], g.idx[2]);
        const Vec3 r = (xi + (depth + reach) * c.normal - mDomain.lo) / dx; // the sample, in cells
        int base[3];
        double f[3];
        for (int a = 0; a < 3; ++a) {
            base[a] = static_cast<int>(std::floor(r[a]));
            f[a] = r[a] - base[a];
        }
        g.count = 0;
        double wsum = 0;
        for (int k = 0; k < 8; ++k) {
            const int l[3] = {base[0] + (k & 1), base[1] + (k >> 1 & 1), base[2] + (k >> 2 & 1)};
            const std::size_t j = nodeAt(l);
            if (j == kNoNode || mNodeGhost[j] || !(mNodeMass[j] > 0)) continue;
            const double w = ((k & 1) ? f[0] : 1 - f[0]) * ((k >> 1 & 1) ? f[1] : 1 - f[1]) *
                             ((k >> 2 & 1) ? f[2] : 1 - f[2]);
            if (w <= 0) continue;
            g.nodes[g.count] = j;
            g.w[g.count++] = w;
            wsum += w;
        }
        g.ratio = depth / reach;
        const Mat3 N = c.normal * c.normal.transpose(), T = Mat3::Identity() - N;
        // the predicted sample velocity decides whether a separate ghost holds (moving in) or is free
        Vec3 vs = Vec3::Zero();
        for (int q = 0; q < g.count; ++q)
            vs += g.w[q] * (mNodeVelocity[g.nodes[q]] / mNodeMass[g.nodes[q]] + dt * mDomain.gravity);
        if (wsum < 0.5) { // too little sauce to extrapolate from: the condition at the node, as with Nodes
            g.mode = Ghost::AtNode;
            continue;
        }
        for (int q = 0; q < g.count; ++q) g.w[q] /= wsum;
        vs /= wsum;
        if (c.type == Boundary::Sticky) g.mode = Ghost::Sticky;
        else if (c.type == Boundary::Slip || (vs - c.vWall).dot(c.normal) < 0) g.mode = Ghost::Slip;
        else {
            g.mode = Ghost::Free;
            continue;
        }
        // the normal part: reflected (explicit), or the wall's (projection: its pressure holds the sauce's
        // normal velocity, and a reflected ghost held fixed in the solve pumped the sauce off the wall)
        const double rn = mSettings.integrator == Integrator::Projection ? 0.0 : g.ratio;
        g.normalRatio = rn;
        const Mat3 C = g.mode == Ghost::Sticky ? Mat3(-g.ratio * T - rn * N) : Mat3(T - rn * N);
        g.a = g.mode == Ghost::Sticky ? Vec3((1.0 + g.ratio) * (T * c.vWall) + (1.0 + rn) * (N * c.vWall))
                                      : Vec3((1.0 + rn) * (N * c.vWall));
        const double mg = mNodeMass[g.node];
        g.C = C;
        g.mass = mg;
        const Vec3 own = mNodeVelocity[g.node] + dt * mg * mDomain.gravity - mg * g.a; // [kg m/s]
        const Mat3 rowMass = mg * C.transpose() * C; // sum_k C_gk = C (the weights sum to 1)
        for (int q = 0; q < g.count; ++q) {
            GhostShare& sh = mGhostShares[g.nodes[q]];
            sh.mass += g.w[q] * rowMass;
            sh.momentum += g.w[q] * (C.transpose() * own);
        }
    }
    mGhostShareNodes.clear();
    for (const auto& kv : mGhostShares) mGhostShareNodes.push_back(kv.first);
    std::sort(mGhostShareNodes.begin(), mGhostShareNodes.end());
    for (Ghost& g : mGhosts) {
        if (g.mode != Ghost::Sticky && g.mode != Ghost::Slip) continue;
        for (int q = 0; q < g.count; ++q)
            g.slots[q] = static_cast<int>(std::lower_bound(mGhostShareNodes.begin(), mGhostShareNodes.end(),
                                                           g.nodes[q]) - mGhostShareNodes.begin());
    }
    solveGhostCoupled(dt);
}

void Simulation::solveGhostCoupled(double dt)
{
    // (M + sum_g m_g C_g^T C_g) v = b over the nodes of the ghosts' samples, with M their own (lumped) mass,
    // C_g = (w_g1 C, ..., w_g8 C) the ghost's row of the extension and b = p + dt M g + sum_g C_g^T (p_g + dt m_g g
    // - m_g a_g) (ghostCoupling). Its row-sum lumping L = M + diag(sum_g m_g w_gj C^T C), which the solve took
    // alone before, is what preconditions it: L - A is positive semidefinite (diag(w) - w w^T is, for weights
    // that sum to 1), so L^-1 A has its spectrum in (0, 1]. Serial, in node order: the same for any thread count.
    const std::size_t n = mGhostShareNodes.size();
    if (n == 0) return;
    std::vector<Vec3> b(n), x(n), r(n), z(n), p(n), Ap(n);
    std::vector<Eigen::LDLT<Mat3>> pre(n);
    std::vector<double> own(n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t node = mGhostShareNodes[i];
        const GhostShare& sh = mGhostShares[node];
        own[i] = mNodeMass[node];
        b[i] = mNodeVelocity[node] + dt * own[i] * mDomain.gravity + sh.momentum;
        pre[i].compute(own[i] * Mat3::Identity() + sh.mass);
    }
    auto apply = [&](const std::vector<Vec3>& in, std::vector<Vec3>& out) {
        for (std::size_t i = 0; i < n; ++i) out[i] = own[i] * in[i];
        for (const Ghost& g : mGhosts) {
            if (g.mode != Ghost::Sticky && g.mode != Ghost::Slip) continue;
            Vec3 s = Vec3::Zero();
            for (int q = 0; q < g.count; ++q) s += g.w[q] * in[g.slots[q]];
            const Vec3 f = g.mass * (g.C.transpose() * (g.C * s));
            for (int q = 0; q < g.count; ++q) out[g.slots[q]] += g.w[q] * f;
        }
    };
    auto dot = [&](const std::vector<Vec3>& u, const std::vector<Vec3>& v) {
        double sum = 0;
        for (std::size_t i = 0; i < n; ++i) sum += u[i].dot(v[i]);
        return sum;
    };
    for (std::size_t i = 0; i < n; ++i) x[i] = pre[i].solve(b[i]); // the lumped solution
    apply(x, Ap);
    for (std::size_t i = 0; i < n; ++i) r[i] = b[i] - Ap[i];
    const double bnorm = std::sqrt(dot(b, b));
    for (std::size_t i = 0; i < n; ++i) z[i] = pre[i].solve(r[i]);
    p = z;
    double rz = dot(r, z);
    for (int it = 0; it < kGhostCoupledIterations && std::sqrt(dot(r, r)) > kGhostCoupledTolerance * bnorm; ++it) {
        apply(p, Ap);
        const double pAp = dot(p, Ap);
        if (!(pAp > 0)) break;
        const double alpha = rz / pAp;
        for (std::size_t i = 0; i < n; ++i) x[i] += alpha * p[i], r[i] -= alpha * Ap[i];
        for (std::size_t i = 0; i < n; ++i) z[i] = pre[i].solve(r[i]);
        const double rzNew = dot(r, z);
        const double beta = rzNew / rz;
        rz = rzNew;
        for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    for (std::size_t i = 0; i < n; ++i) mGhostShares[mGhostShareNodes[i]].velocity = x[i];
}

void Simulation::extrapolateGhosts()
{
    // v_g = a_g + sum_j C_gj v_j (ghostCoupling) from the nodes' velocities now; a ghost with too little sauce at
    // its sample takes the condition at the node (BoundaryPosition::Nodes), a separate one whose sauce leaves the
    // wall keeps its own velocity.
    for (const Ghost& g : mGhosts) {
        const Condition& c = g.condition;
        Vec3& v = mNodeVelocity[g.node];
        if (g.mode == Ghost::AtNode) {
            applyBoundary(v, c.normal, c.vWall, c.type, c.friction);
            continue;
        }
        if (g.mode == Ghost::Free) continue;
        Vec3 vs = Vec3::Zero();
        for (int q = 0; q < g.count; ++q) vs += g.w[q] * mNodeVelocity[g.nodes[q]];
        const Vec3 rel = vs - c.vWall;
        const double vn = rel.dot(c.normal);
        const Vec3 tangential = rel - vn * c.normal;
        if (g.mode == Ghost::Sticky) v = c.vWall - g.ratio * tangential - g.normalRatio * vn * c.normal;
        else v = c.vWall + tangential - g.normalRatio * vn * c.normal;
    }
}

} // namespace mpm
} // namespace saucepan
