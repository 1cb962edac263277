/// @file state.cpp
/// @brief The state as a whole: checkpoints (saveState, loadState), totals of mass and (angular) momentum on the
///        particles and on the grid, memory figures, and the transfer round trip the conservation tests use.
#include "solver.h"
#include "../parallel.h"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <string>
#include <type_traits>

namespace saucepan {
namespace mpm {

namespace {
// A checkpoint: this magic, the header (constituents, emitters, particles, time, statistics, generator, ids, emitter
// progress), then every particle array as (count, raw bytes) in forEachParticleArray's order. Another layout needs
// another magic. 05: the heat's two particle arrays after the others (empty without heat). 04: StepStats with the deformation bound's count and the largest |grad v|; 03 (the substeps each
// of three time-step bounds set) and 02 (the same without them) still load, the missing counts starting from 0 and
// |grad v| from 0 (the first substep after them has no deformation bound), so that a bake checkpointed by an
// earlier build resumes; 04 and older hold no heat arrays (a scene with heat does not load them).
constexpr char kStateMagic[8] = {'S', 'P', 'C', 'K', 'P', 'T', '0', '5'};
constexpr char kStateMagic04[8] = {'S', 'P', 'C', 'K', 'P', 'T', '0', '4'};
/// The particle arrays 05 added (forEachParticleArray's last ones): mTemperature, mParamsTemperature.
constexpr int kHeatArrays = 2;
constexpr char kStateMagic03[8] = {'S', 'P', 'C', 'K', 'P', 'T', '0', '3'};
constexpr char kStateMagic02[8] = {'S', 'P', 'C', 'K', 'P', 'T', '0', '2'};
/// StepStats as checkpoint 03 stored it.
struct StepStats03 {
    std::int64_t substeps;
    double lastDt, maxSpeed;
    int team;
    std::int64_t boundSubsteps[3];
};
static_assert(sizeof(StepStats03) == 56 &&
                  offsetof(StepStats, boundSubsteps) == offsetof(StepStats03, boundSubsteps),
              "StepStats must begin as 03's did");
/// StepStats as checkpoint 02 stored it: its first four members, of the same types in the same order.
struct StepStats02 {
    std::int64_t substeps;
    double lastDt, maxSpeed;
    int team;
};
static_assert(sizeof(StepStats02) == 32 && offsetof(StepStats, team) == offsetof(StepStats02, team),
              "StepStats must begin as 02's did");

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
    /// Checks that an array of @a expect values of T follows, and steps over it.
    template <typename T> void skip(std::uint64_t expect)
    {
        std::uint64_t n = 0;
        pod(n);
        if (n != expect) throw DomainError("checkpoint: an array holds " + std::to_string(n) + " values, expected " +
                                           std::to_string(expect));
        need(n * sizeof(T));
        at += n * sizeof(T);
    }
    /// Reads an array that skip() has checked.
    template <typename T> void vec(std::vector<T>& v)
    {
        std::uint64_t n = 0;
        pod(n);
        v.resize(n);
        std::memcpy(static_cast<void*>(v.data()), in.data() + at, n * sizeof(T)); // T is trivially copyable
        at += n * sizeof(T);
    }
};
} // namespace

std::string Simulation::saveState(const CancelToken* cancel) const
{
    Writer w;
    std::size_t bytes = sizeof(kStateMagic) + 256 + sizeof(StepStats) + 8 * mEmitters.size(); // header, arrays
    forEachParticleArray(*this, [&](const auto& a, std::size_t) { bytes += 8 + a.size() * sizeof(a[0]); });
    w.out.reserve(bytes); // one allocation: appending hundreds of MB grew it by copies
    w.out.append(kStateMagic, sizeof(kStateMagic));
    w.pod(static_cast<std::uint64_t>(mNumMaterials));
    w.pod(static_cast<std::uint64_t>(mEmitters.size()));
    w.pod(static_cast<std::uint64_t>(mPositions.size()));
    w.pod(mTime);
    w.pod(mMaxJ);
    w.pod(mStats);
    w.pod(mRandomState);
    w.pod(mNextId);
    w.pod(static_cast<std::uint64_t>(mSortedCount));
    for (const Emitter& e : mEmitters) w.pod(e.layersEmitted);
    forEachParticleArray(*this, [&](const auto& a, std::size_t) {
        checkCancel(cancel, "saving the state");
        w.vec(a);
    });
    return std::move(w.out);
}

void Simulation::loadState(const std::string& bytes)
{
    Reader r{bytes};
    r.need(sizeof(kStateMagic));
    const bool v02 = std::memcmp(bytes.data(), kStateMagic02, sizeof(kStateMagic02)) == 0;
    const bool v03 = std::memcmp(bytes.data(), kStateMagic03, sizeof(kStateMagic03)) == 0;
    const bool v04 = std::memcmp(bytes.data(), kStateMagic04, sizeof(kStateMagic04)) == 0;
    if (!v02 && !v03 && !v04 && std::memcmp(bytes.data(), kStateMagic, sizeof(kStateMagic)) != 0)
        throw DomainError("checkpoint: not a saucepan solver state (or one of another version)");
    r.at = sizeof(kStateMagic);
    std::uint64_t k = 0, ne = 0, n = 0, sorted = 0;
    r.pod(k);
    r.pod(ne);
    r.pod(n);
    if (k != mNumMaterials || ne != mEmitters.size())
        throw DomainError("checkpoint: made for " + std::to_string(k) + " constituents and " + std::to_string(ne) +
                          " emitters, this scene has " + std::to_string(mNumMaterials) + " and " +
                          std::to_string(mEmitters.size()));
    double time = 0, maxJ = 0;
    StepStats stats;
    std::uint64_t rng = 0, nextId = 0;
    std::vector<std::int64_t> layers(ne);
    r.pod(time);
    r.pod(maxJ);
    if (v02) {
        StepStats02 old;
        r.pod(old);
        stats.substeps = old.substeps, stats.lastDt = old.lastDt, stats.maxSpeed = old.maxSpeed, stats.team = old.team;
    } else if (v03) {
        StepStats03 old;
        r.pod(old);
        stats.substeps = old.substeps, stats.lastDt = old.lastDt, stats.maxSpeed = old.maxSpeed, stats.team = old.team;
        for (int i = 0; i < 3; ++i) stats.boundSubsteps[i] = old.boundSubsteps[i];
    } else {
        r.pod(stats); // 04's and 05's
    }
    // before 05 no heat arrays: only a scene without heat (whose heat arrays are empty) loads them
    const bool heatArrays = !(v02 || v03 || v04);
    if (!heatArrays && mHeatOn)
        throw DomainError("checkpoint: written by a build without temperature, this scene has temperatures");
    int total = 0;
    forEachParticleArray(*this, [&](auto&, std::size_t) { ++total; });
    const int arrays = heatArrays ? total : total - kHeatArrays;
    r.pod(rng);
    r.pod(nextId);
    r.pod(sorted);
    for (auto& l : layers) r.pod(l);
    // Check every array before changing anything: a bad file must leave this simulation as it was.
    Reader check = r;
    int index = 0;
    forEachParticleArray(*this, [&](auto& a, std::size_t width) {
        if (index++ < arrays) check.skip<typename std::decay_t<decltype(a)>::value_type>(n * width);
    });
    if (check.at != bytes.size())
        throw DomainError("checkpoint: " + std::to_string(bytes.size() - check.at) + " trailing bytes");
    mTime = time;
    mMaxJ = maxJ;
    mStats = stats;
    mLastDtBound = DtBound::None; // not part of the state
    mRandomState = rng;
    mNextId = nextId;
    mSortedCount = static_cast<std::size_t>(sorted);
    for (std::size_t i = 0; i < ne; ++i) mEmitters[i].layersEmitted = layers[i];
    index = 0;
    forEachParticleArray(*this, [&](auto& a, std::size_t) {
        if (index++ < arrays) r.vec(a);
        else a.clear(); // (empty: this scene has no heat)
    });
    // what the particle update that ended before the save kept: the same particles, so the same maximum
    mMaxShearWave2 = 0.0;
    if (mSettings.integrator == Integrator::Projection)
        for (std::size_t p = 0; p < mPositions.size(); ++p)
            mMaxShearWave2 = std::max(mMaxShearWave2, particleShearWave2(p));
    mBlockOrder.resize(mPositions.size());
    for (std::size_t q = 0; q < mBlockOrder.size(); ++q) mBlockOrder[q] = static_cast<std::uint32_t>(q);
    for (double T : mTemperature) // heat: the maximum principle's range holds the loaded particles' temperatures
        mTemperatureLo = std::min(mTemperatureLo, T), mTemperatureHi = std::max(mTemperatureHi, T);
}

void Simulation::transferRoundTrip()
{
    sortIntoBlocks(false);
    p2g(0.0, false);
    for (std::size_t n = 0; n < mNodeMass.size(); ++n)
        if (mNodeMass[n] > 0) mNodeVelocity[n] /= mNodeMass[n];
    const long long n = static_cast<long long>(mPositions.size());
    saucepan::internal::FirstError errors; // nodeNear's internal errors (parallel.h)
#pragma omp parallel for schedule(static)
    for (long long p = 0; p < n; ++p) errors.guard([&] { g2p(p); });
    errors.rethrow();
}

void Simulation::gridTotals(double& mass, Vec3& momentum, Vec3& angular) const
{
    mass = 0;
    momentum.setZero();
    angular.setZero();
    for (std::size_t slot = 0; slot < mActiveBlocks.size(); ++slot)
        forBlockNodes(slot, [&](int gi, int gj, int gk, std::size_t n) {
            if (mNodeMass[n] <= 0) return;
            const Vec3 xi =
                mDomain.lo + mDomain.dx * Vec3(gi - mNodeOffset[0], gj - mNodeOffset[1], gk - mNodeOffset[2]);
            mass += mNodeMass[n];
            momentum += mNodeMass[n] * mNodeVelocity[n];
            angular += xi.cross(mNodeMass[n] * mNodeVelocity[n]);
        });
}

double Simulation::totalMass() const
{
    double m = 0;
    for (std::size_t p = 0; p < mPositions.size(); ++p) m += mass(p);
    return m;
}

Vec3 Simulation::totalMomentum() const
{
    Vec3 s = Vec3::Zero();
    for (std::size_t p = 0; p < mPositions.size(); ++p) s += mass(p) * mVelocities[p];
    return s;
}

Vec3 Simulation::totalAngularMomentum() const
{
    Vec3 L = Vec3::Zero();
    for (std::size_t p = 0; p < mPositions.size(); ++p) {
        const Mat3& B = mAffine[p];
        // x_p x m_p v_p plus the affine part m_p eps_abc B_cb (Jiang et al. 2015)
        const Vec3 affine(B(2, 1) - B(1, 2), B(0, 2) - B(2, 0), B(1, 0) - B(0, 1));
        L += mass(p) * (mPositions[p].cross(mVelocities[p]) + affine);
    }
    return L;
}

std::size_t Simulation::bytesPerParticle() const
{
    std::size_t bytes = 2 * sizeof(std::uint32_t); // the block sort's key and order
    forEachParticleArray(*this, [&](const auto& a, std::size_t width) {
        bytes += width * sizeof(typename std::decay_t<decltype(a)>::value_type);
    });
    return bytes;
}

namespace {
template <typename T> std::size_t held(const std::vector<T>& a) { return a.capacity() * sizeof(T); }
} // namespace

std::size_t Simulation::gridBytes() const
{
    // what the grid holds now: the node arrays as allocated (their capacity: the most active blocks so far), the
    // block lists and the cells' per-node and per-particle slots (Integrator::Projection's pressure solve, or the
    // explicit one's VolumeRatio::Cell with the particles' J at the substep's start)
    return held(mNodeMass) + held(mNodeVelocity) + held(mNodeVolume) + held(mNodeMixture) + held(mNodeConstraint) +
           held(mCellSlot) + held(mNodeSlot) + held(mParticleCell) + held(mCellBlock) + held(mJStart) + held(mNodeGhost) + held(mGhosts) +
           held(mOccupied) + held(mBlockStart) + held(mActiveBlocks) + held(mNeighbourBase) +
           // surface tension's scratch (empty without it)
           held(mNodeGamma) + held(mTensionFraction) + held(mTensionScratch) + held(mTensionGradient) +
           held(mTensionNormal) + held(mTensionDv) + held(mTensionPressure) + held(mTensionNeed) +
           held(mTensionSurface) + held(mTensionKappa) +
           held(mTensionNeedColumn) + held(mTensionColumn) +
           held(mSlotNeighbours) +
           held(mSlotNeighbourKeys) + held(mTensionBand) +
           held(mSlotSolid) + held(mTensionBody) + held(mTensionBodyFree) + held(mTensionImpulse) +
           // and with wetting solids (wetSolids)
           held(mTensionWet) + held(mTensionWall) + held(mTensionWallAngle) + held(mWetNodes) + held(mWetSlotNear) +
           held(mWetKeys) + held(mWetSolids) +
           // heat's (empty without it)
           held(mNodeHeatCapacity) + held(mNodeTemperature) + held(mNodeHeatVolume) + held(mNodeHeatRate) +
           held(mNodeHeatChange) + held(mNodeFraction) + held(mNodeConductance) + held(mNodeExchangeHeat) + held(mNodeExchange);
}

} // namespace mpm
} // namespace saucepan
