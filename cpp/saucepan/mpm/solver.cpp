/// @file solver.cpp
/// @brief Simulation: construction (checks and the grid's shape), the order of one substep, advance() and the stable
///        time step. The phases themselves live in particles.cpp, transfer.cpp, grid.cpp and update.cpp.
#include "solver.h"
#include "../parallel.h"

#include <algorithm>
#include <cmath>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace saucepan {
namespace mpm {

using saucepan::internal::fmt;

Simulation::Simulation(const Domain& domain, std::vector<MaterialSpec> materials, const Settings& settings)
    : mDomain(domain), mMaterials(std::move(materials)), mSettings(settings), mRandomState(settings.seed)
{
    if (mMaterials.empty()) throw DomainError("materials: need at least one material");
    if (mMaterials.size() > kMaxConstituents)
        throw DomainError("materials: at most " + std::to_string(kMaxConstituents) + " constituents per scene, got " +
                          std::to_string(mMaterials.size()));
    if (!(mDomain.dx > 0)) throw DomainError("domain.cell_size: must be > 0 [m], got " + fmt(mDomain.dx));
    const double l = mSettings.particleHalfWidth;
    if (!(l > 0 && l <= 0.5))
        throw DomainError("solver.particle_half_width: must be in (0, 0.5] cells, got " + fmt(l));
    mKernel = KernelScale(l, mDomain.dx);
    if (!(mSettings.cfl > 0 && mSettings.cfl <= 1)) throw DomainError("solver.cfl: must be in (0, 1], got " +
                                                                      fmt(mSettings.cfl));
    if (!(mSettings.moduliScale > 0))
        throw DomainError("solver.moduli_scale: must be > 0, got " + fmt(mSettings.moduliScale));
    if (mSettings.integrator == Integrator::Projection) {
        if (!(mSettings.pressureTolerance > 0 && mSettings.pressureTolerance < 1))
            throw DomainError("solver.pressure_tolerance: must be in (0, 1), got " +
                              fmt(mSettings.pressureTolerance));
        if (mSettings.pressureMaxIterations < 1)
            throw DomainError("solver.pressure_max_iterations: must be >= 1, got " +
                              std::to_string(mSettings.pressureMaxIterations));
    }
    if (!(mSettings.elasticStrain >= 0 && mSettings.elasticStrain <= 0.5))
        throw DomainError("solver.elastic_strain: must be from 0 (off) to 0.5, got " + fmt(mSettings.elasticStrain));
    if (!(mSettings.referenceRate > 0))
        throw DomainError("solver.reference_rate: must be > 0 [1/s], got " + fmt(mSettings.referenceRate));
    if (mSettings.tensionForce == TensionForce::Balanced && mSettings.integrator != Integrator::Projection)
        throw DomainError("solver.surface_tension_force: 'balanced' acts in the pressure solve, so it needs "
                          "solver.integrator 'projection', got 'explicit' (use 'csf' with 'explicit')");
    mNumMaterials = mMaterials.size();
    mV0 = std::pow(0.5 * mDomain.dx, 3); // 8 particles per cell [m^3]
    for (std::size_t i = 0; i < mNumMaterials; ++i) mDensities[i] = mMaterials[i].density;
    mPureMass = mV0 / (1.0 / mDensities[0]); // mass()'s sum with the one ratio 1

    for (int a = 0; a < 3; ++a) {
        const double len = mDomain.hi[a] - mDomain.lo[a];
        if (!(len > 0)) throw DomainError(std::string("domain: max must exceed min along ") + kAxisNames[a]);
        const Wall& lo = mDomain.walls[2 * a];
        const Wall& hi = mDomain.walls[2 * a + 1];
        if ((lo.type == Boundary::Periodic) != (hi.type == Boundary::Periodic))
            throw DomainError(std::string("domain.walls: both ") + kAxisNames[a] +
                              " walls must be periodic, or neither");
        mPeriodic[a] = lo.type == Boundary::Periodic;
        mNumCells[a] = static_cast<int>(std::llround(len / mDomain.dx));
        if (std::abs(mNumCells[a] * mDomain.dx - len) > 1e-9 * len)
            throw DomainError(std::string("domain: the extent along ") + kAxisNames[a] + " (" + fmt(len) +
                              " m) must be a whole number of cells of " + fmt(mDomain.dx) + " m");
        if (mNumCells[a] < 2) throw DomainError(std::string("domain: at least 2 cells along ") + kAxisNames[a]);
        if (mPeriodic[a] && mNumCells[a] % 8 != 0)
            throw DomainError(std::string("domain: a periodic axis needs a multiple of 8 cells, got ") +
                              std::to_string(mNumCells[a]) + " along " + kAxisNames[a]);
        mNumNodes[a] = mPeriodic[a] ? mNumCells[a] : mNumCells[a] + 3;
        mNodeOffset[a] = mPeriodic[a] ? 0 : 1;
        mNumBlocks[a] = (mNumNodes[a] + 3) / 4;
    }
    // a node index, slot * 64 + local, is held in 32 bits (mNeighbourBase), so at most 2^26 blocks of 4^3 nodes
    if (static_cast<double>(mNumBlocks[0]) * mNumBlocks[1] * mNumBlocks[2] > 67108864.0)
        throw DomainError("domain: " + fmt(static_cast<double>(mNumCells[0]) * mNumCells[1] * mNumCells[2]) +
                          " cells at domain.cell_size " + fmt(mDomain.dx) + " m, at most about 4.2e9 (2^26 blocks "
                          "of 4^3 nodes); raise domain.cell_size");

    for (std::size_t i = 0; i < mMaterials.size(); ++i) {
        const MaterialSpec& m = mMaterials[i];
        const std::string who = "materials[" + std::to_string(i) + "] '" + m.name + "'";
        if (!(m.density > 0)) throw DomainError(who + ": density must be > 0 [kg/m^3], got " + fmt(m.density));
        if (!(m.kappa > 0)) throw DomainError(who + ": kappa must be > 0 [Pa], got " + fmt(m.kappa));
        if (!(m.mu > 0)) throw DomainError(who + ": mu must be > 0 [Pa], got " + fmt(m.mu));
        if (!(m.measured.h > 0 && m.measured.eta >= 0 && m.measured.sigmaY >= 0))
            throw DomainError(who + ": needs h > 0, eta >= 0, sigma_y >= 0");
        if (!(m.surfaceTension >= 0 && std::isfinite(m.surfaceTension)))
            throw DomainError(who + ": surface_tension must be finite and >= 0 [N/m], got " + fmt(m.surfaceTension));
        double mu = m.mu * mSettings.moduliScale; // [Pa]
        if (mSettings.elasticStrain > 0) { // the rule: the flow stress at the reference rate over the strain
            mu = m.measured.stress(mSettings.referenceRate) / mSettings.elasticStrain;
            if (!(mu > 0))
                throw DomainError(who + ": has no flow stress at solver.reference_rate = " +
                                  fmt(mSettings.referenceRate) + " 1/s for the solver.elastic_strain rule");
        }
        const EhbParams p = toModel(m.measured, m.kappa * mSettings.moduliScale, mu, mSettings.calibration);
        mPureParameters.push_back(p);
    }
    if (mSettings.mixing == Mixing::Blend && mNumMaterials > 1) {
        std::vector<Constituent> cs;
        for (const auto& m : mMaterials) cs.push_back({m.name, m.measured});
        mBlender = std::make_unique<blend::Blender>(std::move(cs), mSettings.model);
    }
    chooseMixingNodes();
    // heat (heat.cpp): every constituent needs a conductivity and a heat capacity; a temperature law makes every
    // particle's parameters its own (they follow its temperature)
    mHeatOn = mSettings.heat.enabled;
    if (mHeatOn) {
        const Heat& h = mSettings.heat;
        if (!(h.airTemperature > 0 && std::isfinite(h.airTemperature)))
            throw DomainError("domain.temperature: must be a finite temperature above 0 K, got " +
                              fmt(h.airTemperature));
        if (!(h.airTransfer >= 0 && std::isfinite(h.airTransfer)))
            throw DomainError("domain.heat_transfer: must be finite and >= 0 [W/(m^2 K)], got " + fmt(h.airTransfer));
        for (std::size_t i = 0; i < mMaterials.size(); ++i) {
            const MaterialSpec& m = mMaterials[i];
            const std::string who = "materials[" + std::to_string(i) + "] '" + m.name + "'";
            if (!(m.conductivity > 0 && std::isfinite(m.conductivity)))
                throw DomainError(who + ": conductivity must be finite and > 0 [W/(m K)], got " + fmt(m.conductivity));
            if (!(m.specificHeat > 0 && std::isfinite(m.specificHeat)))
                throw DomainError(who + ": specific_heat must be finite and > 0 [J/(kg K)], got " +
                                  fmt(m.specificHeat));
            if (!(m.lawTref >= 0 && std::isfinite(m.lawTref) && std::isfinite(m.lawEa) && std::isfinite(m.lawEsigma)))
                throw DomainError(who + ": temperature law: T_ref must be >= 0 [K] (0: none), E_a and E_sigma finite "
                                  "[J/mol]");
            if (m.lawTref > 0) mHeatLaws = true;
        }
        if (h.airTransfer > 0)
            mTemperatureLo = std::min(mTemperatureLo, h.airTemperature),
            mTemperatureHi = std::max(mTemperatureHi, h.airTemperature);
        for (int w = 0; w < 6; ++w) {
            const Wall& wl = mDomain.walls[w];
            if (wl.heatTransfer > 0 && !mPeriodic[w / 2])
                mTemperatureLo = std::min(mTemperatureLo, wl.temperature),
                mTemperatureHi = std::max(mTemperatureHi, wl.temperature);
            if (!(wl.heatTransfer >= 0 && std::isfinite(wl.heatTransfer)))
                throw DomainError(std::string("domain.walls: heat_transfer must be finite and >= 0 [W/(m^2 K)]"));
            if (wl.heatTransfer > 0 && !(wl.temperature > 0 && std::isfinite(wl.temperature)))
                throw DomainError("domain.walls: a wall with heat_transfer needs a temperature above 0 K, got " +
                                  fmt(wl.temperature));
        }
    }
    mPerParticleParams = mBlender || mHeatLaws;
    // surface tension (grid.cpp): on if any constituent has gamma > 0; per particle if their gammas differ; the
    // capillary bound of stableDt takes the largest gamma with the smallest density, which bounds every mixture's
    // (a blend's gamma is the mass-fraction mean, its density the volume-additive one: neither beyond those)
    mTensionRhoMin = mMaterials[0].density;
    for (const MaterialSpec& m : mMaterials) {
        mTensionGammaMax = std::max(mTensionGammaMax, m.surfaceTension);
        mTensionRhoMin = std::min(mTensionRhoMin, m.density);
        if (m.surfaceTension != mMaterials[0].surfaceTension) mTensionPerParticle = true;
    }
    mTension = mTensionGammaMax > 0;
    mTensionPerParticle = mTension && mTensionPerParticle;
}

const char* dtBoundName(DtBound b)
{
    switch (b) {
    case DtBound::DtMax: return "dt_max";
    case DtBound::Cfl: return "cfl";
    case DtBound::Capillary: return "capillary";
    case DtBound::Deformation: return "deformation";
    case DtBound::Limit: return "limit";
    default: return "";
    }
}

void Simulation::chooseMixingNodes()
{
    mMixingNodes = mNumMaterials > 1 && mSettings.mixing == Mixing::Blend;
}

void Simulation::setThreads(int n)
{
    if (n < 0) throw DomainError("threads: must be >= 1, or 0 for OpenMP's default, got " + std::to_string(n));
    mThreads = n;
}

namespace {
/// OpenMP's thread count is a setting of the calling thread: apply the simulation's on the thread that steps it.
void applyThreads(int n)
{
#ifdef _OPENMP
    if (n > 0 && omp_get_max_threads() != n) omp_set_num_threads(n);
#else
    (void)n;
#endif
}
} // namespace

double Simulation::substep(double dtLimit)
{
    applyThreads(mThreads);
    DtBound bound = DtBound::None;
    const double stable = stableDt(&bound);
    const double dt = std::min(stable, dtLimit);
    mLastDtBound = dtLimit < stable ? DtBound::Limit : bound;
    emit(mTime);               // particles.cpp: the nozzles add the layers that are due
    if (!mPositions.empty()) {
        sortIntoBlocks(true);  // transfer.cpp: block order for P2G's colours, active blocks, now and then a reorder
        p2g(dt, true);         // transfer.cpp: mass, APIC momentum, stress force, eq. (43) sums
        gridUpdate(dt);        // grid.cpp: velocity, gravity, boundaries, eq. (43) normalisation
        if (mSettings.integrator == Integrator::Projection)
            project(dt);       // pressure.cpp: the volumetric stress, backward Euler, as a pressure solve
        if (mHeatOn) heatStep(dt); // heat.cpp: conduction, the air's and the solids' exchange
        g2pAndUpdate(dt);      // below: G2P (transfer.cpp), then the particle update (update.cpp)
    }
    mTime += dt;
    ++mStats.substeps;
    ++mStats.boundSubsteps[static_cast<int>(bound) - static_cast<int>(DtBound::DtMax)]; // stableDt set one of 4
    mStats.lastDt = dt;
    return dt;
}

void Simulation::g2pAndUpdate(double dt)
{
    // One parallel loop for both phases: each particle is updated right after its gather, while its data are in
    // cache. A separate pass over a stored grad v_p measured about 4% slower.
    // Dynamic chunks (kChunk particles, in block order): when another process takes a core from one of the team's
    // threads, the others take its share, where a static split would wait at the loop's end for the slow thread
    // (benchmarks/bench_contention.py). Each particle's update is its own, so the result does not depend on who
    // runs it.
    const long long n = static_cast<long long>(mPositions.size());
    // Integrator::Explicit, VolumeRatio::Cell: the particles' cells (from their positions before the update) and
    // their J before it, for averageDilatation
    const bool fbar = mSettings.integrator == Integrator::Explicit && mSettings.volumeRatio == VolumeRatio::Cell;
    if (fbar) {
        assignCells();
        mJStart.assign(mJ.begin(), mJ.end());
    }
    double maxSpeed = 0, maxJ = 0, maxWave2 = 0, maxGrad2 = 0;
    long long unstable = 0;
    int team = 1;
    saucepan::internal::FirstError errors; // nodeNear's internal errors, a collider's (parallel.h)
#pragma omp parallel for schedule(dynamic, kChunk) reduction(max : maxSpeed, maxJ, maxWave2, maxGrad2, team) \
    reduction(+ : unstable)
    for (long long p = 0; p < n; ++p)
        errors.guard([&] {
#ifdef _OPENMP
            if (p == 0) team = omp_get_num_threads(); // any thread of the team can say its size; once is enough
#endif
            const Mat3 gradV = g2p(p);                            // G2P: v_p, B_p, eq. (44); returns grad v_p
            const ParticleCheck c = updateParticle(p, gradV, dt); // advect, blend, return map, stress
            maxGrad2 = std::max(maxGrad2, gradV.squaredNorm());   // [1/s^2], for the deformation bound
            maxJ = std::max(maxJ, c.J);
            maxWave2 = std::max(maxWave2, c.wave2);
            if (c.stable) maxSpeed = std::max(maxSpeed, c.speed);
            else ++unstable;
        });
    errors.rethrow();
    mStats.team = team;
    mStats.maxGradV = std::sqrt(maxGrad2);
    mMaxShearWave2 = maxWave2;
    if (fbar && unstable == 0) maxJ = averageDilatation(); // update.cpp: F-bar
    checkStability(dt, maxSpeed, maxJ, unstable); // the statistics stableDt() reads, or InstabilityError
}

void Simulation::advance(double seconds, const std::atomic<bool>* cancel)
{
    if (!(seconds >= 0)) throw DomainError("advance: seconds must be >= 0, got " + fmt(seconds));
    applyThreads(mThreads);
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

double Simulation::shearWaveSpeed2(const double* weights, double T) const
{
    const std::size_t K = mNumMaterials;
    auto muOf = [&](std::size_t i) { return T > 0 ? constituentMu(i, T) : mPureParameters[i].mu; }; // [Pa]
    if (mBlender) { // the blend's mu (the mass-fraction average, updateParameters) over its density
        double sum = 0, mu = 0, v = 0;
        for (std::size_t i = 0; i < K; ++i) sum += std::max(0.0, weights[i]);
        for (std::size_t i = 0; i < K; ++i) {
            const double a = std::max(0.0, weights[i]) / sum;
            mu += a * muOf(i);
            v += a / mDensities[i];
        }
        return mu * v;
    }
    double c2 = 0; // pure particles of the constituents with weight (Mixing::Labels draws one of them)
    for (std::size_t i = 0; i < K; ++i)
        if (weights[i] > 0) c2 = std::max(c2, muOf(i) / mDensities[i]);
    return c2;
}

double Simulation::stableDt(DtBound* bound) const
{
    double vmax = mStats.maxSpeed, jmax = std::max(1.0, mMaxJ);
    for (const Emitter& e : mEmitters) vmax = std::max(vmax, e.speed);
    double c = 0; // [m/s]
    if (mSettings.integrator == Integrator::Projection) {
        // Integrator::Projection: the volumetric stress is implicit, the explicit force is the deviatoric one
        // alone, whose waves are shear waves, c = sqrt(mu / rho) (docs/solver.md, "The projection integrator"):
        // the fastest of the particles' own (a mixture's blended mu over its density, kept by the particle update)
        // and of the sauce the emitters add
        double c2 = mMaxShearWave2; // [m^2/s^2]
        for (const Emitter& e : mEmitters)
            if (mTime < e.stop) c2 = std::max(c2, shearWaveSpeed2(e.mixture.data(), mHeatLaws ? e.temperature : 0));
        c = std::sqrt(c2);
    } else {
        // elastic wave speed c = sqrt((kappa (1 + J^2)/2 + 4 mu/3) / rho) at the largest J [m/s], docs/physics.md
        // "Time step", over the constituents
        for (std::size_t i = 0; i < mPureParameters.size(); ++i) {
            const EhbParams& q = mPureParameters[i];
            // heat with laws and the shear modulus rule: the stiffest, at the scene's lowest temperature (a law's
            // E >= 0: colder is stiffer)
            const double mu = mHeatLaws && mTemperatureLo < 1e30 ? constituentMu(i, mTemperatureLo) : q.mu; // [Pa]
            c = std::max(c, std::sqrt((0.5 * q.kappa * (1 + jmax * jmax) + 4.0 / 3.0 * mu) / mMaterials[i].density));
        }
    }
    // dt <= C dx / (c + max |v|)
    const double dtCfl = mSettings.cfl * mDomain.dx / (c + vmax); // [s]
    double dt = mSettings.dtMax;
    DtBound which = DtBound::DtMax;
    if (dtCfl < dt) dt = dtCfl, which = DtBound::Cfl;
    if (mTension) {
        // the capillary wave bound dt <= sqrt(<rho> dx^3 / (2 pi gamma)) (Brackbill, Kothe & Zemach 1992, eq. 61),
        // <rho> the mean of the two phases' densities: the sauce's and the air's, which the solver does not
        // carry (0), so <rho> = rho / 2; times the same C as the wave bound, with the scene's smallest density and
        // largest gamma (the shortest capillary wave). With rho itself (<rho> = rho) a resting drop blew up.
        const double rhoMean = 0.5 * mTensionRhoMin; // [kg/m^3]
        const double dtCap = mSettings.cfl * std::sqrt(rhoMean * mDomain.dx * mDomain.dx * mDomain.dx /
                                                       (2.0 * M_PI * mTensionGammaMax)); // [s]
        if (dtCap < dt) dt = dtCap, which = DtBound::Capillary;
    }
    // dt <= C / max_p |grad v_p| (Frobenius, of the last particle update): the return mapping's f = I + dt grad v
    // (eq. 39) then has every eigenvalue within C of 1, so det f > 0 while the velocity field changes little in a
    // step. The wave and advection bounds do not see grad v: a splash driven into a corner of two walls took
    // dt |grad v| from 0.3 to past 1 in a few substeps at the CFL bound, and a particle turned inside out (an
    // InstabilityError); smooth flows have |grad v| well under C / dt and never meet it, so their steps are as
    // before.
    if (mStats.maxGradV > 0) {
        const double dtDef = mSettings.cfl / mStats.maxGradV; // [s]
        if (dtDef < dt) dt = dtDef, which = DtBound::Deformation;
    }
    if (bound) *bound = which;
    return dt;
}

} // namespace mpm
} // namespace saucepan
