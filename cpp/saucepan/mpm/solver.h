/// @file solver.h
/// @brief The MPM solver: uGIMP shape functions (kernel.h, Bardenhagen & Kober 2004), APIC transfers (Jiang et al.
///        2015), the elastic Herschel-Bulkley model (ehb.h, Yue et al. 2015), per-particle mixing ratios with dynamic
///        mixing (eqs. 43-44 of Nagasawa et al. 2019) and blended parameters (blend.h), box walls, SDF colliders
///        (static or moving), fill volumes and nozzle emitters.
///
/// One substep reads top to bottom in Simulation::substep (solver.cpp): emit, sort into blocks, P2G, grid update,
/// G2P, particle update. The definitions are split by phase, one file each:
///   solver.cpp     construction and its checks, substep (the order of the phases), advance, the stable dt
///   particles.cpp  adding particles: addParticles, addFill, addEmitter and the nozzles' emission
///   transfer.cpp   stencils, the sort into 4-cell blocks and the reorder, P2G, and G2P (which only gathers)
///   grid.cpp       the grid update: gravity, colliders, nozzle bore, walls, eq. (43) normalisation
///   update.cpp     the particle update: advection, blended parameters, return mapping, stress, instability check
///   state.cpp      checkpoints, totals (mass, momentum, angular momentum), memory figures, the transfer round trip
/// P2G runs in 8 colours of 4-cell blocks, so no two threads write the same node and no atomics are needed; every
/// sum runs in a fixed order, so results are identical run to run and for any thread count.
///
/// The grid is sparse (docs/solver.md, "The grid's storage"): each substep allocates only the blocks of 4 x 4 x 4
/// nodes that particles reach (the blocks holding particles and their +1 neighbours, the active blocks), in a
/// slot each, so memory and time follow the sauce, not the domain. Nothing on the grid lives from one substep to
/// the next.
#pragma once

#include "../blend.h"
#include "../errors.h"
#include "../limits.h"
#include "ehb.h"
#include "kernel.h"
#include "sdf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <atomic>
#include <limits>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace saucepan {
namespace mpm {

/// @brief Raised when the simulation blows up (maps to Python's RuntimeError subclass InstabilityError).
class InstabilityError : public Error {
public:
    explicit InstabilityError(const std::string& m) : Error(m) {}
};

/// @brief Raised when a cancel flag stops advance() or a CancelToken stops addFill() (errors.h).
using saucepan::Cancelled;

/// @brief How a boundary treats the velocity of the grid nodes it covers.
enum class Boundary {
    Sticky,   ///< v = v_wall (no slip)
    Slip,     ///< normal relative velocity removed, tangential kept (less Coulomb friction)
    Separate, ///< like Slip but only while moving into the wall: material may leave it
    Periodic, ///< domain walls only: the opposite walls are the same (both must be periodic)
};

/// @brief What a solid is to the surface tension's volume fraction c (grid.cpp, wetSolids), and so the contact
/// angle the sauce makes with it (docs/solver.md, "Surface tension: wetting").
enum class Wetting {
    Air,     ///< c = 0 inside, as in air: the sauce's surface wraps along the solid, a non-wetting contact
    Neutral, ///< c inside mirrored from outside across the surface, shifted along it for a contact angle other
             ///< than 90 degrees: the surface meets the solid at the solid's contactAngle
    Wet,     ///< c = 1 inside, as in sauce: the sauce's surface runs into the solid's, a wetting contact
};

/// Wetting::Neutral without a contact angle: the mirrored fraction alone (docs/solver.md, "Wetting").
constexpr double kNoContactAngle = std::numeric_limits<double>::quiet_NaN();
/// Wetting::Neutral's contact angles [rad]: 20 to 160 degrees (the fraction's shift along the solid, 2 |d| cot theta,
/// stays within 11 cells; nearer 0 or 180 degrees Wetting::Wet or Wetting::Air is the contact).
constexpr double kMinContactAngle = 0.3490658503988659, kMaxContactAngle = 2.792526803190927;

/// @brief One wall of the domain box.
struct Wall {
    Boundary type = Boundary::Separate;  ///< how the wall treats the nodes on or beyond it
    double friction = 0.0;        ///< Coulomb friction coefficient [-]
    Vec3 velocity = Vec3::Zero(); ///< wall velocity [m/s] (moving plates, e.g. the rheometer)
    Wetting wetting = Wetting::Neutral; ///< surface tension only
    double contactAngle = kNoContactAngle; ///< Wetting::Neutral: the angle through the sauce it meets the wall at
                                           ///< [rad] (NaN: none, the mirror alone)
    double temperature = 0;       ///< Heat only: the wall's fixed temperature [K] (heatTransfer > 0)
    double heatTransfer = 0;      ///< Heat only: heat transfer coefficient to the sauce [W/(m^2 K)]; 0: insulated
};

/// @brief The box domain and its grid.
struct Domain {
    Vec3 lo = Vec3::Zero();                 ///< lower corner [m]
    Vec3 hi = Vec3::Ones();                 ///< upper corner [m]
    double dx = 0.05;                       ///< cell width [m]
    std::array<Wall, 6> walls{};            ///< -x, +x, -y, +y, -z, +z
    Vec3 gravity = Vec3(0, 0, -9.81);       ///< gravitational acceleration [m/s^2]
};

/// @brief How mixing ratios set each particle's parameters.
enum class Mixing {
    Blend,  ///< dynamic mixing ratios (eqs. 43-44, Nagasawa 2019) blended with the chosen model every substep
    Labels, ///< standard MPM: each particle is one pure constituent, no dynamic mixing (Fig. 1c)
};

/// @brief One constituent as the solver receives it, the C++ side of saucepan.materials.Material: Herschel-Bulkley
///        values as given (rheometer values unless Calibration::Paper; toModel converts them), density and moduli.
struct MaterialSpec {
    std::string name;         ///< the material's label, for messages
    HerschelBulkley measured; ///< simple-shear h [-], eta [Pa s^h], sigma_Y [Pa]
    double density = 1000;    ///< [kg/m^3]
    double kappa = 1e6;       ///< bulk modulus [Pa]
    double mu = 1e5;          ///< shear modulus [Pa]
    /// surface tension coefficient gamma [N/m], >= 0; 0: none (the continuum surface force of the grid update,
    /// grid.cpp, docs/solver.md "Surface tension"); a mixture's is the mass-fraction mean of its constituents'
    double surfaceTension = 0;
    /// Heat only (Settings::heat): thermal conductivity k [W/(m K)] and specific heat capacity c [J/(kg K)]
    double conductivity = 0.5;
    double specificHeat = 4000;
    /// Heat only: the temperature law of the rheology (heat.cpp, Simulation::shiftedMeasured): eta and sigma_Y
    /// times exp((E / R)(1/T - 1/T_ref)) with E = lawEa, lawEsigma [J/mol] (Arrhenius), h held; lawTref [K] is the
    /// temperature of the measured values; 0: no law (the rheology is the measured one at every temperature)
    double lawTref = 0;
    double lawEa = 0;
    double lawEsigma = 0;
};

/// @brief Temperature as state (docs/solver.md, "Temperature"): particles carry a temperature, heat conducts
///        through the sauce on the grid and passes to the air and to walls and colliders of a fixed temperature.
///        Off, nothing of it runs and the particles carry no temperature.
struct Heat {
    bool enabled = false;
    double airTemperature = 293.15; ///< [K]
    double airTransfer = 0;         ///< heat transfer coefficient to the air [W/(m^2 K)]; 0: the free surface insulates
    /// reuse a particle's parameters (temperature laws) while its temperature moves less than this [K]
    double temperatureTolerance = 0.01;
};

/// @brief How the volumetric part of the stress (the kappa term of eq. 40) is integrated (docs/solver.md).
enum class Integrator {
    Explicit,   ///< in the P2G force with the deviatoric part; dt bound by the bulk wave speed
    Projection, ///< backward Euler on the grid: a pressure Poisson (Helmholtz) solve after the grid update (pressure.cpp)
};

/// @brief Where the colliders' and the domain walls' conditions act (docs/solver.md, "Boundaries at the surface").
enum class BoundaryPosition {
    Nodes,   ///< at every node inside or on a solid: the no-slip surface lies up to a cell inside it
    Surface, ///< at the surface: a node inside one solid takes a ghost velocity mirrored from the sauce outside
};

/// @brief How the surface tension's force enters the momentum balance (docs/solver.md, "Surface tension").
enum class TensionForce {
    Csf,      ///< Brackbill's continuum surface force 2 c gamma kappa grad c~ on the nodes, either integrator
    Balanced, ///< Integrator::Projection: the traction of a pressure gamma kappa on the pressure solve's own
              ///< operator, with the cells' volume fraction from the nodes' c; a drop of one curvature is at rest
};

/// @brief Integrator::Explicit: which volume ratio J the bulk stress (the kappa term of eq. 40) sees.
enum class VolumeRatio {
    Cell,     ///< each substep's change of J averaged over the particles of a cell (F-bar, Coombs et al. 2018):
              ///< one volume constraint a cell, not eight, so nearly incompressible sauce does not lock
    Particle, ///< each particle's own J (every build before issue 29's item 4): locks at the paper's kappa
};

/// @brief The preconditioner of the projection's conjugate gradients (docs/solver.md, "The pressure solve").
enum class PressurePreconditioner {
    IncompleteCholesky, ///< IC(0) of the assembled cell matrix, in the cells' order: serial factorisation and
                        ///< triangular solves, so the same for any thread count
    Jacobi,             ///< the diagonal: cheapest per iteration, most iterations
};

/// @brief Raised when the pressure solve of Integrator::Projection does not converge (an InstabilityError, so that
///        a bake reports it the same way).
class PressureSolveError : public InstabilityError {
public:
    explicit PressureSolveError(const std::string& m) : InstabilityError(m) {}
};

/// @brief The solver's choices and numerical settings.
struct Settings {
    Integrator integrator = Integrator::Projection;  ///< how the volumetric stress is integrated
    Mixing mixing = Mixing::Blend;                   ///< blended dynamic mixing ratios, or pure labels
    blend::Model model = blend::Model::nonlinear();  ///< the blending model (Mixing::Blend)
    Calibration calibration = Calibration::Measured; ///< what the materials' Herschel-Bulkley values are
    double cfl = 0.5;              ///< safety factor C of dt <= C dx / (c + max|v|) [-]
    double dtMax = 1e-3;           ///< largest substep [s]
    double particleHalfWidth = 0.25; ///< uGIMP box half-width l_p / dx [-] (Table 2: box width dx/2)
    double moduliScale = 1.0;      ///< factor on every kappa and mu [-]
    double maxSpeed = 100.0;       ///< speeds above this [m/s] count as an instability
    double mixTolerance = 1e-5;    ///< reuse a particle's blended parameters while its ratios move less than this [-]
    std::uint64_t seed = 1;        ///< seed of jitter and labels
    /// > 0: every constituent's shear modulus follows the rule mu = (sigma_Y + eta rate^h) / elasticStrain [Pa],
    /// its flow stress at referenceRate (the materials' h, eta, sigma_Y as given) over the elastic strain allowed
    /// there, instead of its mu times moduliScale (docs/solver.md, "Shear modulus by a rule"); 0: off
    double elasticStrain = 0.02; ///< [-]
    double referenceRate = 10.0; ///< the shear rate of the elasticStrain rule [1/s]
    double pressureTolerance = 1e-6; ///< Integrator::Projection: CG stops at ||r|| <= this ||b|| (2-norms) [-]
    int pressureMaxIterations = 500; ///< Integrator::Projection: CG iterations before PressureSolveError
    /// Integrator::Projection: the CG's preconditioner
    PressurePreconditioner pressurePreconditioner = PressurePreconditioner::IncompleteCholesky;
    /// Integrator::Explicit: the volume ratio of the bulk stress (the projection's is the cell's already)
    VolumeRatio volumeRatio = VolumeRatio::Cell;
    /// where the boundary conditions act: at the nodes in the solids, or at their surfaces (ghost velocities)
    BoundaryPosition boundaryPosition = BoundaryPosition::Nodes;
    /// the form of the surface tension's force (Balanced needs Integrator::Projection)
    TensionForce tensionForce = TensionForce::Csf;
    Heat heat; ///< temperature as state (off by default)
};

/// @brief A collider: an SDF in its local frame, moved by a rigid motion; the boundary uses its velocity.
struct Collider {
    std::shared_ptr<const Sdf> sdf; ///< the solid, negative inside, in its local frame [m]
    RigidMotion motion;             ///< local frame to world over time
    Boundary type = Boundary::Slip; ///< not Boundary::Periodic
    double friction = 0.0; ///< Coulomb friction coefficient [-]
    Wetting wetting = Wetting::Neutral; ///< surface tension only
    double contactAngle = kNoContactAngle; ///< Wetting::Neutral: the angle through the sauce it meets the solid
                                           ///< at [rad] (NaN: none, the mirror alone)
    double temperature = 0;  ///< Heat only: the solid's fixed temperature [K] (heatTransfer > 0)
    double heatTransfer = 0; ///< Heat only: heat transfer coefficient to the sauce [W/(m^2 K)]; 0: insulated
};

/// @brief A nozzle: a disk of @a radius at @a center injecting along @a direction at @a speed, from start to stop.
struct Emitter {
    Vec3 center = Vec3::Zero();          ///< [m]
    Vec3 direction = Vec3(0, 0, -1);     ///< unit flow direction
    double radius = 0.005;               ///< [m]
    double speed = 0.1;                  ///< [m/s]
    double start = 0.0, stop = 1e30;     ///< [s]
    std::vector<double> mixture;         ///< mass weights per constituent
    double jitter = 1.0;                 ///< random offset of each particle in its lattice cell, per axis, as a
                                         ///< fraction of the particle spacing dx/2 [-] (1: anywhere in the cell)
    double temperature = 0;              ///< Heat only: the emitted sauce's temperature [K]
    std::int64_t layersEmitted = 0;      ///< emission state: layers placed so far
};

namespace internal {
/// A collider posed where the material will be after a substep, with its world bounds and rigid velocity. The
/// grid update (at the nodes, grid.cpp), the particles' push-out (update.cpp) and colliderDistances ask it the
/// same questions through the members below.
struct PosedCollider {
    const Collider* collider;
    Quat R, Rinv;        ///< rotation local -> world and back
    Vec3 T;              ///< translation [m]
    Vec3 v, omega;       ///< linear [m/s] and angular [rad/s] velocity
    Vec3 lo, hi;         ///< world bounds of the inside [m] (infinite for unbounded SDFs, e.g. planes)

    /// Whether world point @a x [m] lies within the world bounds grown by @a margin [m] on every side (outside
    /// them it is outside the solid, by more than @a margin along some axis).
    bool mayHold(const Vec3& x, double margin) const
    {
        return !((x.array() < lo.array() - margin).any() || (x.array() > hi.array() + margin).any());
    }
    /// World point @a x [m] in the collider's local frame [m], where its SDF is defined.
    Vec3 toLocal(const Vec3& x) const { return Rinv * (x - T); }
    /// The SDF's gradient at local point @a local [m], turned into the world frame [-] (the outward normal where
    /// |grad phi| = 1).
    Vec3 worldGradient(const Vec3& local) const { return R * collider->sdf->gradient(local); }
    /// The collider's rigid velocity at world point @a x [m]: v + omega x (x - T) [m/s].
    Vec3 velocityAt(const Vec3& x) const { return v + omega.cross(x - T); }
};
/// @a c at its pose at time @a tPose [s], moving with its velocity at @a tVelocity [s].
PosedCollider poseCollider(const Collider& c, double tPose, double tVelocity);
/// Sizes the grid array @a a to @a n entries, whose values are to be set anew (p2g clears them): it keeps its
/// buffer while n is between half and all of its capacity, else takes a new one of n + n/4 (no copy of the old
/// values), so that a growing sauce reallocates now and then and a shrinking one gives the memory back.
template <typename T> void fitGrid(std::vector<T>& a, std::size_t n)
{
    if (n > a.capacity() || 2 * n < a.capacity()) {
        std::vector<T>().swap(a);
        a.reserve(n + n / 4);
    }
    a.resize(n);
}
/// Coulomb friction: the tangential velocity @a tangential [m/s] relative to a wall, slowed by @a drop [m/s] (the
/// friction coefficient times the normal speed the wall takes), to rest if it is slower than that.
inline Vec3 coulomb(const Vec3& tangential, double drop)
{
    const double vt = tangential.norm();
    return vt > drop ? Vec3(tangential * (1 - drop / vt)) : Vec3::Zero();
}
} // namespace internal

/// @brief Which bound of Simulation::stableDt set a substep (docs/solver.md, "Time step", "Surface tension").
enum class DtBound {
    None,      ///< no substep taken yet (or since loadState)
    DtMax,     ///< Settings::dtMax
    Cfl,       ///< C dx / (c + max |v|): the wave speed (shear with "projection", elastic with "explicit") and advection
    Capillary, ///< C sqrt(rho dx^3 / (2 pi gamma)), Brackbill, Kothe & Zemach 1992 eq. (61)
    Deformation, ///< C / max |grad v|: no particle's deformation update f = I + dt grad v turned inside out
    Limit,     ///< the caller's limit (advance() landing on its target time)
};
/// @brief The name of @a b as the bindings report it: "", "dt_max", "cfl", "capillary", "deformation", "limit".
const char* dtBoundName(DtBound b);

/// @brief Per-substep statistics, part of the state (saveState).
struct StepStats {
    std::int64_t substeps = 0; ///< substeps taken since the start
    double lastDt = 0;    ///< [s]
    double maxSpeed = 0;  ///< [m/s]
    int team = 0;         ///< threads that ran the last particle update (OpenMP team size; 1 without OpenMP)
    /// of the substeps since the start, how many each stability bound of stableDt set: DtMax, Cfl, Capillary,
    /// Deformation (in that order; their sum is substeps). A substep cut short by the caller's limit (advance()
    /// landing on its time) counts under the bound it was cut from: the limit is the frame's end, not a bound on
    /// stability.
    std::int64_t boundSubsteps[4] = {0, 0, 0, 0};
    double maxGradV = 0; ///< the largest |grad v_p| (Frobenius) of the last particle update [1/s]
    /// The count of @a b, one of DtMax, Cfl, Capillary, Deformation (0 for None and Limit, which are not counted).
    std::int64_t substepsSetBy(DtBound b) const
    {
        const int i = static_cast<int>(b) - static_cast<int>(DtBound::DtMax);
        return i >= 0 && i < 4 ? boundSubsteps[i] : 0;
    }
};

/// @brief The MPM simulation of one scene: particles, grid, colliders and nozzles (the file comment has the phases).
class Simulation {
public:
    /// @brief Checks @a domain, @a materials (1 to kMaxConstituents) and @a settings (DomainError naming the field),
    ///        converts the materials to model space (toModel) and sizes the grid.
    Simulation(const Domain& domain, std::vector<MaterialSpec> materials, const Settings& settings);

    /// @brief Fill the inside of @a sdf (local frame posed by @a R, @a T) with 8 jittered particles per cell.
    /// @param mixture mass weights per constituent; @param velocity initial velocity [m/s]
    /// @param jitter random offset per axis, in particle spacings (dx/2) [-]
    /// @param cancel polled once per layer of seeds (throws Cancelled; the particles seeded so far stay, so a
    ///        cancelled build is to be thrown away)
    /// @return the number of particles added
    /// @param temperature Heat only: the particles' temperature [K]
    std::size_t addFill(const Sdf& sdf, const Quat& R, const Vec3& T, const std::vector<double>& mixture,
                        const Vec3& velocity, double jitter = 0.5, const CancelToken* cancel = nullptr,
                        double temperature = 0);
    /// @brief Add @a n particles at positions @a x [m] (n by 3), velocities @a v [m/s] (n by 3) and mixtures
    ///        @a alpha (n by K mass weights, normalised per particle), all row major; Heat only: temperatures
    ///        @a temperature [K] (n values; null: Heat::airTemperature).
    void addParticles(const double* x, const double* v, const double* alpha, std::size_t n,
                      const double* temperature = nullptr);
    /// @brief Add a collider; the grid update applies it from the next substep on.
    void addCollider(Collider c)
    {
        if (!(c.heatTransfer >= 0 && std::isfinite(c.heatTransfer)))
            throw DomainError("collider: heat_transfer must be finite and >= 0 [W/(m^2 K)]");
        if (c.heatTransfer > 0 && !(c.temperature > 0 && std::isfinite(c.temperature)))
            throw DomainError("collider: a collider with heat_transfer needs a temperature above 0 K");
        if (c.heatTransfer > 0)
            mTemperatureLo = std::min(mTemperatureLo, c.temperature),
            mTemperatureHi = std::max(mTemperatureHi, c.temperature);
        mColliders.push_back(std::move(c));
    }
    /// @brief Add a nozzle (checked: K weights, radius and speed > 0, a direction); it emits from the next substep.
    void addEmitter(Emitter e);

    /// @brief Advance by @a seconds [s] in adaptive substeps; polls @a cancel between substeps (throws Cancelled).
    void advance(double seconds, const std::atomic<bool>* cancel = nullptr);
    /// @brief One substep of at most @a dtLimit [s]; returns the dt taken [s].
    double substep(double dtLimit);
    /// @brief The substep the CFL and wave-speed bounds (and with surface tension the capillary one) allow now [s];
    ///        @a bound, if given, is set to the bound that sets it.
    double stableDt(DtBound* bound = nullptr) const;
    /// @brief The bound that set the last substep (DtBound::None before the first and after loadState: it is not
    ///        part of the state).
    DtBound lastDtBound() const { return mLastDtBound; }
    /// @brief Whether any constituent has a surface tension gamma > 0 (the grid update then applies the CSF force).
    bool hasSurfaceTension() const { return mTension; }
    /// @brief Surface tension gamma_p [N/m] of particle @a p: with blending the mass-fraction mean of its dynamic
    ///        mixture's constituents' gamma, otherwise its pure constituent's (the largest initial ratio, as params).
    double particleSurfaceTension(std::size_t p) const;
    /// @brief Whether temperature is state (Settings::heat.enabled): particles carry one, heat conducts.
    bool hasHeat() const { return mHeatOn; }
    /// @brief Heat only: the particles' temperatures T_p [K] (empty without heat).
    std::vector<double>& temperatures() { return mTemperature; }
    /// @brief Specific heat capacity c_p [J/(kg K)] of particle @a p: the mass-fraction mean of its initial mixture's.
    double particleSpecificHeat(std::size_t p) const;
    /// @brief Thermal conductivity k_p [W/(m K)] of particle @a p: the volume-fraction mean of its initial mixture's.
    double particleConductivity(std::size_t p) const;
    /// @brief Heat only: the total heat sum_p m_p c_p T_p [J] (0 without heat).
    double totalHeat() const;
    /// @brief Heat only: the conduction's own step bound dt_c [s] (heat.cpp); a longer substep conducts in
    ///        ceil(dt / dt_c) steps.
    double conductionDt() const;
    /// @brief Measured Herschel-Bulkley values of constituent @a i at temperature @a T [K] by its temperature law
    ///        (MaterialSpec::lawTref; without one, the measured values).
    HerschelBulkley shiftedMeasured(std::size_t i, double T) const;
    /// @brief Heat only: constituent @a i's shear modulus [Pa] at temperature @a T [K]: with Settings::elasticStrain's
    ///        rule and a temperature law, the rule's at the shifted flow stress; otherwise its own.
    double constituentMu(std::size_t i, double T) const;
    /// @brief mu / rho [m^2/s^2] of the sauce made from constituent @a weights (mass weights, one per constituent):
    ///        blended as updateParameters blends a particle's, or with labels (or one constituent) the fastest of the
    ///        pure constituents with weight.
    ///        Heat with temperature laws: at temperature @a T [K] (0: the measured one), constituentMu.
    double shearWaveSpeed2(const double* weights, double T = 0) const;
    /// @brief mu_p / rho_p [m^2/s^2] of particle @a p: its (blended) shear modulus over its density m_p / V0.
    double particleShearWave2(std::size_t p) const { return params(p).mu * (mV0 / mass(p)); }
    /// @brief Integrator::Projection: the pressure [Pa] (positive in compression) of the last solve in the cell
    ///        holding each of the @a n points @a x [m]; 0 outside the cells that held particles (and always 0 for
    ///        Integrator::Explicit).
    std::vector<double> pressureAt(const double* x, std::size_t n) const;
    /// @brief Integrator::Projection: CG iterations of the last pressure solve (0 for Integrator::Explicit).
    int lastPressureIterations() const { return mPressureIterations; }
    /// @brief Integrator::Projection: CG iterations of every pressure solve so far (a benchmark's figure).
    long long pressureIterationsTotal() const { return mPressureIterationsTotal; }
    /// @brief Integrator::Projection: wall seconds spent in the pressure solves so far [s] (a benchmark's figure; it
    ///        steers nothing, so results stay deterministic).
    double pressureSeconds() const { return mPressureSeconds; }
    /// @brief Integrator::Projection: the cells of the last pressure solve (those holding particles).
    std::size_t lastPressureCells() const { return mPCells.size(); }

    // --- state ---------------------------------------------------------------------------------------------------
    double time() const { return mTime; } ///< [s]
    std::size_t numParticles() const { return mPositions.size(); }
    std::size_t numMaterials() const { return mMaterials.size(); }
    const StepStats& stats() const { return mStats; }
    /// @brief Threads for this simulation's parallel loops, 0 for OpenMP's default. Applied by advance() and
    ///        substep() on the thread that calls them (OpenMP's setting is per thread), so a bake that advances in a
    ///        worker thread gets it too.
    void setThreads(int n);
    int threads() const { return mThreads; }
    const Domain& domain() const { return mDomain; }
    const Settings& settings() const { return mSettings; }
    const std::vector<MaterialSpec>& materials() const { return mMaterials; }

    /// @brief Persistent particle ids (the order of the arrays changes: they are sorted by grid block now and then).
    std::vector<std::uint64_t>& ids() { return mIds; }
    std::vector<Vec3>& positions() { return mPositions; }            ///< [m]
    std::vector<Vec3>& velocities() { return mVelocities; }          ///< [m/s]
    std::vector<float>& mixture() { return mMixture; }               ///< initial mixing ratios, N by K [-]
    std::vector<float>& dynamicMixture() { return mDynamicMixture; } ///< dynamic mixing ratios (eq. 44), N by K [-]
    std::vector<double>& J() { return mJ; }                          ///< det F [-]
    std::vector<Mat3>& affine() { return mAffine; }                  ///< APIC B_p [m^2/s]
    /// @brief Mass m_p [kg] of particle @a p: its initial volume V0 times the density of its initial mixture
    ///        (volume-additive, blend::specificVolume); computed, not stored, as it never changes.
    double mass(std::size_t p) const
    {
        if (mNumMaterials == 1) return mPureMass;
        const float* alpha = &mMixture[p * mNumMaterials];
        double v = 0; // specific volume [m^3/kg]: blend::specificVolume's sum, in the same order
        for (std::size_t i = 0; i < mNumMaterials; ++i) v += static_cast<double>(alpha[i]) / mDensities[i];
        return mV0 / v;
    }
    double initialVolume() const { return mV0; } ///< V0 of every particle, (dx/2)^3 [m^3]
    /// @brief Model-space parameters of particle @a p: with blending (Mixing::Blend, 2 or more constituents) its
    ///        blended ones, stored as float; otherwise those of its pure constituent (the largest initial ratio),
    ///        looked up, not stored.
    EhbParams params(std::size_t p) const;

    /// @brief Kirchhoff stress tau_p [Pa] of particle @a p, the one P2G applies, from its state (not stored: it is
    ///        a function of J_p, b̄^e_p and the particle's parameters): eq. (40) with "explicit"; its deviatoric part
    ///        mu dev(b̄^e) with "projection", whose pressure solve gives the volumetric part (pressure_at).
    Mat3 stress(std::size_t p) const;
    /// @brief Cauchy stress sigma = tau / J of particle @a p [Pa].
    Mat3 cauchy(std::size_t p) const { return stress(p) / mJ[p]; }
    double totalMass() const;                   ///< [kg]
    Vec3 totalMomentum() const;                 ///< [kg m/s]
    Vec3 totalAngularMomentum() const;          ///< about the origin, including the APIC affine part [kg m^2/s]
    /// The signed distance [m] (negative inside) of each of the @a n points @a x [m] to each collider, posed at the
    /// current time: row-major n by numColliders(). For tests and diagnostics (is any sauce inside a solid?).
    std::vector<double> colliderDistances(const double* x, std::size_t n) const;
    std::size_t numColliders() const { return mColliders.size(); }

    /// @brief The whole evolving state (time, statistics, generator, emitters, every particle array) as bytes.
    ///        A Simulation built from the same scene that loads it continues exactly as this one would: the
    ///        bake's checkpoints (resume after a crash writes the same frames). @a cancel is polled between the
    ///        particle arrays (throws Cancelled).
    std::string saveState(const CancelToken* cancel = nullptr) const;
    /// @brief Restore what saveState() wrote; throws DomainError if it is not a state of this scene's shape
    ///        (constituents, emitters) or is truncated.
    void loadState(const std::string& bytes);

    /// @brief Bytes held per particle (particle arrays only).
    std::size_t bytesPerParticle() const;
    /// @brief Bytes the grid holds now: the node arrays of the active blocks as allocated (with up to 1/4 more room,
    ///        internal::fitGrid), the block lists and the pressure solve's slots; 0 before the first substep.
    std::size_t gridBytes() const;

    // --- exposed for tests: a single transfer without time integration -------------------------------------------
    /// @brief P2G then G2P with dt = 0 and no forces or boundaries: what conservation tests check.
    void transferRoundTrip();
    /// @brief Grid mass [kg], momentum [kg m/s] and angular momentum about the origin [kg m^2/s] after
    ///        transferRoundTrip (node velocities, not momenta, held then).
    void gridTotals(double& mass, Vec3& momentum, Vec3& angular) const;

private:
    /// What the update of one particle reports to the substep's checks.
    struct ParticleCheck {
        double speed; ///< |v_p| [m/s]
        double J;     ///< det F after the step [-]
        bool stable;  ///< not inverted, finite, and no faster than Settings::maxSpeed
        double wave2; ///< Integrator::Projection: mu_p / rho_p after the step (particleShearWave2) [m^2/s^2]
    };

    // solver.cpp
    /// Whether the grid carries the node arrays of eq. (43) (mMixingNodes): with Mixing::Blend and 2 or more
    /// constituents. The node arrays themselves are sized each substep, to the active blocks (findActiveBlocks).
    void chooseMixingNodes();
    /// G2P and the particle update in one parallel loop (each particle right after its gather), then checkStability.
    void g2pAndUpdate(double dt);

    // particles.cpp
    /// One particle from mass @a weights (K values, sum > 0); sets its mass from the mixture's density. Heat only:
    /// at @a temperature [K] (0: Heat::airTemperature).
    void appendParticle(const Vec3& x, const Vec3& v, const double* weights, double temperature = 0);
    /// The nozzles' layers that are due at time @a t [s].
    void emit(double t);

    // transfer.cpp
    /// The uGIMP stencil of particle @a p at its current position, with the grid's storage indices (through its
    /// block's mNeighbourBase: valid after sortIntoBlocks until the particle moves). Inlined into P2G and G2P
    /// (transfer.cpp), which then drop what they do not use.
    inline void stencilOf(std::size_t p, Stencil& s) const;
    /// The occupied blocks (mOccupied) and each particle's (mParticleBlock), a counting sort over them (mBlockOrder,
    /// mBlockStart), then findActiveBlocks; with @a reorder, every 8th substep or after emission, reorderParticles.
    /// O(particles + occupied blocks log occupied blocks): nothing here visits the domain's empty blocks.
    void sortIntoBlocks(bool reorder);
    /// mActiveBlocks: the blocks whose nodes particles reach, one slot each; mNeighbourBase; sizes the node arrays
    void findActiveBlocks();
    /// The storage index of storage node (@a g[0], @a g[1], @a g[2]), which must lie in occupied block @a occupied
    /// (an index into mOccupied) or one of its +1 neighbours (throws Error otherwise).
    std::size_t nodeNear(std::uint32_t occupied, const int g[3]) const;
    void reorderParticles(); ///< apply mBlockOrder to every particle array (locality); mBlockOrder becomes identity
    /// Clears the active nodes, then scatters mass, APIC momentum, with @a withForces the stress impulse over @a dt
    /// [s], and the sums of eq. (43).
    void p2g(double dt, bool withForces);
    /// P2G's scatter of the particles of occupied block @a b. @a KC is the constituent count of the sums of eq.
    /// (43) as a constant, so the compiler unrolls their loops and drops the branch: 0 without them (one
    /// constituent, or Mixing::Labels), 2 or 3, or kAnyK for mNumMaterials. Every KC gives the same sums.
    /// @a TS: 0 no surface tension; 1 the node volumes for it (one gamma for the scene); 2 also sum_p V_p w_ip gamma_p
    /// (mNodeGamma: the constituents' gamma differ).
    template <std::size_t KC, int TS> void p2gBlock(std::uint32_t b, double dt, bool withForces);
    /// p2gBlock with @a KC chosen from the constituent count (as in p2g), for surface tension mode @a TS
    template <int TS> void p2gBlockAnyK(std::uint32_t b, double dt, bool withForces);
    /// Gathers v_p, B_p and the dynamic mixing ratios of eq. (44) for particle @a p; returns grad v_p [1/s].
    Mat3 g2p(std::size_t p);
    template <std::size_t KC> Mat3 g2pOf(std::size_t p); ///< g2p, with @a KC as in p2gBlock
    static constexpr std::size_t kAnyK = ~std::size_t(0); ///< KC for a constituent count known at run time

    // heat.cpp
    /// The substep's temperature update over @a dt [s] (heat.cpp's file comment): after the grid update, before G2P.
    void heatStep(double dt);
    /// fn(p) for every particle, by the colours of P2G's blocks (transfer.cpp), so that scatters need no atomics.
    template <typename Fn> void forOccupiedByColour(Fn&& fn);
    /// fn(b) for every occupied block b (an index into mOccupied) in 8 colours of blocks two apart, each colour's in
    /// parallel and in key order (stencil_of.h): a particle of block b writes nodes of b and its +1 neighbours only,
    /// so no two threads write the same node, and each node's sum runs in one order for any thread count.
    template <typename Fn> void forBlocksByColour(Fn&& fn);
    /// The free surface's area at each node [m^2] (heat.cpp), from mNodeHeatVolume and the solids.
    void freeSurfaceArea(std::vector<double>& area);
    /// The solids' volume fraction at @a x [m]: clamp(1/2 - phi / dx, 0, 1) of the nearest wall or collider [-].
    double solidFraction(const Vec3& x) const;

    // grid.cpp
    /// Momentum to velocity, gravity over @a dt [s], colliders, nozzle bores, walls, eq. (43) normalisation.
    void gridUpdate(double dt);
    /// The continuum surface force (Brackbill, Kothe & Zemach 1992) from the nodes' volume fraction: each node's
    /// velocity change over @a dt [s] in mTensionDv (grid.cpp, docs/solver.md "Surface tension"); gridUpdate adds
    /// it before the boundary conditions (and so before the pressure solve).
    void surfaceTensionImpulse(double dt);
    /// TensionForce::Balanced: the traction of the nodes' pressure gamma kappa (mTensionPressure) on the pressure
    /// solve's operator, added to v* before the solve (pressure.cpp; the arguments are project()'s cell corners,
    /// node cells, node inverse masses [1/kg] and corner gradients [1/m])
    void applyBalancedTension(double dt, const std::vector<int>& corner, const std::vector<int>& adjacent,
                              const std::vector<double>& invMass, const Vec3* grad);
    /// Surface tension: the bodies of sauce on the grid (mTensionBody, mTensionBodyFree) from the active slots
    /// that hold mass and the conditions gridUpdate applied (mSlotSolid); for "csf", each free body's net impulse
    /// of the force taken off all its nodes (grid.cpp, docs/solver.md "Momentum").
    void tensionBodies();
    /// Surface tension: the net impulse over each free body (tensionBodies) taken off all the body's nodes as one
    /// velocity change (grid.cpp); @a perNode holds each node's impulse [N s], or with @a velocityChange its
    /// velocity change dv [m/s], whose impulse is m dv.
    void removeNetImpulse(const std::vector<Vec3>& perNode, bool velocityChange);
    /// Whether a collider or a domain wall has a Wetting other than Air (surface tension: wetSolids acts).
    bool wettingSolids() const;
    /// Surface tension: the volume fraction @a c [-] inside the solids of a wetting other than Air, from the posed
    /// colliders (mPosedColliders) and the walls (Wetting).
    void wetSolids(std::vector<double>& c);
    /// One boundary condition on node velocity @a v [m/s]: wall normal @a n, wall velocity @a vWall [m/s].
    void applyBoundary(Vec3& v, const Vec3& n, const Vec3& vWall, Boundary type, double friction) const;
    /// The inward unit normal of the domain wall on axis @a a (0 x, 1 y, 2 z), @a side 0 (low) or 1 (high): the
    /// normal of its condition at the nodes (gridUpdate) and at the particles (pushOut).
    static Vec3 wallNormal(int a, int side)
    {
        Vec3 n = Vec3::Zero();
        n[a] = side ? -1 : 1;
        return n;
    }
    /// BoundaryPosition::Surface: each ghost's sample stencil and mode, and the shares of their mass and momentum
    /// the nodes around their samples take (mGhostShares), before the node velocities are solved.
    void ghostCoupling(double dt);
    /// BoundaryPosition::Surface: the velocities of the nodes of mGhostShares from the extended basis' consistent
    /// mass (their own lumped mass plus sum_g m_g C_g^T C_g, which couples the nodes of one sample), by conjugate
    /// gradients preconditioned with its row-sum lumping (GhostShare::mass), into GhostShare::velocity.
    void solveGhostCoupled(double dt);
    /// BoundaryPosition::Surface: the ghost nodes' velocities from the nodes outside the solids (after gridUpdate,
    /// and again after the pressure correction).
    void extrapolateGhosts();
    /// The storage index of logical node @a l (periodic axes wrap), or kNoNode if its block is not active.
    std::size_t nodeAt(const int l[3]) const;
    static constexpr std::size_t kNoNode = ~std::size_t(0);

    // pressure.cpp (Integrator::Projection)
    /// The pressure solve after gridUpdate over @a dt [s]: builds the system on the cells that hold particles,
    /// solves it by preconditioned CG (Settings::pressurePreconditioner) and corrects the node velocities (throws
    /// PressureSolveError).
    void project(double dt);
    /// The cells that hold particles: mPCells (in the order of their first particle), mCellBlock, mParticleCell,
    /// mCellSlot. Positions as at the substep's start (after sortIntoBlocks); both integrators use it.
    void assignCells();
    /// Which logical cell (x, y, z) holds the point @a x [m] (clamped into the domain), as a linear index.
    std::size_t cellOf(const Vec3& x) const;
    /// The storage node coordinates @a g of corner @a k (x high if k & 1, y if k & 2, z if k & 4) of logical cell
    /// @a c (a linear index, as cellOf gives).
    void cellCorner(std::size_t c, int k, int g[3]) const;

    // update.cpp
    /// Advects particle @a p (and puts it back out of any collider or wall it entered, pushOut), blends its
    /// parameters and runs the return mapping with @a gradV [1/s] over @a dt [s] (the stress follows from the
    /// state: stress()).
    ParticleCheck updateParticle(std::size_t p, const Mat3& gradV, double dt);
    /// A particle at @a x [m] with velocity @a v [m/s] that ended a substep inside a collider goes back to the
    /// nearest point of its surface and takes its boundary condition there (applyBoundary: sticky takes the
    /// collider's velocity, slip and separate lose the velocity into it and keep friction); one outside a
    /// non-periodic domain wall likewise.
    void pushOut(Vec3& x, Vec3& v) const;
    /// Integrator::Explicit with VolumeRatio::Cell, after every particle's update: each particle's J becomes its
    /// start-of-substep J times its cell's mean change (F-bar); returns the largest J after it.
    double averageDilatation();
    /// Keeps the statistics stableDt() reads; throws InstabilityError if any particle was unstable.
    void checkStability(double dt, double maxSpeed, double maxJ, long long unstable);
    /// Parameters of particle @a p: its pure constituent, or the blend of its dynamic ratios (reused while they
    /// move less than Settings::mixTolerance).
    void updateParameters(std::size_t p);

    static constexpr const char* kAxisNames[3] = {"x", "y", "z"}; // for messages

    /// fn(i, j, k, index) over the nodes of the active block in @a slot that lie in the domain's storage (storage
    /// node coordinates i, j, k; index = slot * 64 + local index)
    template <typename Fn> void forBlockNodes(std::size_t slot, Fn&& fn) const;
    /// The block coordinates of the block with linear index @a key (x fastest).
    void blockCoords(std::uint32_t key, int b[3]) const
    {
        b[0] = static_cast<int>(key % static_cast<std::uint32_t>(mNumBlocks[0]));
        const std::uint32_t yz = key / static_cast<std::uint32_t>(mNumBlocks[0]);
        b[1] = static_cast<int>(yz % static_cast<std::uint32_t>(mNumBlocks[1]));
        b[2] = static_cast<int>(yz / static_cast<std::uint32_t>(mNumBlocks[1]));
    }
    /// Calls fn(array, width) for every per-particle array (std::vector, width values per particle), in checkpoint
    /// order: the one list that reorderParticles, saveState, loadState and bytesPerParticle share. A new particle
    /// array goes here and into appendParticle. @a self is *this, const or not.
    template <typename Self, typename Fn> static void forEachParticleArray(Self& self, Fn&& fn);

    Domain mDomain;
    std::vector<MaterialSpec> mMaterials;
    Settings mSettings;
    KernelScale mKernel{0.25, 1.0}; // the uGIMP constants of this grid (set by the constructor)
    std::unique_ptr<blend::Blender> mBlender;   // null unless blending (Mixing::Blend and 2 or more constituents)
    std::vector<EhbParams> mPureParameters;     // model-space parameters of each pure constituent
    std::vector<Collider> mColliders;
    std::vector<internal::PosedCollider> mPosedColliders; // at the end of the current substep (gridUpdate sets them)
    std::vector<Emitter> mEmitters;

    double mTime = 0;                           // [s]
    double mMaxJ = 1.0;                         // largest J of the last substep (for the wave speed) [-]
    // Integrator::Projection: the largest particleShearWave2 of the particles there are [m^2/s^2], for stableDt:
    // the particle update's maximum, raised by each particle added since (appendParticle), recomputed by loadState
    double mMaxShearWave2 = 0.0;
    StepStats mStats;
    DtBound mLastDtBound = DtBound::None;       // the bound of the last substep (not part of the state)
    // surface tension (grid.cpp): whether any constituent has gamma > 0; whether their gammas differ (then the nodes
    // carry sum_p V_p w_ip gamma_p); the scene's largest gamma [N/m] and smallest density [kg/m^3] for stableDt
    bool mTension = false;
    bool mTensionPerParticle = false;
    double mTensionGammaMax = 0;
    double mTensionRhoMin = 0;
    int mThreads = 0;                           // setThreads(); 0: OpenMP's default
    std::uint64_t mRandomState;                 // splitmix64 state: jitter of fills, picks of Mixing::Labels
    std::size_t mNumMaterials;                  // constituents K
    double mV0 = 0;                             // every particle's initial volume, 8 per cell: (dx/2)^3 [m^3]
    double mDensities[kMaxConstituents] = {};   // rho_i of each constituent [kg/m^3], for mass()
    double mPureMass = 0;                       // mass() with one constituent: V0 / (1 / rho_0) [kg]

    // particles (structure of arrays; the mixtures are N by K)
    std::vector<std::uint64_t> mIds;            // persistent ids
    std::uint64_t mNextId = 0;
    std::size_t mSortedCount = 0;               // particle count at the last reorder
    std::vector<Vec3> mPositions;               // x_p [m]
    std::vector<Vec3> mVelocities;              // v_p [m/s]
    std::vector<Mat3> mAffine;                  // APIC B_p [m^2/s]
    std::vector<Sym3> mElasticB;                // b̄^e, volume-preserving elastic left Cauchy-Green tensor [-]
    std::vector<double> mJ;                     // det F [-]
    std::vector<double> mExcessStress;          // ||s|| - sqrt(2/3) sigma_Y after the last plastic step [Pa]
    std::vector<float> mMixture;                // initial mixing ratios alpha_p [-]
    std::vector<float> mDynamicMixture;         // dynamic mixing ratios of eq. (44) [-]
    std::vector<float> mBlendedMixture;         // the dynamic ratios mParameters were last blended at (-1: never)
    /// A blended particle's model-space parameters as stored (5 floats, 20 bytes; the solver computes in double).
    struct StoredParams {
        float kappa, mu, sigmaY, eta, h;
    };
    std::vector<StoredParams> mParameters;      // mPerParticleParams only: per particle; params() reads them
    // heat (heat.cpp): whether it runs; whether a constituent has a temperature law (then every particle's
    // parameters are its own, mPerParticleParams); the particles' temperatures [K] and those their parameters were
    // last computed at (-1: never) [K]
    bool mHeatOn = false;
    bool mHeatLaws = false;
    bool mPerParticleParams = false;            // mBlender or mHeatLaws: params() reads mParameters
    std::vector<double> mTemperature;
    std::vector<float> mParamsTemperature;
    std::vector<double> mNodeHeatCapacity;      // C_i = sum_p w_ip m_p c_p [J/K]
    std::vector<double> mNodeTemperature;       // T_i [K]
    std::vector<double> mNodeHeatVolume;        // sum_p w_ip V_p [m^3]
    std::vector<double> mNodeHeatRate;          // Q_i [W]
    std::vector<double> mNodeHeatChange;        // the substep's change of T_i [K]
    std::vector<double> mNodeFraction;          // the free surface's c at the nodes (freeSurfaceArea) [-]
    std::vector<double> mNodeConductance;       // the air's and the solids' conductance G_i at the nodes [W/K]
    std::vector<double> mNodeExchangeHeat;      // G_i T_e,i [W]
    std::vector<double> mNodeExchange;          // the exchange's change of T_i over a conduction step [K]
    // the range of every temperature the scene has given (particles added, air, walls, colliders) [K]: the maximum
    // principle's bounds, which heatStep keeps every particle in
    double mTemperatureLo = 1e30, mTemperatureHi = 0;

    // grid: sparse, the active blocks' nodes only, slot * 64 + (k & 3) * 16 + (j & 3) * 4 + (i & 3) for storage node
    // (i, j, k) of the block in mActiveBlocks[slot]; storage node coordinates: non-periodic axes carry ghost nodes,
    // see mNodeOffset. Every node array is sized and cleared anew each substep (findActiveBlocks, p2g).
    int mNumCells[3];                           // cells per axis
    int mNumNodes[3];                           // nodes per axis in storage
    int mNodeOffset[3];                         // storage index of node 0
    bool mPeriodic[3];
    bool mMixingNodes = false;                  // the node arrays of eq. (43): Mixing::Blend and K > 1
    std::vector<double> mNodeMass;              // m_i [kg]
    std::vector<Vec3> mNodeVelocity;            // m_i v_i [kg m/s] after P2G, v_i [m/s] after gridUpdate
    // blending only (Mixing::Blend, K > 1), or surface tension:
    std::vector<double> mNodeVolume;            // sum_p V_p w_ip, eq. (43)'s denominator [m^3]
    std::vector<double> mTensionWet;            // surface tension with wetting solids: c inside them (wetSolids)
    std::vector<Vec3> mTensionWall;             // per node on or in a solid with a contact angle: its normal, out
                                                // of the solid (wetSolids)
    std::vector<double> mTensionWallAngle;      // and the angle [rad] (NaN: no contact angle there)
    /// wetSolids: a node's nearest wetting solid within kWetReach cells, a function of the node and the solids'
    /// poses alone (so kept while the solids stand still and found again by block key when the blocks change)
    struct WetNode {
        double d;        // [m], its signed distance (< 0 inside)
        Vec3 normal;     // [-], its outward normal there (zero where how is Air)
        double theta;    // [rad], its contact angle (NaN: none)
        Wetting how;     // Air: no wetting solid within reach
    };
    std::vector<WetNode> mWetNodes;             // per node of the blocks mWetKeys
    std::vector<std::uint8_t> mWetSlotNear;     // per slot of mWetKeys: 1 if a node of it has a wetting solid near
    std::vector<std::uint32_t> mWetKeys;        // the active blocks mWetNodes was laid out for
    /// what a wetting solid was when mWetNodes was found: a collider's field, wetting, contact angle and pose; a
    /// wall's wetting and angle (sdf null)
    struct WetSolid {
        const Sdf* sdf;
        Wetting how;
        double theta;   // [rad] (NaN: none)
        double pose[7]; // rotation (x, y, z, w) and translation [m]
        bool operator==(const WetSolid& o) const
        {
            if (sdf != o.sdf || how != o.how || (std::isnan(theta) ? !std::isnan(o.theta) : theta != o.theta))
                return false;
            for (int i = 0; i < 7; ++i)
                if (pose[i] != o.pose[i]) return false;
            return true;
        }
    };
    std::vector<WetSolid> mWetSolids;
    // surface tension only (grid.cpp, surfaceTensionImpulse; scratch, sized each substep):
    std::vector<double> mNodeGamma;             // sum_p V_p w_ip gamma_p [N m^2], when the gammas differ
    std::vector<double> mTensionFraction;       // volume fraction c_i [-], then smoothed
    std::vector<double> mTensionScratch;        // the smoothing's other buffer [-]
    std::vector<Vec3> mTensionGradient;         // grad c at the nodes [1/m]
    std::vector<Vec3> mTensionNormal;           // n = grad c / |grad c| [-]
    std::vector<Vec3> mTensionDv;               // the force's velocity change over the substep [m/s]
    std::vector<double> mTensionPressure;       // TensionForce::Balanced: gamma kappa per node [Pa] (0: none)
    std::vector<std::uint8_t> mTensionNeed;     // per node, 6 flags (2a + (sign > 0)): its column's curvature along a
    std::vector<std::size_t> mTensionSurface;   // per band node, where its column's curvature is in mTensionKappa
    std::vector<double> mTensionKappa;          // per node, 6 height-function curvatures over I [1/m], where needed
    std::vector<std::uint8_t> mTensionNeedColumn; // per node, 6 flags: its column's height along a is needed (1) or known (2)
    std::vector<double> mTensionColumn;         // per node, 6 column heights [cells] (NaN: none), where needed
    std::vector<std::uint32_t> mSlotNeighbours; // per active slot, the slots of its 27 neighbour blocks (kNoBlock)
    std::vector<std::uint32_t> mSlotNeighbourKeys; // the active blocks mSlotNeighbours was built for
    std::vector<std::uint8_t> mTensionBand;     // per active slot: 1 if a node of it with mass has a normal
    std::vector<std::uint8_t> mSlotSolid;       // per active slot: 1 if a node of it with mass took a condition
    std::vector<std::uint32_t> mTensionBody;    // per active slot: its body (the lowest slot of it; kNoBlock: no mass)
    std::vector<std::uint8_t> mTensionBodyFree; // per active slot, read at a body's slot: 1 if the body is free
    bool mTensionAnyFree = false;               // whether any body is free (tensionBodies)
    std::vector<Vec3> mTensionImpulse;          // "balanced", per node: its traction's impulse [N s] (scratch)
    std::vector<float> mNodeMixture;            // sum_p V_p w_ip alpha_p, then the nodal ratios of eq. (43) [-]
    // Integrator::Projection only (pressure.cpp): per node the boundary conditions gridUpdate applied, as the
    // subspace the pressure may change the velocity in. Both integrators (assignCells, for the pressure solve or
    // VolumeRatio::Cell): per cell its slot (-1: none), found through the node index of the cell's lower corner
    struct NodeConstraint {
        /// What the conditions at the node leave the pressure free to change.
        enum class Kind {
            Free,  ///< no condition acts: every direction
            Plane, ///< one slip normal: the plane normal to dir
            Line,  ///< two slip normals: the line along dir
            Fixed, ///< sticky, a nozzle bore or three independent normals: nothing
        };
        Vec3 dir = Vec3::Zero(); ///< Kind::Plane: the wall normal; Kind::Line: the free direction [-]
        Vec3 wallVelocity = Vec3::Zero(); ///< Kind::Plane: the wall's velocity at the node [m/s]
        Kind kind = Kind::Free;
        float friction = 0; ///< Kind::Plane: the wall's Coulomb coefficient [-], applied to the pressure's push too

        /// P v: the part of @a v the conditions leave free (pressure.cpp's projection of a node's force).
        Vec3 freePart(const Vec3& v) const
        {
            switch (kind) {
            case Kind::Free: return v;
            case Kind::Plane: return v - v.dot(dir) * dir;
            case Kind::Line: return v.dot(dir) * dir;
            default: return Vec3::Zero();
            }
        }
    };
    std::vector<NodeConstraint> mNodeConstraint; // storage node index
    // BoundaryPosition::Surface (grid.cpp): one solid's condition at a node, and the nodes that take ghost velocities
    struct Condition {
        Vec3 normal;     ///< the solid's outward unit normal
        Vec3 vWall;      ///< its velocity [m/s]
        double phi;      ///< the node's signed distance to it [m], negative inside
        Boundary type;
        double friction; ///< [-]
    };
    struct Ghost {
        enum Mode : std::uint8_t { Sticky, Slip, Free, AtNode };
        std::size_t node; ///< storage index
        int idx[3];       ///< logical node index
        Condition condition;
        Mode mode;
        int count;               ///< nodes of the sample's stencil outside the solids
        std::size_t nodes[8];    ///< their storage indices
        double w[8];             ///< their weights (summing to 1)
        double ratio;            ///< depth / reach [-]: the tangential profile's
        double normalRatio;      ///< the normal part's (ratio, or 0: the wall's normal velocity)
        Vec3 a;                  ///< the wall's share of the ghost's velocity [m/s]
        Mat3 C;                  ///< v_g = a + C sum_q w_q v_q: the sample's part [-]
        double mass;             ///< the ghost node's mass [kg]
        int slots[8];            ///< its sample nodes' slots in mGhostShareNodes
    };
    struct GhostShare {
        Mat3 mass = Mat3::Zero();     ///< [kg]
        Vec3 momentum = Vec3::Zero(); ///< [kg m/s]
        Vec3 velocity = Vec3::Zero(); ///< the coupled solve's (solveGhostCoupled) [m/s]
    };
    std::vector<Ghost> mGhosts;             // in node order
    std::vector<std::uint8_t> mNodeGhost;   // storage node index: 1 if a ghost
    std::unordered_map<std::size_t, GhostShare> mGhostShares; // per node next to ghosts: their shares
    std::vector<std::size_t> mGhostShareNodes;                // the nodes of mGhostShares, in node order
    std::vector<int> mCellSlot;                  // node index of a cell's lower corner -> slot in mPCells
    std::vector<int> mNodeSlot;                  // node index -> slot in mPNodes
    std::vector<int> mParticleCell;              // per particle, the slot in mPCells of its cell
    std::vector<std::uint32_t> mCellBlock;       // per cell of mPCells, the block of its first particle (mOccupied)
    std::vector<double> mJStart;                 // VolumeRatio::Cell: per particle, J at the substep's start [-]
    std::vector<std::size_t> mPCells;            // logical cell index of each pressure cell
    std::vector<double> mPressure;               // per pressure cell [Pa]
    std::vector<double> mCellDivergence;         // per pressure cell, after the correction [1/s]
    std::vector<std::size_t> mPNodes;            // node index of each node of the pressure cells
    int mPressureIterations = 0;
    long long mPressureIterationsTotal = 0; // since construction (or loadState: not part of the state)
    double mPressureSeconds = 0;            // [s], since construction
    // blocks of 4 x 4 x 4 nodes, named by their linear index over the domain (x fastest, the key); every list
    // below is of the blocks this substep's particles occupy or reach, nothing is per block of the domain
    int mNumBlocks[3];
    std::vector<std::uint32_t> mOccupied;       // keys of the blocks holding particles, increasing
    std::vector<std::uint32_t> mParticleBlock;  // per particle: its block, an index into mOccupied
    std::vector<std::uint32_t> mBlockOrder;     // particle indices in block order
    std::vector<std::uint32_t> mBlockStart;     // mOccupied[b] holds mBlockOrder[mBlockStart[b] .. mBlockStart[b + 1])
    std::vector<std::uint32_t> mActiveBlocks;   // keys of the blocks whose nodes particles reach, increasing: the slots
    /// per occupied block, 8 node index bases (slot * 64) of it and its +1 neighbours (+x if c & 1, +y if c & 2,
    /// +z if c & 4), kNoBlock past a non-periodic end
    std::vector<std::uint32_t> mNeighbourBase;
    static constexpr std::uint32_t kNoBlock = 0xffffffffu;
};

template <typename Fn> void Simulation::forBlockNodes(std::size_t slot, Fn&& fn) const
{
    int b[3];
    blockCoords(mActiveBlocks[slot], b);
    const int i1 = std::min(4 * b[0] + 4, mNumNodes[0]), j1 = std::min(4 * b[1] + 4, mNumNodes[1]),
              k1 = std::min(4 * b[2] + 4, mNumNodes[2]);
    const std::size_t base = 64 * slot;
    for (int k = 4 * b[2]; k < k1; ++k)
        for (int j = 4 * b[1]; j < j1; ++j)
            for (int i = 4 * b[0]; i < i1; ++i)
                fn(i, j, k, base + static_cast<std::size_t>(((k & 3) << 4) | ((j & 3) << 2) | (i & 3)));
}

template <typename Self, typename Fn> void Simulation::forEachParticleArray(Self& self, Fn&& fn)
{
    const std::size_t K = self.mNumMaterials;
    fn(self.mIds, 1);
    fn(self.mPositions, 1);
    fn(self.mVelocities, 1);
    fn(self.mAffine, 1);
    fn(self.mElasticB, 1);
    fn(self.mJ, 1);
    fn(self.mExcessStress, 1);
    fn(self.mParameters, self.mPerParticleParams ? 1 : 0); // empty otherwise: params() looks the pure ones up
    fn(self.mMixture, K);
    fn(self.mDynamicMixture, K);
    fn(self.mBlendedMixture, K);
    // heat (checkpoint 05 on; kHeatArrays): empty without it
    fn(self.mTemperature, self.mHeatOn ? 1 : 0);
    fn(self.mParamsTemperature, self.mHeatLaws ? 1 : 0);
}

} // namespace mpm
} // namespace saucepan
