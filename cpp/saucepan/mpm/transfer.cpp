/// @file transfer.cpp
/// @brief Particle-grid transfers: uGIMP stencils (kernel.h), the sort into 4-cell blocks and the particle reorder,
///        P2G (mass, APIC momentum, stress force, eq. 43 sums) and G2P (v_p, B_p, grad v_p, eq. 44). Both transfers
///        visit a particle's nodes through Stencil::forEachNode.
///
/// P2G runs in 8 colours of blocks: blocks of one colour are two blocks apart, and a particle of block b writes only
/// nodes of b and its +1 neighbours, so no two threads write the same node and no atomics are needed. Within a block
/// particles are visited in a fixed order, so the sums, and the results, are the same for any thread count.
#include "solver.h"

#include <algorithm>
#include <cmath>

namespace saucepan {
namespace mpm {

void Simulation::stencilOf(std::size_t p, Stencil& s) const
{
    const double l = mSettings.particleHalfWidth;
    const double dx = mDomain.dx;
    const std::size_t stride[3] = {1, static_cast<std::size_t>(mNodes[0]),
                                   static_cast<std::size_t>(mNodes[0]) * mNodes[1]};
    for (int a = 0; a < 3; ++a) {
        const double xr = (mX[p][a] - mDomain.lo[a]) / dx;
        const AxisWeights aw = axisWeights(xr, l, dx);
        s.D[a] = aw.d;
        // storage index of the first node; periodic axes wrap (no integer division on the hot path)
        int g = mPeriodic[a] ? (aw.base < 0 ? aw.base + mCells[a] : aw.base) : aw.base + mOffset[a];
        for (int k = 0; k < 3; ++k, ++g) {
            if (mPeriodic[a] && g >= mCells[a]) g -= mCells[a];
            s.w[a][k] = aw.w[k];
            s.dw[a][k] = aw.dw[k];
            s.d[a][k] = dx * (aw.base + k - xr);
            s.idx[a][k] = static_cast<std::size_t>(g) * stride[a];
        }
    }
}

void Simulation::sortIntoBlocks(bool reorder)
{
    const std::size_t n = mX.size();
    const std::size_t nb = static_cast<std::size_t>(mBlocks[0]) * mBlocks[1] * mBlocks[2];
    std::vector<std::uint32_t> key(n);
    const double l = mSettings.particleHalfWidth;
#pragma omp parallel for schedule(static)
    for (long long p = 0; p < static_cast<long long>(n); ++p) {
        int b[3];
        for (int a = 0; a < 3; ++a) {
            int base = static_cast<int>(std::floor((mX[p][a] - mDomain.lo[a]) / mDomain.dx + l)) - 1;
            base = mPeriodic[a] ? ((base % mCells[a]) + mCells[a]) % mCells[a] : base + mOffset[a];
            b[a] = std::clamp(base, 0, mNodes[a] - 1) / 4;
        }
        key[p] = static_cast<std::uint32_t>((b[2] * mBlocks[1] + b[1]) * mBlocks[0] + b[0]);
    }
    mBlockStart.assign(nb + 1, 0);
    for (std::size_t p = 0; p < n; ++p) ++mBlockStart[key[p] + 1];
    for (std::size_t b = 0; b < nb; ++b) mBlockStart[b + 1] += mBlockStart[b];
    mOrder.resize(n);
    std::vector<std::uint32_t> fill(mBlockStart.begin(), mBlockStart.end() - 1);
    for (std::size_t p = 0; p < n; ++p) mOrder[fill[key[p]]++] = static_cast<std::uint32_t>(p); // stable
    findActiveBlocks();
    // Keep the particle arrays in block order, so that P2G reads them (and the grid) nearly sequentially. Particles
    // move less than a cell per substep, so every 8th substep (or after emission) is enough.
    if (reorder && (mStats.substeps % 8 == 0 || mX.size() != mSortedCount)) reorderParticles();
}

void Simulation::findActiveBlocks()
{
    // A particle of block b writes nodes of b and of its +1 neighbours (its stencil spans 6 nodes from the block's
    // first), so those are the blocks to clear, fill and update.
    const int nb = mBlocks[0] * mBlocks[1] * mBlocks[2];
    std::vector<unsigned char> touched(nb, 0);
    for (int bz = 0; bz < mBlocks[2]; ++bz)
        for (int by = 0; by < mBlocks[1]; ++by)
            for (int bx = 0; bx < mBlocks[0]; ++bx) {
                const int b = (bz * mBlocks[1] + by) * mBlocks[0] + bx;
                if (mBlockStart[b + 1] == mBlockStart[b]) continue;
                for (int c = 0; c < 8; ++c) {
                    int q[3] = {bx + (c & 1), by + (c >> 1 & 1), bz + (c >> 2 & 1)};
                    bool ok = true;
                    for (int a = 0; a < 3; ++a) {
                        if (q[a] >= mBlocks[a]) {
                            if (mPeriodic[a]) q[a] -= mBlocks[a];
                            else ok = false;
                        }
                    }
                    if (ok) touched[(q[2] * mBlocks[1] + q[1]) * mBlocks[0] + q[0]] = 1;
                }
            }
    mTouched.clear();
    for (int b = 0; b < nb; ++b)
        if (touched[b]) mTouched.push_back(b);
}

namespace {
/// Reorders @a a in place (its buffer stays, so numpy views of it stay valid), through a scratch copy.
template <typename T> void permute(std::vector<T>& a, const std::vector<std::uint32_t>& order, std::size_t width)
{
    const std::vector<T> scratch(a);
    const long long n = static_cast<long long>(order.size());
#pragma omp parallel for schedule(static)
    for (long long q = 0; q < n; ++q)
        for (std::size_t c = 0; c < width; ++c) a[q * width + c] = scratch[order[q] * width + c];
}
} // namespace

void Simulation::reorderParticles()
{
    permute(mId, mOrder, 1);
    permute(mX, mOrder, 1);
    permute(mV, mOrder, 1);
    permute(mB, mOrder, 1);
    permute(mTau, mOrder, 1);
    permute(mBbar, mOrder, 1);
    permute(mM, mOrder, 1);
    permute(mV0, mOrder, 1);
    permute(mJ, mOrder, 1);
    permute(mExcess, mOrder, 1);
    permute(mParams, mOrder, 1);
    permute(mAlpha, mOrder, mK);
    permute(mAlphaHat, mOrder, mK);
    permute(mAlphaCached, mOrder, mK);
    for (std::size_t q = 0; q < mOrder.size(); ++q) mOrder[q] = static_cast<std::uint32_t>(q);
    mSortedCount = mX.size();
}

void Simulation::p2g(double dt, bool withForces)
{
    const bool mixing = !mGvol.empty();
#pragma omp parallel for schedule(static)
    for (long long t = 0; t < static_cast<long long>(mTouched.size()); ++t)
        forBlockNodes(mTouched[t], [&](int, int, int, std::size_t n) {
            mGm[n] = 0.0;
            mGv[n].setZero();
            if (mixing) {
                mGvol[n] = 0.0;
                std::fill(&mGa[n * mK], &mGa[n * mK] + mK, 0.0f);
            }
        });
    const int nbx = mBlocks[0], nby = mBlocks[1], nbz = mBlocks[2];

    for (int colour = 0; colour < 8; ++colour) {
        std::vector<int> blocks; // blocks of this colour that hold particles
        for (int bz = colour >> 2 & 1; bz < nbz; bz += 2)
            for (int by = colour >> 1 & 1; by < nby; by += 2)
                for (int bx = colour & 1; bx < nbx; bx += 2) {
                    const int b = (bz * nby + by) * nbx + bx;
                    if (mBlockStart[b + 1] > mBlockStart[b]) blocks.push_back(b);
                }
#pragma omp parallel for schedule(dynamic, 1)
        for (long long bi = 0; bi < static_cast<long long>(blocks.size()); ++bi) {
            const int b = blocks[bi];
            for (std::uint32_t q = mBlockStart[b]; q < mBlockStart[b + 1]; ++q) {
                const std::size_t p = mOrder[q];
                Stencil W;
                stencilOf(p, W);
                const double mp = mM[p];
                // APIC (Jiang 2015): m_p (v_p + C_p (x_i - x_p)), C_p = B_p D_p^-1; force -V0 tau grad w times dt
                const Mat3 mC = mp * mB[p] * Vec3(1.0 / W.D[0], 1.0 / W.D[1], 1.0 / W.D[2]).asDiagonal();
                const Vec3 mv = mp * mV[p];
                const Mat3 S = withForces ? Mat3(-dt * mV0[p] * mTau[p]) : Mat3::Zero();
                const float* ap = &mAlpha[p * mK];
                const double V0 = mV0[p];
                double a0 = 0, a1 = 0, a2 = 0; // the affine terms that do not depend on the x node
                W.forEachNode(
                    [&](const StencilNode& row) {
                        a0 = mv[0] + mC(0, 1) * row.d[1] + mC(0, 2) * row.d[2];
                        a1 = mv[1] + mC(1, 1) * row.d[1] + mC(1, 2) * row.d[2];
                        a2 = mv[2] + mC(2, 1) * row.d[1] + mC(2, 2) * row.d[2];
                    },
                    [&](const StencilNode& nd) {
                        const double w = nd.w, dxo = nd.d[0];
                        const double g0 = nd.grad[0], g1 = nd.grad[1], g2 = nd.grad[2];
                        const std::size_t n = nd.index;
                        mGm[n] += w * mp;
                        Vec3& gv = mGv[n];
                        gv[0] += w * (a0 + mC(0, 0) * dxo) + S(0, 0) * g0 + S(0, 1) * g1 + S(0, 2) * g2;
                        gv[1] += w * (a1 + mC(1, 0) * dxo) + S(1, 0) * g0 + S(1, 1) * g1 + S(1, 2) * g2;
                        gv[2] += w * (a2 + mC(2, 0) * dxo) + S(2, 0) * g0 + S(2, 1) * g1 + S(2, 2) * g2;
                        if (mixing) { // eq. (43), Nagasawa 2019: sum_p V_p w_ip alpha_p and sum_p V_p w_ip
                            const double vw = w * V0;
                            mGvol[n] += vw;
                            float* ga = &mGa[n * mK];
                            for (std::size_t c = 0; c < mK; ++c) ga[c] += static_cast<float>(vw * ap[c]);
                        }
                    });
            }
        }
    }
}

Mat3 Simulation::g2p(std::size_t p)
{
    Stencil W;
    stencilOf(p, W); // recomputed: cheaper than storing P2G's stencils and reading them back
    double v0 = 0, v1 = 0, v2 = 0;
    double B[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, G[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}; // row major
    float ah[kMaxConstituents] = {};
    const bool mixing = !mGvol.empty();
    W.forEachNode([&](const StencilNode& nd) {
        const double w = nd.w;
        const double g0 = nd.grad[0], g1 = nd.grad[1], g2 = nd.grad[2];
        const double e0 = w * nd.d[0], e1 = w * nd.d[1], e2 = w * nd.d[2]; // w (x_i - x_p)
        const Vec3& vi = mGv[nd.index];
        const double u0 = vi[0], u1 = vi[1], u2 = vi[2];
        v0 += w * u0, v1 += w * u1, v2 += w * u2;
        // APIC (Jiang 2015): B_p = sum w v_i (x_i - x_p)^T; grad v_p = sum v_i grad w^T
        B[0] += u0 * e0, B[1] += u0 * e1, B[2] += u0 * e2;
        B[3] += u1 * e0, B[4] += u1 * e1, B[5] += u1 * e2;
        B[6] += u2 * e0, B[7] += u2 * e1, B[8] += u2 * e2;
        G[0] += u0 * g0, G[1] += u0 * g1, G[2] += u0 * g2;
        G[3] += u1 * g0, G[4] += u1 * g1, G[5] += u1 * g2;
        G[6] += u2 * g0, G[7] += u2 * g1, G[8] += u2 * g2;
        if (mixing) {
            const float* ga = &mGa[nd.index * mK];
            const float wf = static_cast<float>(w);
            for (std::size_t c = 0; c < mK; ++c) ah[c] += wf * ga[c]; // eq. (44), Nagasawa 2019
        }
    });
    mV[p] = Vec3(v0, v1, v2);
    mB[p] << B[0], B[1], B[2], B[3], B[4], B[5], B[6], B[7], B[8];
    if (mixing)
        for (std::size_t c = 0; c < mK; ++c) mAlphaHat[p * mK + c] = ah[c];
    Mat3 gradV;
    gradV << G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8];
    return gradV;
}

} // namespace mpm
} // namespace saucepan
