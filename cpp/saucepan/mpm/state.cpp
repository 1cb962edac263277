/// @file state.cpp
/// @brief The state as a whole: checkpoints (saveState, loadState), totals of mass and (angular) momentum on the
///        particles and on the grid, memory figures, and the transfer round trip the conservation tests use.
#include "solver.h"

#include <cstring>
#include <string>

namespace saucepan {
namespace mpm {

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
    std::vector<EhbParams> params;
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
    sortIntoBlocks(false);
    p2g(0.0, false);
    for (std::size_t n = 0; n < mGm.size(); ++n)
        if (mGm[n] > 0) mGv[n] /= mGm[n];
    const long long n = static_cast<long long>(mX.size());
#pragma omp parallel for schedule(static)
    for (long long p = 0; p < n; ++p) g2p(p);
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
           3 * mK * sizeof(float) + sizeof(EhbParams) + 2 * sizeof(std::uint32_t);
}

std::size_t Simulation::gridBytes() const
{
    return mGm.size() * sizeof(double) + mGv.size() * sizeof(Vec3) + mGvol.size() * sizeof(double) +
           mGa.size() * sizeof(float);
}

} // namespace mpm
} // namespace saucepan
