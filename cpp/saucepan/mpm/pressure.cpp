/// @file pressure.cpp
/// @brief Integrator::Projection: the volumetric part of the stress (the kappa term of eq. 40, Nagasawa 2019)
///        integrated by backward Euler on the grid, as a pressure solve after the grid update (docs/solver.md,
///        "The projection integrator").
///
/// Pressure lives at the centres of the cells that hold particles (p = 0 [Pa] in every other cell: the free surface);
/// velocity at the nodes. The divergence of cell c is that of the trilinear interpolant averaged over the cell,
/// (D v)_c = sum_j g_cj . v_j with g_cj = (s_x, s_y, s_z) / (4 dx) for the corner j at the signs s = +-1; the
/// pressure force on node j is its transpose, f_j = sum_c W_c p_c g_cj, with W_c = sum_{p in c} J_p V0_p [m^3].
/// Backward Euler of p = kappa (1 - J) with J^{n+1} = J^n (1 + dt div v^{n+1}) gives, per cell,
///     dt (D v^{n+1})_c + p_c / kappa_c = 1 - Jbar_c,   v^{n+1} = v* + dt M^-1 P D^T W p,
/// where P_j is the projector onto the directions the node's boundary conditions leave free (gridUpdate records
/// them), M the node masses, Jbar_c and kappa_c volume averages over the cell's particles. Multiplied by W/dt it is
/// symmetric positive definite,
///     [dt W D P M^-1 D^T W + W K^-1 / dt] p = W (1 - Jbar) / dt - W D v*,
/// and preconditioned CG solves it: by default with the incomplete Cholesky factor IC(0) of S assembled on its
/// 27-cell stencil (in the cells' own order), else with its diagonal (Jacobi). The 1 - Jbar term is the volume
/// correction: a cell whose particles have expanded gets a negative divergence target, so sum J_p V0_p returns to
/// its start.
///
/// Storage: the cells and their corner nodes get slots through arrays over the sparse grid's nodes (a cell by its
/// lower corner node), so the solve's memory follows the sauce as the grid's does.
///
/// Determinism: every loop writes its own entries, and the dot products sum fixed chunks of cells in parallel, then
/// the chunks' sums in order; the factorisation and its triangular solves run on one thread, in the cells' order
/// (that of the particles, deterministic), so results are the same for any thread count.
#include "solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <utility>

namespace saucepan {
namespace mpm {

using saucepan::internal::fmt;

namespace {

constexpr long long kDotChunk = 1024; // cells per partial sum of a dot product (fixed: determinism)
// Below this many cells the solve runs on the calling thread: a CG iteration is 5 parallel loops, and with a few
// hundred cells (the default scene) waking the team for each cost more than the loop (2-3 ms a substep measured
// on 2 cores beside other work, against 0.2 ms serial). The results are the same either way.
constexpr long long kParallelCells = 4096;

/// sum_i a_i b_i over @a n entries in fixed chunks, the same for any thread count; in parallel if @a par.
double dot(const std::vector<double>& a, const std::vector<double>& b, std::vector<double>& partial, bool par)
{
    const long long n = static_cast<long long>(a.size());
    const long long chunks = (n + kDotChunk - 1) / kDotChunk;
    partial.assign(static_cast<std::size_t>(chunks), 0.0);
#pragma omp parallel for schedule(static) if (par)
    for (long long c = 0; c < chunks; ++c) {
        double s = 0;
        const long long end = std::min(n, (c + 1) * kDotChunk);
        for (long long i = c * kDotChunk; i < end; ++i) s += a[i] * b[i];
        partial[c] = s;
    }
    double s = 0;
    for (double v : partial) s += v;
    return s;
}

} // namespace

void Simulation::cellCorner(std::size_t c, int k, int g[3]) const
{
    const int ci[3] = {static_cast<int>(c % mNumCells[0]), static_cast<int>((c / mNumCells[0]) % mNumCells[1]),
                       static_cast<int>(c / (static_cast<std::size_t>(mNumCells[0]) * mNumCells[1]))};
    for (int a = 0; a < 3; ++a) {
        const int l = ci[a] + (k >> a & 1); // logical node
        g[a] = mPeriodic[a] ? (l == mNumCells[a] ? 0 : l) : l + mNodeOffset[a];
    }
}

std::size_t Simulation::cellOf(const Vec3& x) const
{
    int c[3];
    for (int a = 0; a < 3; ++a) {
        int i = static_cast<int>(std::floor((x[a] - mDomain.lo[a]) / mDomain.dx));
        if (mPeriodic[a]) i = ((i % mNumCells[a]) + mNumCells[a]) % mNumCells[a];
        else i = std::clamp(i, 0, mNumCells[a] - 1);
        c[a] = i;
    }
    return (static_cast<std::size_t>(c[2]) * mNumCells[1] + c[1]) * mNumCells[0] + c[0];
}

void Simulation::assignCells()
{
    // A cell is found by the node index of its lower corner, which lies in its particles' blocks' reach (their
    // stencils hold every corner): the slot arrays are as sparse as the grid. The cells take slots in the order of
    // their first particle (deterministic).
    internal::fitGrid(mCellSlot, mNodeMass.size());
    std::fill(mCellSlot.begin(), mCellSlot.end(), -1);
    mPCells.clear();
    mCellBlock.clear();
    const std::size_t N = mPositions.size();
    mParticleCell.resize(N);
    for (std::size_t p = 0; p < N; ++p) {
        const std::size_t c = cellOf(mPositions[p]);
        int g[3];
        cellCorner(c, 0, g);
        int& slot = mCellSlot[nodeNear(mParticleBlock[p], g)];
        if (slot < 0) {
            slot = static_cast<int>(mPCells.size());
            mPCells.push_back(c);
            mCellBlock.push_back(mParticleBlock[p]);
        }
        mParticleCell[p] = slot;
    }
}

void Simulation::applyBalancedTension(double dt, const std::vector<int>& corner, const std::vector<int>& adjacent,
                                      const std::vector<double>& invMass, const Vec3* grad)
{
    // TensionForce::Balanced (docs/solver.md, "Surface tension"): the surface tension as the traction of a pressure
    // p^s = gamma kappa [Pa] (surfaceTensionImpulse's, per node) on this solve's own operator, with each cell's
    // volume the mean of its corners' volume fractions c = min(1, V_i / dx^3) (smooth in the particles'
    // positions, where the cell's W_c jumps by V0 as a particle crosses into it):
    //     v*_j -= dt M_j^-1 P_j p^s_j sum_c Wc_c g_cj,    Wc_c = dx^3 / 8 sum_{k corner of c} c_k            [m/s]
    // In the sauce's inside every Wc is dx^3 and the sum is 0; across the surface it falls to 0, so its integral
    // across the band is gamma kappa per area whatever the band's width (the Laplace jump), with no band integral
    // to divide by. A drop of one curvature is then at rest under a pressure gamma kappa Wc_c / W_c, which the
    // solve finds: the force is balanced in the solve's discretisation, as Francois et al. (2006, "A balanced-force
    // algorithm for continuous and sharp interfacial surface tension models within a volume tracking framework",
    // J. Comput. Phys. 213:141) balance theirs in a MAC grid's. Each node writes its own velocity from its cells'
    // values: the same for any thread count.
    const double cellVolume = mDomain.dx * mDomain.dx * mDomain.dx; // [m^3]
    const std::size_t nc = mPCells.size(), nn = mPNodes.size();
    // with solids that wet, c as the surface tension's wetting rule carried it into them (wetSolids)
    const bool wet = wettingSolids() && mTensionFraction.size() == mNodeMass.size();
    std::vector<double> Wc(nc); // [m^3]
    for (std::size_t s = 0; s < nc; ++s) {
        double sum = 0;
        for (int k = 0; k < 8; ++k) {
            const std::size_t n = mPNodes[corner[8 * s + k]];
            sum += wet ? mTensionFraction[n] : std::min(1.0, mNodeVolume[n] / cellVolume);
        }
        Wc[s] = cellVolume * sum / 8;
    }
    const bool free = mTensionAnyFree; // a body that touches no solid (tensionBodies): its impulses are kept
    if (free) std::fill(mTensionImpulse.begin(), mTensionImpulse.end(), Vec3(Vec3::Zero()));
#pragma omp parallel for schedule(static) if (nc >= static_cast<std::size_t>(kParallelCells))
    for (long long j = 0; j < static_cast<long long>(nn); ++j) {
        const std::size_t n = mPNodes[j];
        const double ps = mTensionPressure[n]; // [Pa]
        if (ps == 0.0) continue;
        Vec3 G = Vec3::Zero(); // sum_c Wc_c g_cj [m^2]
        for (int k = 0; k < 8; ++k) {
            const int s = adjacent[8 * j + k];
            if (s >= 0) G += Wc[s] * grad[k];
        }
        mNodeVelocity[n] += mNodeConstraint[n].freePart(Vec3(-dt * ps * invMass[j] * G));
        if (free) mTensionImpulse[n] = -dt * ps * G; // [N s]
    }
    if (free) removeNetImpulse(mTensionImpulse, false); // Momentum (tensionBodies): a free body's net impulse taken off
}

std::vector<double> Simulation::pressureAt(const double* x, std::size_t n) const
{
    std::vector<double> out(n, 0.0);
    if (mPCells.empty() || mPressure.size() != mPCells.size()) return out;
    std::vector<std::pair<std::size_t, std::size_t>> cells(mPCells.size()); // (logical cell, slot), by cell
    for (std::size_t s = 0; s < mPCells.size(); ++s) cells[s] = {mPCells[s], s};
    std::sort(cells.begin(), cells.end());
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t c = cellOf(Vec3(x[3 * i], x[3 * i + 1], x[3 * i + 2]));
        const auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(c, std::size_t(0)));
        if (it != cells.end() && it->first == c) out[i] = mPressure[it->second];
    }
    return out;
}

void Simulation::project(double dt)
{
    const auto started = std::chrono::steady_clock::now();
    const double dx = mDomain.dx;
    // --- the cells that hold particles (assignCells), with W_c, Jbar_c, kappa_c --------------------------------------
    assignCells();
    const std::vector<std::uint32_t>& cellBlock = mCellBlock;
    internal::fitGrid(mNodeSlot, mNodeMass.size());
    std::fill(mNodeSlot.begin(), mNodeSlot.end(), -1);
    mPNodes.clear();
    std::vector<double> W, V0(mPCells.size(), 0.0), JV(mPCells.size(), 0.0), kV(mPCells.size(), 0.0);
    for (std::size_t p = 0; p < mPositions.size(); ++p) { // [m^3], [m^3], [m^3], [Pa m^3], in the particles' order
        const int s = mParticleCell[p];
        V0[s] += mV0;
        JV[s] += mV0 * mJ[p];
        kV[s] += mV0 * params(p).kappa;
    }
    const std::size_t nc = mPCells.size();
    W = JV;

    // --- their corner nodes: slots, and per cell the 8 node slots (corner k: x high if k & 1, y if k & 2, z if k & 4)
    std::vector<int> corner(8 * nc);
    for (std::size_t s = 0; s < nc; ++s) {
        for (int k = 0; k < 8; ++k) {
            int g[3];
            cellCorner(mPCells[s], k, g);
            const std::size_t n = nodeNear(cellBlock[s], g);
            int j = mNodeSlot[n];
            if (j < 0) {
                j = mNodeSlot[n] = static_cast<int>(mPNodes.size());
                mPNodes.push_back(n);
            }
            corner[8 * s + k] = j;
        }
    }
    const std::size_t nn = mPNodes.size();
    std::vector<int> adjacent(8 * nn, -1); // per node, the pressure cell that has it as corner k (or -1)
    for (std::size_t s = 0; s < nc; ++s)
        for (int k = 0; k < 8; ++k) adjacent[8 * corner[8 * s + k] + k] = static_cast<int>(s);
    std::vector<double> invMass(nn);
    for (std::size_t j = 0; j < nn; ++j) {
        const double m = mNodeMass[mPNodes[j]];
        invMass[j] = m > 0 ? 1.0 / m : 0.0; // [1/kg]
    }
    Vec3 grad[8]; // g_cj of corner k [1/m]
    for (int k = 0; k < 8; ++k)
        for (int a = 0; a < 3; ++a) grad[k][a] = ((k >> a & 1) ? 1.0 : -1.0) / (4.0 * dx);
    if (mTension && mSettings.tensionForce == TensionForce::Balanced && mTensionPressure.size() == mNodeMass.size())
        applyBalancedTension(dt, corner, adjacent, invMass, grad);

    // --- the system: S p = b ---------------------------------------------------------------------------------------
    std::vector<double> compliance(nc), diag(nc), b(nc); // W/(kappa dt) [m^3/(Pa s)], S_cc, b [m^3/s]
    const long long lc = static_cast<long long>(nc), ln = static_cast<long long>(nn);
    const bool par = lc >= kParallelCells;
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
    for (long long s = 0; s < lc; ++s) {
        const double kappa = kV[s] / V0[s];
        compliance[s] = kappa > 0 ? W[s] / (kappa * dt) : 0.0;
        double d = 0, div = 0;
        for (int k = 0; k < 8; ++k) {
            const int j = corner[8 * s + k];
            const NodeConstraint& nc_ = mNodeConstraint[mPNodes[j]];
            d += invMass[j] * grad[k].dot(nc_.freePart(grad[k]));
            div += grad[k].dot(mNodeVelocity[mPNodes[j]]);
        }
        diag[s] = dt * W[s] * W[s] * d + compliance[s];
        b[s] = W[s] * (1.0 - JV[s] / V0[s]) / dt - W[s] * div;
    }
    std::vector<Vec3> u(nn); // dt M^-1 P D^T W x at the nodes [m/s per Pa]
    // (D^T W x)_j: the force of the cell pressures x [Pa] on node j, before its constraint [N]
    auto nodeForce = [&](long long j, const std::vector<double>& x) {
        Vec3 f = Vec3::Zero();
        for (int k = 0; k < 8; ++k) {
            const int s = adjacent[8 * j + k];
            if (s >= 0) f += (W[s] * x[s]) * grad[k];
        }
        return f;
    };
    // y = S x
    auto apply = [&](const std::vector<double>& x, std::vector<double>& y) {
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
        for (long long j = 0; j < ln; ++j) {
            const Vec3 f = nodeForce(j, x);
            const NodeConstraint& c = mNodeConstraint[mPNodes[j]];
            u[j] = (dt * invMass[j]) * c.freePart(f);
        }
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
        for (long long s = 0; s < lc; ++s) {
            double div = 0;
            for (int k = 0; k < 8; ++k) div += grad[k].dot(u[corner[8 * s + k]]);
            y[s] = W[s] * div + compliance[s] * x[s];
        }
    };

    // --- the preconditioner: z = M^-1 r -----------------------------------------------------------------------------
    // IC(0): S assembled row by row, lower triangle only, as the sum over the nodes a pair of cells shares of
    // dt W_s W_t g_sj . (P_j g_tj) / m_j, the compliance on the diagonal; then its incomplete Cholesky factor L
    // (L L^T = S on S's pattern, no fill) in the cells' own order. Jacobi: the diagonal.
    const bool ic = mSettings.pressurePreconditioner == PressurePreconditioner::IncompleteCholesky;
    constexpr int kRow = 27; // a row's lower entries: of the 27 cells around it (itself too), those before it
    std::vector<int> lcol, lcount;
    std::vector<double> lval;
    if (ic) {
        lcol.assign(kRow * nc, 0);
        lval.assign(kRow * nc, 0.0);
        lcount.assign(nc, 0);
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
        for (long long s = 0; s < lc; ++s) {
            // corner k of cell s and corner k2 of cell t share a node when t lies at the offset bit(k) - bit(k2)
            // (-1, 0 or 1 per axis) from s: one of 27 entries, summed over the shared nodes in a fixed order
            int nb[27];
            double val[27];
            std::fill(nb, nb + 27, -1);
            std::fill(val, val + 27, 0.0);
            for (int k = 0; k < 8; ++k) {
                const int j = corner[8 * s + k];
                const NodeConstraint& c = mNodeConstraint[mPNodes[j]];
                const Vec3 pg = (dt * W[s] * invMass[j]) * c.freePart(grad[k]);
                for (int k2 = 0; k2 < 8; ++k2) {
                    const int t = adjacent[8 * j + k2];
                    if (t < 0 || t > s) continue;
                    const int o = ((k & 1) - (k2 & 1) + 1) + 3 * ((k >> 1 & 1) - (k2 >> 1 & 1) + 1) +
                                  9 * ((k >> 2 & 1) - (k2 >> 2 & 1) + 1);
                    nb[o] = t;
                    val[o] += W[t] * grad[k2].dot(pg);
                }
            }
            val[13] += compliance[s]; // offset (0, 0, 0): the cell itself
            nb[13] = static_cast<int>(s);
            // the row's entries by column (insertion sort of at most 27), merging columns that repeat (a periodic
            // axis of one or two cells wraps two offsets onto one cell)
            int* cs = &lcol[kRow * s];
            double* vs = &lval[kRow * s];
            int m = 0;
            for (int o = 0; o < 27; ++o) {
                if (nb[o] < 0) continue;
                int i = m;
                while (i > 0 && cs[i - 1] > nb[o]) {
                    cs[i] = cs[i - 1];
                    vs[i] = vs[i - 1];
                    --i;
                }
                if (i > 0 && cs[i - 1] == nb[o]) { // repeated: add to it, close the gap
                    vs[i - 1] += val[o];
                    for (; i < m; ++i) cs[i] = cs[i + 1], vs[i] = vs[i + 1];
                    continue;
                }
                cs[i] = nb[o];
                vs[i] = val[o];
                ++m;
            }
            lcount[s] = m; // the diagonal is the last entry
        }
        // IC(0), row by row: L_sk = (S_sk - sum_{m<k} L_sm L_km) / L_kk over the pattern, then
        // L_ss = sqrt(S_ss - sum_k L_sk^2); a pivot that falls to 1e-6 of S_ss (S is not an M-matrix: the
        // factorisation may break down) keeps S_ss itself, which leaves M symmetric positive definite.
        for (std::size_t s = 0; s < nc; ++s) {
            int* cs = &lcol[kRow * s];
            double* vs = &lval[kRow * s];
            const int ns = lcount[s];
            double d = vs[ns - 1];
            const double dA = d;
            for (int a = 0; a < ns - 1; ++a) {
                const int k = cs[a];
                const int* ck = &lcol[kRow * k];
                const double* vk = &lval[kRow * k];
                const int nk = lcount[k];
                double sum = vs[a];
                for (int i = 0, i2 = 0; i < a && i2 < nk - 1;) { // merge rows s and k below column k
                    if (cs[i] == ck[i2]) sum -= vs[i++] * vk[i2++];
                    else if (cs[i] < ck[i2]) ++i;
                    else ++i2;
                }
                vs[a] = sum / vk[nk - 1];
                d -= vs[a] * vs[a];
            }
            vs[ns - 1] = std::sqrt(d > 1e-6 * dA ? d : dA);
        }
    }
    std::vector<double> y(ic ? nc : 0);
    auto precondition = [&](const std::vector<double>& r, std::vector<double>& z) {
        if (!ic) {
            for (std::size_t s = 0; s < nc; ++s) z[s] = diag[s] > 0 ? r[s] / diag[s] : 0.0;
            return;
        }
        for (std::size_t s = 0; s < nc; ++s) { // L y = r
            const int* cs = &lcol[kRow * s];
            const double* vs = &lval[kRow * s];
            const int ns = lcount[s];
            double sum = r[s];
            for (int a = 0; a < ns - 1; ++a) sum -= vs[a] * y[cs[a]];
            y[s] = sum / vs[ns - 1];
        }
        for (std::size_t s = nc; s-- > 0;) { // L^T z = y, by columns of L^T (the rows of L)
            const int* cs = &lcol[kRow * s];
            const double* vs = &lval[kRow * s];
            const int ns = lcount[s];
            const double zs = y[s] / vs[ns - 1];
            z[s] = zs;
            for (int a = 0; a < ns - 1; ++a) y[cs[a]] -= vs[a] * zs;
        }
    };

    // --- preconditioned CG from p = 0 (no warm start: a resumed bake solves the same systems) ----------------------
    std::vector<double>& x = mPressure;
    x.assign(nc, 0.0);
    std::vector<double> r = b, z(nc), q(nc), Aq(nc), partial;
    precondition(r, z);
    q = z;
    double rz = dot(r, z, partial, par);
    const double bNorm = std::sqrt(dot(b, b, partial, par));
    const long long chunks = (lc + kDotChunk - 1) / kDotChunk;
    std::vector<double> partialRz(static_cast<std::size_t>(chunks)), partialRr(static_cast<std::size_t>(chunks));
    const double tol = mSettings.pressureTolerance * bNorm;
    double rNorm = bNorm;
    int it = 0;
    while (rNorm > tol && bNorm > 0) {
        if (it >= mSettings.pressureMaxIterations) {
            std::ostringstream os;
            os << "the pressure solve did not converge at t = " << fmt(mTime) << " s: relative residual "
               << fmt(rNorm / bNorm) << " after " << it << " iterations on " << nc
               << " cells, solver.pressure_tolerance is " << fmt(mSettings.pressureTolerance)
               << "; raise solver.pressure_max_iterations (now " << mSettings.pressureMaxIterations
               << ") or solver.pressure_tolerance, or use solver.integrator \"explicit\"";
            throw PressureSolveError(os.str());
        }
        apply(q, Aq);
        const double qAq = dot(q, Aq, partial, par);
        if (!(qAq > 0)) break; // q = 0: converged to round-off
        const double alpha = rz / qAq;
        // x += alpha q, r -= alpha A q, and the chunks' r.r, in one pass (Jacobi: z = r / diag and r.z too)
#pragma omp parallel for schedule(static) if (par)
        for (long long c = 0; c < chunks; ++c) {
            double rzc = 0, rrc = 0;
            const long long end = std::min(lc, (c + 1) * kDotChunk);
            for (long long s = c * kDotChunk; s < end; ++s) {
                x[s] += alpha * q[s];
                r[s] -= alpha * Aq[s];
                if (!ic) {
                    z[s] = diag[s] > 0 ? r[s] / diag[s] : 0.0;
                    rzc += r[s] * z[s];
                }
                rrc += r[s] * r[s];
            }
            partialRz[c] = rzc;
            partialRr[c] = rrc;
        }
        double rzNew = 0, rr = 0;
        for (long long c = 0; c < chunks; ++c) rzNew += partialRz[c], rr += partialRr[c];
        if (ic) {
            precondition(r, z);
            rzNew = dot(r, z, partial, par);
        }
        rNorm = std::sqrt(rr);
        const double beta = rzNew / rz;
        rz = rzNew;
#pragma omp parallel for schedule(static) if (par)
        for (long long s = 0; s < lc; ++s) q[s] = z[s] + beta * q[s];
        ++it;
    }
    mPressureIterations = it;
    mPressureIterationsTotal += it;
    if (!std::isfinite(rNorm)) throw InstabilityError("the pressure solve produced a non-finite pressure at t = " +
                                                      fmt(mTime) + " s; try a smaller time step (solver.cfl)");

    // --- the correction: v_j += dt M^-1 P D^T W p ---------------------------------------------------------------
    // At a slip node with Coulomb friction the wall also takes the pressure's push into it, the normal part P
    // removes: the tangential speed relative to the wall drops by friction times that normal speed, as
    // applyBoundary does for the grid update's (the weight of the sauce above reaches the wall through the
    // pressure, not through the particles' force as with "explicit").
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
    for (long long j = 0; j < ln; ++j) {
        const Vec3 f = nodeForce(j, x);
        const NodeConstraint& c = mNodeConstraint[mPNodes[j]];
        Vec3& v = mNodeVelocity[mPNodes[j]];
        v += (dt * invMass[j]) * c.freePart(f);
        if (c.kind == NodeConstraint::Kind::Plane && c.friction > 0) {
            const double pushed = -(dt * invMass[j]) * f.dot(c.dir); // [m/s] into the wall, removed by P
            if (pushed > 0) {
                const Vec3 rel = v - c.wallVelocity;
                const Vec3 tangential = rel - rel.dot(c.dir) * c.dir;
                v += internal::coulomb(tangential, c.friction * pushed) - tangential;
            }
        }
    }
    // the cells' divergence after the correction [1/s]: the particles' J follows it (updateParticle), not the trace
    // of their own grad v_p, whose cell-wise zero-mean (hourglass) part the pressure does not see
    mCellDivergence.resize(nc);
#pragma omp parallel for schedule(dynamic, kChunk) if (par)
    for (long long s = 0; s < lc; ++s) {
        double div = 0;
        for (int k = 0; k < 8; ++k) div += grad[k].dot(mNodeVelocity[mPNodes[corner[8 * s + k]]]);
        mCellDivergence[s] = div;
    }
    // BoundaryPosition::Surface: the ghost nodes, held fixed in the solve, follow the corrected sauce (grid.cpp)
    if (mSettings.boundaryPosition == BoundaryPosition::Surface) extrapolateGhosts();
    mPressureSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
}

} // namespace mpm
} // namespace saucepan
