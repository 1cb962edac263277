#include "solver.h"
#include "kernel.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace saucepan {
namespace mpm {

using internal::fmt;

namespace {

/// splitmix64: a small, fast, seedable generator for jitter and labels (deterministic across platforms).
inline std::uint64_t nextRandom(std::uint64_t& s)
{
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
inline double uniform(std::uint64_t& s) { return (nextRandom(s) >> 11) * (1.0 / 9007199254740992.0); }

const char* kAxis[3] = {"x", "y", "z"};

} // namespace



Simulation::Simulation(const Domain& domain, std::vector<MaterialSpec> materials, const Settings& settings)
    : mDomain(domain), mMaterials(std::move(materials)), mSettings(settings), mRng(settings.seed)
{
    if (mMaterials.empty()) throw DomainError("materials: need at least one material");
    if (mMaterials.size() > kMaxConstituents)
        throw DomainError("materials: at most " + std::to_string(kMaxConstituents) + " constituents per scene, got " +
                          std::to_string(mMaterials.size()));
    if (!(mDomain.dx > 0)) throw DomainError("domain.cell_size: must be > 0 [m], got " + fmt(mDomain.dx));
    const double l = mSettings.particleHalfWidth;
    if (!(l > 0 && l <= 0.5))
        throw DomainError("solver.particle_half_width: must be in (0, 0.5] cells, got " + fmt(l));
    if (!(mSettings.cfl > 0 && mSettings.cfl <= 1)) throw DomainError("solver.cfl: must be in (0, 1], got " +
                                                                      fmt(mSettings.cfl));
    if (!(mSettings.moduliScale > 0))
        throw DomainError("solver.moduli_scale: must be > 0, got " + fmt(mSettings.moduliScale));
    mK = mMaterials.size();

    for (int a = 0; a < 3; ++a) {
        const double len = mDomain.hi[a] - mDomain.lo[a];
        if (!(len > 0)) throw DomainError(std::string("domain: max must exceed min along ") + kAxis[a]);
        const Wall& lo = mDomain.walls[2 * a];
        const Wall& hi = mDomain.walls[2 * a + 1];
        if ((lo.type == Boundary::Periodic) != (hi.type == Boundary::Periodic))
            throw DomainError(std::string("domain.walls: both ") + kAxis[a] + " walls must be periodic, or neither");
        mPeriodic[a] = lo.type == Boundary::Periodic;
        mCells[a] = static_cast<int>(std::llround(len / mDomain.dx));
        if (std::abs(mCells[a] * mDomain.dx - len) > 1e-9 * len)
            throw DomainError(std::string("domain: the extent along ") + kAxis[a] + " (" + fmt(len) +
                              " m) must be a whole number of cells of " + fmt(mDomain.dx) + " m");
        if (mCells[a] < 2) throw DomainError(std::string("domain: at least 2 cells along ") + kAxis[a]);
        if (mPeriodic[a] && mCells[a] % 8 != 0)
            throw DomainError(std::string("domain: a periodic axis needs a multiple of 8 cells, got ") +
                              std::to_string(mCells[a]) + " along " + kAxis[a]);
        mNodes[a] = mPeriodic[a] ? mCells[a] : mCells[a] + 3;
        mOffset[a] = mPeriodic[a] ? 0 : 1;
        mBlocks[a] = (mNodes[a] + 3) / 4;
    }

    for (std::size_t i = 0; i < mMaterials.size(); ++i) {
        const MaterialSpec& m = mMaterials[i];
        const std::string who = "materials[" + std::to_string(i) + "] '" + m.name + "'";
        if (!(m.density > 0)) throw DomainError(who + ": density must be > 0 [kg/m^3], got " + fmt(m.density));
        if (!(m.kappa > 0)) throw DomainError(who + ": kappa must be > 0 [Pa], got " + fmt(m.kappa));
        if (!(m.mu > 0)) throw DomainError(who + ": mu must be > 0 [Pa], got " + fmt(m.mu));
        EhbParams p{m.kappa * mSettings.moduliScale, m.mu * mSettings.moduliScale, m.measured.sigmaY, m.measured.eta,
                    m.measured.h};
        if (!(p.h > 0 && p.eta >= 0 && p.sigmaY >= 0))
            throw DomainError(who + ": needs h > 0, eta >= 0, sigma_y >= 0");
        if (mSettings.calibration == Calibration::Measured) measuredToModel(p.sigmaY, p.eta, p.h);
        mPure.push_back(p);
    }
    if (mSettings.mixing == Mixing::Blend && mK > 1) {
        std::vector<Constituent> cs;
        for (const auto& m : mMaterials) cs.push_back({m.name, m.measured});
        mBlender = std::make_unique<blend::Blender>(std::move(cs), mSettings.model);
    }
    resizeGrid();
}

void Simulation::resizeGrid()
{
    const std::size_t n = static_cast<std::size_t>(mNodes[0]) * mNodes[1] * mNodes[2];
    mGm.assign(n, 0.0);
    mGv.assign(n, Vec3::Zero());
    if (mK > 1 && mSettings.mixing == Mixing::Blend) {
        mGvol.assign(n, 0.0);
        mGa.assign(n * mK, 0.0f);
    }
}

template <typename Fn> void Simulation::forBlockNodes(int b, Fn&& fn) const
{
    const int bx = b % mBlocks[0], by = (b / mBlocks[0]) % mBlocks[1], bz = b / (mBlocks[0] * mBlocks[1]);
    const int i1 = std::min(4 * bx + 4, mNodes[0]), j1 = std::min(4 * by + 4, mNodes[1]),
              k1 = std::min(4 * bz + 4, mNodes[2]);
    for (int k = 4 * bz; k < k1; ++k)
        for (int j = 4 * by; j < j1; ++j)
            for (int i = 4 * bx; i < i1; ++i) fn(i, j, k, nodeIndex(i, j, k));
}

std::size_t Simulation::nodeIndex(int i, int j, int k) const
{
    return (static_cast<std::size_t>(k) * mNodes[1] + j) * mNodes[0] + i;
}

void Simulation::weightsOf(std::size_t p, ParticleWeights& w) const
{
    const double l = mSettings.particleHalfWidth;
    const double dx = mDomain.dx;
    const std::size_t stride[3] = {1, static_cast<std::size_t>(mNodes[0]),
                                   static_cast<std::size_t>(mNodes[0]) * mNodes[1]};
    for (int a = 0; a < 3; ++a) {
        const double xr = (mX[p][a] - mDomain.lo[a]) / dx;
        const AxisWeights aw = axisWeights(xr, l, dx);
        w.D[a] = aw.d;
        // storage index of the first node; periodic axes wrap (no integer division on the hot path)
        int g = mPeriodic[a] ? (aw.base < 0 ? aw.base + mCells[a] : aw.base) : aw.base + mOffset[a];
        for (int k = 0; k < 3; ++k, ++g) {
            if (mPeriodic[a] && g >= mCells[a]) g -= mCells[a];
            w.w[a][k] = aw.w[k];
            w.dw[a][k] = aw.dw[k];
            w.d[a][k] = dx * (aw.base + k - xr);
            w.idx[a][k] = static_cast<std::size_t>(g) * stride[a];
        }
    }
}

// --- particles --------------------------------------------------------------------------------------------------

void Simulation::appendParticle(const Vec3& x, const Vec3& v, const double* weights)
{
    double sum = 0;
    for (std::size_t i = 0; i < mK; ++i) sum += weights[i];
    std::vector<float> alpha(mK, 0.0f);
    if (mSettings.mixing == Mixing::Labels) { // draw one pure constituent with the mixture's probabilities
        double r = uniform(mRng) * sum, acc = 0;
        std::size_t pick = mK - 1;
        for (std::size_t i = 0; i < mK; ++i) {
            acc += weights[i];
            if (r < acc && weights[i] > 0) {
                pick = i;
                break;
            }
        }
        while (weights[pick] <= 0 && pick > 0) --pick;
        alpha[pick] = 1.0f;
    } else {
        for (std::size_t i = 0; i < mK; ++i) alpha[i] = static_cast<float>(weights[i] / sum);
    }
    double invRho = 0; // volume-additive mixture density (section 4): 1/rho = sum alpha_i / rho_i
    for (std::size_t i = 0; i < mK; ++i) invRho += alpha[i] / mMaterials[i].density;
    const double V0 = std::pow(0.5 * mDomain.dx, 3); // 8 particles per cell [m^3]

    mId.push_back(mNextId++);
    mX.push_back(x);
    mV.push_back(v);
    mB.push_back(Mat3::Zero());
    mTau.push_back(Mat3::Zero());
    mBbar.push_back(Mat3::Identity());
    mJ.push_back(1.0);
    mExcess.push_back(0.0);
    mV0.push_back(V0);
    mM.push_back(V0 / invRho);
    mAlpha.insert(mAlpha.end(), alpha.begin(), alpha.end());
    mAlphaHat.insert(mAlphaHat.end(), alpha.begin(), alpha.end());
    mAlphaCached.insert(mAlphaCached.end(), mK, -1.0f);
    mParams.push_back({0, 0, 0, 0, 0});
    updateParameters(mX.size() - 1);
}

void Simulation::addParticles(const double* x, const double* v, const double* alpha, std::size_t n)
{
    for (std::size_t p = 0; p < n; ++p) {
        const Vec3 xp(x[3 * p], x[3 * p + 1], x[3 * p + 2]);
        for (int a = 0; a < 3; ++a)
            if (!(xp[a] >= mDomain.lo[a] && xp[a] <= mDomain.hi[a]))
                throw DomainError("particles: particle " + std::to_string(p) + " lies outside the domain along " +
                                  kAxis[a] + " (" + fmt(xp[a]) + " m)");
        double sum = 0;
        for (std::size_t i = 0; i < mK; ++i) {
            if (!(alpha[p * mK + i] >= 0))
                throw DomainError("particles: mixture of particle " + std::to_string(p) + " has a negative weight");
            sum += alpha[p * mK + i];
        }
        if (!(sum > 0)) throw DomainError("particles: mixture of particle " + std::to_string(p) + " is all zero");
        appendParticle(xp, Vec3(v[3 * p], v[3 * p + 1], v[3 * p + 2]), alpha + p * mK);
    }
}

std::size_t Simulation::addFill(const Sdf& sdf, const Quat& R, const Vec3& T, const std::vector<double>& mixture,
                                const Vec3& velocity, double jitter)
{
    if (mixture.size() != mK)
        throw DomainError("fill: mixture has " + std::to_string(mixture.size()) + " weights for " +
                          std::to_string(mK) + " materials");
    double sum = 0;
    for (double w : mixture) {
        if (!(w >= 0)) throw DomainError("fill: mixture weights must be >= 0");
        sum += w;
    }
    if (!(sum > 0)) throw DomainError("fill: mixture weights must not all be zero");
    // World bounds of the posed local bounds, clipped to the domain.
    Vec3 llo, lhi;
    sdf.bounds(llo, lhi);
    llo = llo.cwiseMax(Vec3::Constant(-1e6));
    lhi = lhi.cwiseMin(Vec3::Constant(1e6));
    Vec3 wlo = Vec3::Constant(std::numeric_limits<double>::infinity()), whi = -wlo;
    for (int c = 0; c < 8; ++c) {
        const Vec3 corner((c & 1) ? lhi[0] : llo[0], (c & 2) ? lhi[1] : llo[1], (c & 4) ? lhi[2] : llo[2]);
        const Vec3 w = R * corner + T;
        wlo = wlo.cwiseMin(w);
        whi = whi.cwiseMax(w);
    }
    wlo = wlo.cwiseMax(mDomain.lo);
    whi = whi.cwiseMin(mDomain.hi);
    const double h = 0.5 * mDomain.dx; // particle spacing: 2 per axis per cell
    const Quat Rinv = R.conjugate();
    std::size_t added = 0;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = static_cast<int>(std::floor((wlo[a] - mDomain.lo[a]) / h));
        hi[a] = static_cast<int>(std::ceil((whi[a] - mDomain.lo[a]) / h));
        lo[a] = std::max(lo[a], 0);
        hi[a] = std::min(hi[a], 2 * mCells[a]);
    }
    for (int k = lo[2]; k < hi[2]; ++k)
        for (int j = lo[1]; j < hi[1]; ++j)
            for (int i = lo[0]; i < hi[0]; ++i) {
                Vec3 x = mDomain.lo + h * Vec3(i + 0.5, j + 0.5, k + 0.5);
                for (int a = 0; a < 3; ++a) x[a] += jitter * h * (uniform(mRng) - 0.5);
                if (sdf.phi(Rinv * (x - T)) < 0) {
                    appendParticle(x, velocity, mixture.data());
                    ++added;
                }
            }
    return added;
}

void Simulation::addEmitter(Emitter e)
{
    if (e.mixture.size() != mK)
        throw DomainError("emitter: mixture has " + std::to_string(e.mixture.size()) + " weights for " +
                          std::to_string(mK) + " materials");
    if (!(e.radius > 0)) throw DomainError("emitter: radius must be > 0 [m], got " + fmt(e.radius));
    if (!(e.speed > 0)) throw DomainError("emitter: speed must be > 0 [m/s], got " + fmt(e.speed));
    if (!(e.direction.norm() > 0)) throw DomainError("emitter: direction must not be zero");
    e.direction.normalize();
    e.layersEmitted = 0;
    mEmitters.push_back(std::move(e));
}

void Simulation::emit(double t)
{
    const double h = 0.5 * mDomain.dx; // layer and lattice spacing [m]
    for (Emitter& e : mEmitters) {
        if (t < e.start || t >= e.stop) continue; // emits during [start, stop)
        const double tEnd = t;
        const double travelled = e.speed * (tEnd - e.start); // how far the sauce has been pushed out [m]
        // Layer k holds the slab [k h, (k + 1) h] of extruded length: it is placed once the slab has left the
        // nozzle, at its centre, travelled - (k + 1/2) h ahead of the disk. So the mass emitted by time t is
        // rho A u t to within one layer, and layers sit h apart: no gaps, no overlaps.
        const std::int64_t due = static_cast<std::int64_t>(std::floor(travelled / h - 0.5 + 1e-9)) + 1;
        if (due <= e.layersEmitted) continue;
        Vec3 u = e.direction.unitOrthogonal();
        Vec3 w = e.direction.cross(u);
        const int r = static_cast<int>(std::ceil(e.radius / h));
        for (std::int64_t k = e.layersEmitted; k < due; ++k) {
            const double along = travelled - (k + 0.5) * h;
            for (int a = -r; a <= r; ++a)
                for (int b = -r; b <= r; ++b) {
                    const double pa = (a + 0.5 * ((k & 1) ? 1 : 0)) * h, pb = b * h;
                    if (pa * pa + pb * pb > e.radius * e.radius) continue;
                    const Vec3 x = e.center + pa * u + pb * w + along * e.direction;
                    bool inside = true;
                    for (int ax = 0; ax < 3; ++ax) inside = inside && x[ax] > mDomain.lo[ax] && x[ax] < mDomain.hi[ax];
                    if (inside) appendParticle(x, e.speed * e.direction, e.mixture.data());
                }
        }
        e.layersEmitted = due;
    }
}

void Simulation::updateParameters(std::size_t p)
{
    std::array<double, 5>& out = mParams[p];
    const float* ah = &mAlphaHat[p * mK];
    if (mK == 1 || mSettings.mixing == Mixing::Labels) {
        std::size_t i = 0;
        for (std::size_t c = 1; c < mK; ++c)
            if (mAlpha[p * mK + c] > mAlpha[p * mK + i]) i = c;
        const EhbParams& e = mPure[i];
        out = {e.kappa, e.mu, e.sigmaY, e.eta, e.h};
        return;
    }
    float* cached = &mAlphaCached[p * mK];
    float change = 0;
    for (std::size_t i = 0; i < mK; ++i) change = std::max(change, std::abs(ah[i] - cached[i]));
    if (change <= mSettings.mixTolerance) return; // the mixture has not changed: keep the blended parameters
    double a[kMaxConstituents], sum = 0;
    for (std::size_t i = 0; i < mK; ++i) sum += (a[i] = std::max(0.0f, ah[i]));
    double kappa = 0, mu = 0;
    for (std::size_t i = 0; i < mK; ++i) {
        a[i] /= sum;
        kappa += a[i] * mPure[i].kappa; // elasticity is not blended by the paper (section 4.6): linear
        mu += a[i] * mPure[i].mu;
        cached[i] = ah[i];
    }
    HerschelBulkley m = mBlender->blendNormalized(a);
    if (mSettings.calibration == Calibration::Measured) measuredToModel(m.sigmaY, m.eta, m.h);
    out = {kappa, mu, m.sigmaY, m.eta, m.h};
}

// --- one substep -------------------------------------------------------------------------------------------------

double Simulation::stableDt() const
{
    double vmax = mStats.maxSpeed, jmax = std::max(1.0, mMaxJ);
    double c = 0; // elastic wave speed sqrt((kappa (1 + J^2)/2 + 4 mu / 3) / rho) [m/s], REFERENCE.md 1.3
    for (std::size_t i = 0; i < mPure.size(); ++i)
        c = std::max(c, std::sqrt((0.5 * mPure[i].kappa * (1 + jmax * jmax) + 4.0 / 3.0 * mPure[i].mu) /
                                  mMaterials[i].density));
    for (const Emitter& e : mEmitters) vmax = std::max(vmax, e.speed);
    return std::min(mSettings.dtMax, mSettings.cfl * mDomain.dx / (c + vmax));
}

void Simulation::sortIntoBlocks()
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
    sortIntoBlocks();
    // Only the blocks that particles reach are cleared, filled and updated: a particle of block b writes nodes of
    // b and of its +1 neighbours (its stencil spans 6 nodes from the block's first).
    {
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
    // Keep the particle arrays in block order, so that P2G reads them (and the grid) nearly sequentially. Particles
    // move less than a cell per substep, so every 8th substep (or after emission) is enough.
    if (withForces && (mStats.substeps % 8 == 0 || mX.size() != mSortedCount)) reorderParticles();
    const double dx = mDomain.dx;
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
                ParticleWeights W;
                weightsOf(p, W);
                const double mp = mM[p];
                // APIC: m_p (v_p + C_p (x_i - x_p)), C_p = B_p D_p^-1; force -V0 tau grad w times dt
                const Mat3 mC = mp * mB[p] * Vec3(1.0 / W.D[0], 1.0 / W.D[1], 1.0 / W.D[2]).asDiagonal();
                const Vec3 mv = mp * mV[p];
                const Mat3 S = withForces ? Mat3(-dt * mV0[p] * mTau[p]) : Mat3::Zero();
                const float* ap = &mAlpha[p * mK];
                const double V0 = mV0[p];
                for (int k = 0; k < 3; ++k) {
                    const double wz = W.w[2][k];
                    if (wz == 0.0) continue;
                    const double dz = W.d[2][k], dwz = W.dw[2][k];
                    for (int j = 0; j < 3; ++j) {
                        const double wy = W.w[1][j];
                        if (wy == 0.0) continue;
                        const double dy = W.d[1][j], dwy = W.dw[1][j];
                        const double wyz = wy * wz;
                        const std::size_t row = W.idx[1][j] + W.idx[2][k];
                        // the affine and stress terms that do not depend on the x node
                        const double a0 = mv[0] + mC(0, 1) * dy + mC(0, 2) * dz;
                        const double a1 = mv[1] + mC(1, 1) * dy + mC(1, 2) * dz;
                        const double a2 = mv[2] + mC(2, 1) * dy + mC(2, 2) * dz;
                        for (int i = 0; i < 3; ++i) {
                            const double wx = W.w[0][i];
                            if (wx == 0.0) continue;
                            const double w = wx * wyz;
                            const double dxo = W.d[0][i];
                            const double g0 = W.dw[0][i] * wyz, g1 = wx * dwy * wz, g2 = wx * wy * dwz; // grad w
                            const std::size_t n = row + W.idx[0][i];
                            mGm[n] += w * mp;
                            Vec3& gv = mGv[n];
                            gv[0] += w * (a0 + mC(0, 0) * dxo) + S(0, 0) * g0 + S(0, 1) * g1 + S(0, 2) * g2;
                            gv[1] += w * (a1 + mC(1, 0) * dxo) + S(1, 0) * g0 + S(1, 1) * g1 + S(1, 2) * g2;
                            gv[2] += w * (a2 + mC(2, 0) * dxo) + S(2, 0) * g0 + S(2, 1) * g1 + S(2, 2) * g2;
                            if (mixing) { // eq. (43): sum_p V_p w_pi alpha_p and sum_p V_p w_pi
                                const double vw = w * V0;
                                mGvol[n] += vw;
                                float* ga = &mGa[n * mK];
                                for (std::size_t c = 0; c < mK; ++c) ga[c] += static_cast<float>(vw * ap[c]);
                            }
                        }
                    }
                }
            }
        }
    }
}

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

void Simulation::g2p(double dt, bool advect)
{
    const double dx = mDomain.dx;
    const bool mixing = !mGvol.empty();
    const long long n = static_cast<long long>(mX.size());
    double vmax = 0, jmax = 0;
    long long bad = 0;
#pragma omp parallel for schedule(static) reduction(max : vmax, jmax) reduction(+ : bad)
    for (long long p = 0; p < n; ++p) {
        ParticleWeights W;
        weightsOf(p, W); // recomputed: cheaper than storing P2G's stencils and reading them back
        double v0 = 0, v1 = 0, v2 = 0;
        double B[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, G[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}; // row major
        float ah[kMaxConstituents] = {};
        for (int k = 0; k < 3; ++k) {
            const double wz = W.w[2][k];
            if (wz == 0.0) continue;
            const double dz = W.d[2][k], dwz = W.dw[2][k];
            for (int j = 0; j < 3; ++j) {
                const double wy = W.w[1][j];
                if (wy == 0.0) continue;
                const double dy = W.d[1][j], dwy = W.dw[1][j];
                const double wyz = wy * wz;
                const std::size_t row = W.idx[1][j] + W.idx[2][k];
                for (int i = 0; i < 3; ++i) {
                    const double wx = W.w[0][i];
                    if (wx == 0.0) continue;
                    const double w = wx * wyz;
                    const double g0 = W.dw[0][i] * wyz, g1 = wx * dwy * wz, g2 = wx * wy * dwz;
                    const double e0 = w * W.d[0][i], e1 = w * dy, e2 = w * dz; // w (x_i - x_p)
                    const std::size_t nn = row + W.idx[0][i];
                    const Vec3& vi = mGv[nn];
                    const double u0 = vi[0], u1 = vi[1], u2 = vi[2];
                    v0 += w * u0, v1 += w * u1, v2 += w * u2;
                    // B_p = sum w v_i (x_i - x_p)^T; grad v_p = sum v_i grad w^T
                    B[0] += u0 * e0, B[1] += u0 * e1, B[2] += u0 * e2;
                    B[3] += u1 * e0, B[4] += u1 * e1, B[5] += u1 * e2;
                    B[6] += u2 * e0, B[7] += u2 * e1, B[8] += u2 * e2;
                    G[0] += u0 * g0, G[1] += u0 * g1, G[2] += u0 * g2;
                    G[3] += u1 * g0, G[4] += u1 * g1, G[5] += u1 * g2;
                    G[6] += u2 * g0, G[7] += u2 * g1, G[8] += u2 * g2;
                    if (mixing) {
                        const float* ga = &mGa[nn * mK];
                        const float wf = static_cast<float>(w);
                        for (std::size_t c = 0; c < mK; ++c) ah[c] += wf * ga[c]; // eq. (44)
                    }
                }
            }
        }
        const Vec3 v(v0, v1, v2);
        Mat3 Bm, gradV;
        Bm << B[0], B[1], B[2], B[3], B[4], B[5], B[6], B[7], B[8];
        gradV << G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8];
        mV[p] = v;
        mB[p] = Bm;
        if (mixing)
            for (std::size_t c = 0; c < mK; ++c) mAlphaHat[p * mK + c] = ah[c];
        if (!advect) continue;
        Vec3 x = mX[p] + dt * v;
        for (int a = 0; a < 3; ++a) {
            if (mPeriodic[a]) {
                const double len = mDomain.hi[a] - mDomain.lo[a];
                x[a] = mDomain.lo[a] + std::fmod(std::fmod(x[a] - mDomain.lo[a], len) + len, len);
            } else {
                x[a] = std::clamp(x[a], mDomain.lo[a], mDomain.hi[a]);
            }
        }
        mX[p] = x;
        updateParameters(p);
        const std::array<double, 5>& q = mParams[p];
        EhbState s{mJ[p], mBbar[p], mExcess[p]};
        const EhbParams ep{q[0], q[1], q[2], q[3], q[4]};
        const bool ok = returnMap(s, gradV, dt, ep);
        mJ[p] = s.J;
        mExcess[p] = s.excess;
        jmax = std::max(jmax, s.J);
        mBbar[p] = s.bbar;
        mTau[p] = kirchhoff(s, ep);
        const double speed = v.norm();
        if (!ok || !std::isfinite(speed) || !x.allFinite() || speed > mSettings.maxSpeed || !mTau[p].allFinite())
            ++bad;
        else
            vmax = std::max(vmax, speed);
    }
    mStats.maxSpeed = vmax;
    if (advect) mMaxJ = jmax;
    if (bad > 0) {
        std::ostringstream os;
        os << "simulation became unstable at t = " << fmt(mTime + dt) << " s: " << bad << " of " << n
           << " particles have a non-finite or runaway velocity (> " << fmt(mSettings.maxSpeed)
           << " m/s) or an inverted deformation; try a smaller cell size (domain.cell_size), lower stiffness "
              "(solver.moduli_scale) or a smaller time step (solver.cfl)";
        throw InstabilityError(os.str());
    }
}

double Simulation::substep(double dtLimit)
{
    const double dt = std::min(stableDt(), dtLimit);
    emit(mTime);
    if (!mX.empty()) {
        p2g(dt, true);
        gridUpdate(dt);
        g2p(dt, true);
    }
    mTime += dt;
    ++mStats.substeps;
    mStats.lastDt = dt;
    return dt;
}

void Simulation::advance(double seconds, const std::atomic<bool>* cancel)
{
    if (!(seconds >= 0)) throw DomainError("advance: seconds must be >= 0, got " + fmt(seconds));
    const double target = mTime + seconds;
    while (target - mTime > 1e-12 * std::max(1.0, std::abs(target))) {
        if (cancel && cancel->load(std::memory_order_relaxed))
            throw Cancelled("cancelled at t = " + fmt(mTime) + " s");
        const double rem = target - mTime;
        double dt = stableDt();
        if (dt >= rem) dt = rem;
        else if (dt > 0.5 * rem) dt = 0.5 * rem; // no sliver of a last step
        substep(dt);
    }
    mTime = target;
}

// --- checkpoints ------------------------------------------------------------------------------------------------

namespace {
constexpr char kStateMagic[8] = {'S', 'P', 'C', 'K', 'P', 'T', '0', '1'};

struct Writer {
    std::string out;
    template <typename T> void pod(const T& v) { out.append(reinterpret_cast<const char*>(&v), sizeof(T)); }
    template <typename T> void vec(const std::vector<T>& v)
    {
        pod(static_cast<std::uint64_t>(v.size()));
        out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    }
};

struct Reader {
    const std::string& in;
    std::size_t at = 0;
    void need(std::size_t n)
    {
        if (in.size() - at < n) throw DomainError("checkpoint: truncated (" + std::to_string(in.size()) + " bytes)");
    }
    template <typename T> void pod(T& v)
    {
        need(sizeof(T));
        std::memcpy(&v, in.data() + at, sizeof(T));
        at += sizeof(T);
    }
    template <typename T> void vec(std::vector<T>& v, std::uint64_t expect)
    {
        std::uint64_t n = 0;
        pod(n);
        if (n != expect) throw DomainError("checkpoint: an array holds " + std::to_string(n) + " values, expected " +
                                           std::to_string(expect));
        need(n * sizeof(T));
        v.resize(n);
        std::memcpy(v.data(), in.data() + at, n * sizeof(T));
        at += n * sizeof(T);
    }
};
} // namespace

std::string Simulation::saveState() const
{
    Writer w;
    w.out.append(kStateMagic, sizeof(kStateMagic));
    w.pod(static_cast<std::uint64_t>(mK));
    w.pod(static_cast<std::uint64_t>(mEmitters.size()));
    w.pod(static_cast<std::uint64_t>(mX.size()));
    w.pod(mTime);
    w.pod(mMaxJ);
    w.pod(mStats);
    w.pod(mRng);
    w.pod(mNextId);
    w.pod(static_cast<std::uint64_t>(mSortedCount));
    for (const Emitter& e : mEmitters) w.pod(e.layersEmitted);
    w.vec(mId);
    w.vec(mX);
    w.vec(mV);
    w.vec(mB);
    w.vec(mTau);
    w.vec(mBbar);
    w.vec(mM);
    w.vec(mV0);
    w.vec(mJ);
    w.vec(mExcess);
    w.vec(mParams);
    w.vec(mAlpha);
    w.vec(mAlphaHat);
    w.vec(mAlphaCached);
    return std::move(w.out);
}

void Simulation::loadState(const std::string& bytes)
{
    Reader r{bytes};
    r.need(sizeof(kStateMagic));
    if (std::memcmp(bytes.data(), kStateMagic, sizeof(kStateMagic)) != 0)
        throw DomainError("checkpoint: not a saucepan solver state (or one of another version)");
    r.at = sizeof(kStateMagic);
    std::uint64_t k = 0, ne = 0, n = 0, sorted = 0;
    r.pod(k);
    r.pod(ne);
    r.pod(n);
    if (k != mK || ne != mEmitters.size())
        throw DomainError("checkpoint: made for " + std::to_string(k) + " constituents and " + std::to_string(ne) +
                          " emitters, this scene has " + std::to_string(mK) + " and " +
                          std::to_string(mEmitters.size()));
    // Read into temporaries first: a bad file must leave this simulation as it was.
    double time = 0, maxJ = 0;
    StepStats stats;
    std::uint64_t rng = 0, nextId = 0;
    std::vector<std::int64_t> layers(ne);
    std::vector<std::uint64_t> id;
    std::vector<Vec3> x, v;
    std::vector<Mat3> B, tau, bbar;
    std::vector<double> m, v0, J, excess;
    std::vector<std::array<double, 5>> params;
    std::vector<float> alpha, alphaHat, alphaCached;
    r.pod(time);
    r.pod(maxJ);
    r.pod(stats);
    r.pod(rng);
    r.pod(nextId);
    r.pod(sorted);
    for (auto& l : layers) r.pod(l);
    r.vec(id, n);
    r.vec(x, n);
    r.vec(v, n);
    r.vec(B, n);
    r.vec(tau, n);
    r.vec(bbar, n);
    r.vec(m, n);
    r.vec(v0, n);
    r.vec(J, n);
    r.vec(excess, n);
    r.vec(params, n);
    r.vec(alpha, n * mK);
    r.vec(alphaHat, n * mK);
    r.vec(alphaCached, n * mK);
    if (r.at != bytes.size())
        throw DomainError("checkpoint: " + std::to_string(bytes.size() - r.at) + " trailing bytes");
    mTime = time;
    mMaxJ = maxJ;
    mStats = stats;
    mRng = rng;
    mNextId = nextId;
    mSortedCount = static_cast<std::size_t>(sorted);
    for (std::size_t i = 0; i < ne; ++i) mEmitters[i].layersEmitted = layers[i];
    mId.swap(id);
    mX.swap(x);
    mV.swap(v);
    mB.swap(B);
    mTau.swap(tau);
    mBbar.swap(bbar);
    mM.swap(m);
    mV0.swap(v0);
    mJ.swap(J);
    mExcess.swap(excess);
    mParams.swap(params);
    mAlpha.swap(alpha);
    mAlphaHat.swap(alphaHat);
    mAlphaCached.swap(alphaCached);
    mOrder.resize(mX.size());
    for (std::size_t q = 0; q < mOrder.size(); ++q) mOrder[q] = static_cast<std::uint32_t>(q);
}

void Simulation::transferRoundTrip()
{
    p2g(0.0, false);
    for (std::size_t n = 0; n < mGm.size(); ++n)
        if (mGm[n] > 0) mGv[n] /= mGm[n];
    g2p(0.0, false);
}

void Simulation::gridTotals(double& mass, Vec3& momentum, Vec3& angular) const
{
    mass = 0;
    momentum.setZero();
    angular.setZero();
    for (int b : mTouched)
        forBlockNodes(b, [&](int gi, int gj, int gk, std::size_t n) {
            if (mGm[n] <= 0) return;
            const Vec3 xi = mDomain.lo + mDomain.dx * Vec3(gi - mOffset[0], gj - mOffset[1], gk - mOffset[2]);
            mass += mGm[n];
            momentum += mGm[n] * mGv[n];
            angular += xi.cross(mGm[n] * mGv[n]);
        });
}

double Simulation::totalMass() const
{
    double m = 0;
    for (double x : mM) m += x;
    return m;
}

Vec3 Simulation::totalMomentum() const
{
    Vec3 s = Vec3::Zero();
    for (std::size_t p = 0; p < mX.size(); ++p) s += mM[p] * mV[p];
    return s;
}

Vec3 Simulation::totalAngularMomentum() const
{
    Vec3 L = Vec3::Zero();
    for (std::size_t p = 0; p < mX.size(); ++p) {
        const Mat3& B = mB[p];
        // x_p x m_p v_p plus the affine part m_p eps_abc B_cb (Jiang et al. 2015)
        L += mM[p] * (mX[p].cross(mV[p]) + Vec3(B(2, 1) - B(1, 2), B(0, 2) - B(2, 0), B(1, 0) - B(0, 1)));
    }
    return L;
}

std::size_t Simulation::bytesPerParticle() const
{
    return sizeof(std::uint64_t) + 2 * sizeof(Vec3) + 3 * sizeof(Mat3) + 4 * sizeof(double) +
           3 * mK * sizeof(float) + sizeof(std::array<double, 5>) + 2 * sizeof(std::uint32_t);
}

std::size_t Simulation::gridBytes() const
{
    return mGm.size() * sizeof(double) + mGv.size() * sizeof(Vec3) + mGvol.size() * sizeof(double) +
           mGa.size() * sizeof(float);
}

} // namespace mpm
} // namespace saucepan
