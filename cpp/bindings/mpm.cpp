/// @file mpm.cpp
/// @brief Bindings of the MPM solver (saucepan::mpm) into saucepan._core. Particle arrays are zero-copy numpy views
///        that keep the simulation alive; they stay valid until the particle count changes (emitters, add_*), so
///        fetch them again after advance().
#include "common.h"

#include "../saucepan/limits.h"
#include "../saucepan/mpm/kernel.h"
#include "../saucepan/mpm/solver.h"
#include "../saucepan/vdb/levelset.h"

namespace saucepan {
namespace bindings {

using namespace saucepan::mpm;

namespace {

Vec3 vec3(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }
Quat quat(const std::array<double, 4>& q) { return Quat(q[0], q[1], q[2], q[3]).normalized(); } // w, x, y, z

Boundary boundaryByName(const std::string& s, const std::string& field)
{
    if (s == "sticky") return Boundary::Sticky;
    if (s == "slip") return Boundary::Slip;
    if (s == "separate") return Boundary::Separate;
    if (s == "periodic") return Boundary::Periodic;
    throw DomainError(field + ": unknown boundary '" + s + "'; allowed: sticky, slip, separate, periodic");
}

/// A contact angle [rad] checked against Wetting::Neutral's range, for @a field.
double contactAngleChecked(double theta, const std::string& field)
{
    if (std::isnan(theta)) return theta; // none: the mirror alone
    if (!(theta >= kMinContactAngle && theta <= kMaxContactAngle))
        throw DomainError(field + ": contact angle " + std::to_string(theta) + " rad; allowed: " +
                          std::to_string(kMinContactAngle) + " to " + std::to_string(kMaxContactAngle) +
                          " rad (20 to 160 degrees)");
    return theta;
}

Wetting wettingByName(const std::string& s, const std::string& field)
{
    if (s == "air") return Wetting::Air;
    if (s == "neutral") return Wetting::Neutral;
    if (s == "wet") return Wetting::Wet;
    throw DomainError(field + ": unknown wetting '" + s + "'; allowed: air, neutral, wet");
}

/// One constituent from a Python object with the attributes of saucepan.materials.Material (duck-typed): label, h,
/// eta, sigma_y, density, kappa, mu. Errors name the entry and the attribute.
MaterialSpec materialSpec(const py::handle& m, std::size_t i)
{
    const std::string who = "materials[" + std::to_string(i) + "]";
    auto attr = [&](const char* name) {
        if (!py::hasattr(m, name))
            throw DomainError(who + ": has no attribute '" + name +
                              "' (give saucepan.materials.Material objects: label, h, eta, sigma_y, density, kappa, "
                              "mu)");
        return m.attr(name);
    };
    auto number = [&](const char* name) {
        const py::object v = attr(name);
        try {
            return v.cast<double>();
        } catch (const py::cast_error&) {
            throw DomainError(who + "." + name + ": must be a number, got " + py::repr(v).cast<std::string>());
        }
    };
    MaterialSpec spec;
    spec.name = py::str(attr("label")).cast<std::string>();
    spec.measured = {number("h"), number("eta"), number("sigma_y")};
    spec.density = number("density");
    spec.kappa = number("kappa");
    spec.mu = number("mu");
    // gamma [N/m]; optional, so that an object without it (an older Material-like one) has none
    if (py::hasattr(m, "surface_tension")) spec.surfaceTension = number("surface_tension");
    // heat: k [W/(m K)], c [J/(kg K)] and the temperature law (T_ref [K], E_a, E_sigma [J/mol]); optional (None:
    // the solver's defaults, which heat refuses to guess: saucepan.schema checks that a scene with heat has them)
    if (py::hasattr(m, "conductivity") && !m.attr("conductivity").is_none()) spec.conductivity = number("conductivity");
    if (py::hasattr(m, "specific_heat") && !m.attr("specific_heat").is_none())
        spec.specificHeat = number("specific_heat");
    if (py::hasattr(m, "temperature_law") && !m.attr("temperature_law").is_none()) {
        const py::object law = m.attr("temperature_law");
        try {
            spec.lawTref = law.attr("T_ref").cast<double>();
            spec.lawEa = law.attr("E_a").cast<double>();
            spec.lawEsigma = law.attr("E_sigma").cast<double>();
        } catch (const py::error_already_set&) {
            throw DomainError(who + ".temperature_law: needs T_ref [K], E_a and E_sigma [J/mol]");
        } catch (const py::cast_error&) {
            throw DomainError(who + ".temperature_law: T_ref, E_a and E_sigma must be numbers");
        }
    }
    return spec;
}

/// The simulation and its cancel flag (set from any thread, polled between substeps).
struct PySimulation {
    std::unique_ptr<Simulation> sim;
    std::atomic<bool> cancel{false};
};

py::array view(py::object owner, double* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides)
{
    return py::array_t<double>(shape, strides, data, owner);
}

/// An (n, K) float view of a particle mixture array (N by K, row major) that keeps @a owner alive.
py::array mixtureView(py::object owner, std::vector<float>& a)
{
    const py::ssize_t k = owner.cast<PySimulation&>().sim->numMaterials();
    return py::array_t<float>({py::ssize_t(a.size()) / k, k}, {py::ssize_t(sizeof(float)) * k,
                              py::ssize_t(sizeof(float))}, a.data(), owner);
}

} // namespace

void bindMpm(py::module_& m)
{
    m.attr("MAX_CONSTITUENTS") = kMaxConstituents; // the most constituents one Simulation accepts
    m.def("ugimp_axis_weights", [](double xr, double l, double dx) {
        const AxisWeights a = axisWeights(xr, l, dx);
        return py::make_tuple(a.base, std::array<double, 3>{a.w[0], a.w[1], a.w[2]},
                              std::array<double, 3>{a.dw[0], a.dw[1], a.dw[2]}, a.d);
    }, py::arg("xr"), py::arg("l"), py::arg("dx"),
       "One axis of the uGIMP kernel at xr = (x - x_0)/dx [cells]: (base node, 3 weights, 3 gradients [1/m], D [m^2]).");
    m.def("relax_excess_stress", &relaxExcessStress, py::arg("x0"), py::arg("a"), py::arg("eta"), py::arg("h"),
          py::arg("guess") = -1.0,
          "The excess stress x [Pa] after one step of dx/dt = -(a/dt)(x/eta)^(1/h), by backward Euler: the root "
          "of x + a (x/eta)^(1/h) = x0, with a = 2 mu_hat dt [Pa s], eta [Pa s^h], h [-]; guess: a previous root "
          "[Pa] to start from (<= 0: none).");
    py::class_<Sdf, std::shared_ptr<Sdf>>(m, "Sdf", "A signed distance field (negative inside) [m].")
        .def("phi", [](const Sdf& s, std::array<double, 3> x) { return s.phi(vec3(x)); }, py::arg("x"))
        .def("gradient", [](const Sdf& s, std::array<double, 3> x) {
            const Vec3 g = s.gradient(vec3(x));
            return std::array<double, 3>{g[0], g[1], g[2]};
        }, py::arg("x"));
    py::class_<PlaneSdf, Sdf, std::shared_ptr<PlaneSdf>>(m, "PlaneSdf")
        .def(py::init([](std::array<double, 3> p, std::array<double, 3> n) {
            return std::make_shared<PlaneSdf>(vec3(p), vec3(n));
        }), py::arg("point"), py::arg("normal"), "Half-space below a plane (normal points out of the solid).");
    py::class_<BoxSdf, Sdf, std::shared_ptr<BoxSdf>>(m, "BoxSdf")
        .def(py::init([](std::array<double, 3> lo, std::array<double, 3> hi) {
            return std::make_shared<BoxSdf>(vec3(lo), vec3(hi));
        }), py::arg("min"), py::arg("max"));
    py::class_<SphereSdf, Sdf, std::shared_ptr<SphereSdf>>(m, "SphereSdf")
        .def(py::init([](std::array<double, 3> c, double r) { return std::make_shared<SphereSdf>(vec3(c), r); }),
             py::arg("center"), py::arg("radius"));
    py::class_<CylinderSdf, Sdf, std::shared_ptr<CylinderSdf>>(m, "CylinderSdf")
        .def(py::init([](std::array<double, 3> a, std::array<double, 3> b, double r) {
            return std::make_shared<CylinderSdf>(vec3(a), vec3(b), r);
        }), py::arg("a"), py::arg("b"), py::arg("radius"), "Solid cylinder with axis end points a, b.");
    py::class_<GridSdf, Sdf, std::shared_ptr<GridSdf>>(m, "GridSdf");
    m.def("mesh_sdf", [](F64 vertices, py::array_t<int, py::array::c_style | py::array::forcecast> triangles,
                         double voxel, const CancelToken* cancel) {
        std::vector<double> v(vertices.data(), vertices.data() + vertices.size());
        std::vector<int> t(triangles.data(), triangles.data() + triangles.size());
        return withoutGil([&] { return vdb::meshToSdf(v, t, voxel, cancel); });
    }, py::arg("vertices"), py::arg("triangles"), py::arg("voxel"),
          py::arg("cancel") = kNoCancel,
          "A closed triangle mesh (vertices (n, 3) [m], triangles (m, 3)) as an SDF, through OpenVDB. Releases the "
          "GIL; cancel: a CancelToken that stops it (Cancelled).");

    py::class_<PySimulation>(m, "Simulation", "The MPM solver. Build it with saucepan.sim, not directly.")
        .def(py::init([](std::array<double, 3> lo, std::array<double, 3> hi, double dx,
                         const std::vector<std::tuple<std::string, double, std::array<double, 3>>>& walls,
                         std::array<double, 3> gravity, const py::sequence& materials,
                         const std::string& mixing, py::object model, const std::string& calibration, double cfl,
                         double dtMax, double halfWidth, double moduliScale, double maxSpeed, std::uint64_t seed,
                         const std::string& integrator, double pressureTolerance, int pressureMaxIterations,
                         double elasticStrain, double referenceRate, const std::string& preconditioner,
                         const std::string& volumeRatio, const std::string& boundaryPosition,
                         const std::string& tensionForce,
                         const std::vector<std::string>& wallWetting, bool heat, double airTemperature,
                         double airHeatTransfer, const std::vector<std::pair<double, double>>& wallHeat,
                         const std::vector<double>& wallContactAngle) {
                 Domain d;
                 d.lo = vec3(lo);
                 d.hi = vec3(hi);
                 d.dx = dx;
                 d.gravity = vec3(gravity);
                 if (walls.size() != 6) throw DomainError("walls: need 6 (-x, +x, -y, +y, -z, +z)");
                 static const char* names[6] = {"x-", "x+", "y-", "y+", "z-", "z+"};
                 for (int i = 0; i < 6; ++i) {
                     const auto& [type, friction, vel] = walls[i];
                     d.walls[i] = {boundaryByName(type, std::string("domain.walls.") + names[i]), friction, vec3(vel)};
                 }
                 if (!wallWetting.empty() && wallWetting.size() != 6)
                     throw DomainError("wall_wetting: need 6 (-x, +x, -y, +y, -z, +z) or none");
                 for (std::size_t i = 0; i < wallWetting.size(); ++i)
                     d.walls[i].wetting = wettingByName(wallWetting[i], std::string("domain.walls.") + names[i] +
                                                                           ".wetting");
                 if (!wallContactAngle.empty() && wallContactAngle.size() != 6)
                     throw DomainError("wall_contact_angle: need 6 (-x, +x, -y, +y, -z, +z) [rad] or none");
                 for (std::size_t i = 0; i < wallContactAngle.size(); ++i)
                     d.walls[i].contactAngle = contactAngleChecked(
                         wallContactAngle[i], std::string("domain.walls.") + names[i] + ".contact_angle");
                 if (!wallHeat.empty() && wallHeat.size() != 6)
                     throw DomainError("wall_heat: need 6 (temperature [K], heat_transfer [W/(m^2 K)]) or none");
                 for (std::size_t i = 0; i < wallHeat.size(); ++i)
                     d.walls[i].temperature = wallHeat[i].first, d.walls[i].heatTransfer = wallHeat[i].second;
                 std::vector<MaterialSpec> ms;
                 for (std::size_t i = 0; i < materials.size(); ++i) ms.push_back(materialSpec(materials[i], i));
                 Settings s;
                 if (mixing == "labels") s.mixing = Mixing::Labels;
                 else if (mixing == "blend") s.mixing = Mixing::Blend;
                 else throw DomainError("mixing: must be 'blend' or 'labels', got '" + mixing + "'");
                 if (!model.is_none()) s.model = model.cast<blend::Model>();
                 if (calibration == "measured") s.calibration = Calibration::Measured;
                 else if (calibration == "paper") s.calibration = Calibration::Paper;
                 else throw DomainError("calibration: must be 'measured' or 'paper', got '" + calibration + "'");
                 s.cfl = cfl;
                 s.dtMax = dtMax;
                 s.particleHalfWidth = halfWidth;
                 s.moduliScale = moduliScale;
                 s.maxSpeed = maxSpeed;
                 s.seed = seed;
                 if (integrator == "explicit") s.integrator = Integrator::Explicit;
                 else if (integrator == "projection") s.integrator = Integrator::Projection;
                 else throw DomainError("solver.integrator: must be 'explicit' or 'projection', got '" + integrator +
                                        "'");
                 s.pressureTolerance = pressureTolerance;
                 s.pressureMaxIterations = pressureMaxIterations;
                 s.elasticStrain = elasticStrain;
                 s.referenceRate = referenceRate;
                 if (preconditioner == "incomplete_cholesky")
                     s.pressurePreconditioner = PressurePreconditioner::IncompleteCholesky;
                 else if (preconditioner == "jacobi") s.pressurePreconditioner = PressurePreconditioner::Jacobi;
                 else throw DomainError("solver.pressure_preconditioner: must be 'incomplete_cholesky' or 'jacobi', "
                                        "got '" + preconditioner + "'");
                 if (volumeRatio == "cell") s.volumeRatio = VolumeRatio::Cell;
                 else if (volumeRatio == "particle") s.volumeRatio = VolumeRatio::Particle;
                 else throw DomainError("solver.volume_ratio: must be 'cell' or 'particle', got '" + volumeRatio +
                                        "'");
                 if (boundaryPosition == "nodes") s.boundaryPosition = BoundaryPosition::Nodes;
                 else if (boundaryPosition == "surface") s.boundaryPosition = BoundaryPosition::Surface;
                 else throw DomainError("solver.boundary_position: must be 'nodes' or 'surface', got '" +
                                        boundaryPosition + "'");
                 if (tensionForce == "csf") s.tensionForce = TensionForce::Csf;
                 else if (tensionForce == "balanced") s.tensionForce = TensionForce::Balanced;
                 else throw DomainError("solver.surface_tension_force: must be 'csf' or 'balanced', got '" +
                                        tensionForce + "'");
                 s.heat.enabled = heat;
                 s.heat.airTemperature = airTemperature;
                 s.heat.airTransfer = airHeatTransfer;
                 auto p = std::make_unique<PySimulation>();
                 p->sim = std::make_unique<Simulation>(d, std::move(ms), s);
                 return p;
             }),
             py::arg("lo"), py::arg("hi"), py::arg("dx"), py::arg("walls"), py::arg("gravity"), py::arg("materials"),
             py::arg("mixing") = "blend", py::arg("model") = py::none(), py::arg("calibration") = "measured",
             py::arg("cfl") = 0.5, py::arg("dt_max") = 1e-3, py::arg("particle_half_width") = 0.25,
             py::arg("moduli_scale") = 1.0, py::arg("max_speed") = 100.0, py::arg("seed") = 1,
             py::arg("integrator") = "projection", py::arg("pressure_tolerance") = 1e-6,
             py::arg("pressure_max_iterations") = 500, py::arg("elastic_strain") = 0.02,
             py::arg("reference_rate") = 10.0, py::arg("pressure_preconditioner") = "incomplete_cholesky",
             py::arg("volume_ratio") = "cell", py::arg("boundary_position") = "nodes",
             py::arg("surface_tension_force") = "csf",
             py::arg("wall_wetting") = std::vector<std::string>{}, py::arg("heat") = false,
             py::arg("air_temperature") = 293.15, py::arg("air_heat_transfer") = 0.0,
             py::arg("wall_heat") = std::vector<std::pair<double, double>>{},
             py::arg("wall_contact_angle") = std::vector<double>{},
             "lo, hi: the domain's corners [m]; dx: cell width [m]; walls: 6 (type, friction [-], velocity [m/s]) for "
             "-x, +x, -y, +y, -z, +z, type sticky, slip, separate or periodic; gravity [m/s^2]; materials: "
             "saucepan.materials.Material objects (or any with the attributes label, h [-], eta [Pa s^h], sigma_y "
             "[Pa], density [kg/m^3], kappa [Pa], mu [Pa], optionally surface_tension [N/m]), at most "
             "MAX_CONSTITUENTS; mixing: 'blend' or 'labels'; "
             "model: a Model (None: nonlinear); calibration: 'measured' (h, eta, sigma_y are rheometer values, "
             "converted to the model's) or 'paper' (the model's values); cfl [-]; dt_max [s]; particle_half_width "
             "[cells]; moduli_scale [-] (factor on kappa and mu); max_speed [m/s] (faster counts as unstable); seed; "
             "integrator: 'explicit' or 'projection' (the volumetric stress by a pressure solve on the grid); "
             "pressure_tolerance [-] and pressure_max_iterations of the projection's CG; elastic_strain [-] (> 0: "
             "every mu = (sigma_y + eta reference_rate^h) / elastic_strain [Pa], not mu x moduli_scale) and "
             "reference_rate [1/s]; pressure_preconditioner: 'incomplete_cholesky' (IC(0)) or 'jacobi', of the "
             "projection's CG; volume_ratio: 'cell' (F-bar) or 'particle', the explicit path's J in the bulk stress; "
             "boundary_position: 'nodes' or 'surface' (ghost velocities), where the solids' conditions act; "
             "surface_tension_force: 'csf' (the continuum surface force on the nodes) or 'balanced' (projection "
             "only: a pressure gamma kappa's traction in the pressure solve's operator); "
             "wall_wetting: 6 of air, neutral, wet (or none: all neutral), what the walls are to the surface tension; "
             "wall_contact_angle: 6 angles [rad] the sauce meets the neutral walls at, NaN for none (or none at all); "
             "heat: temperature as state (particles carry one, heat conducts; the materials' conductivity [W/(m K)], "
             "specific_heat [J/(kg K)] and temperature_law act); air_temperature [K] and air_heat_transfer "
             "[W/(m^2 K)] at the free surface; wall_heat: 6 (temperature [K], heat_transfer [W/(m^2 K)], 0: "
             "insulated) or none.")
        .def("add_fill", [](PySimulation& s, const Sdf& sdf, std::array<double, 4> rotation,
                            std::array<double, 3> translation, const std::vector<double>& mixture,
                            std::array<double, 3> velocity, double jitter, const CancelToken* cancel,
                            double temperature) {
            const Quat q = quat(rotation);
            const Vec3 t = vec3(translation), u = vec3(velocity);
            return withoutGil([&] { return s.sim->addFill(sdf, q, t, mixture, u, jitter, cancel, temperature); });
        }, py::arg("sdf"), py::arg("rotation") = std::array<double, 4>{1, 0, 0, 0},
           py::arg("translation") = std::array<double, 3>{0, 0, 0}, py::arg("mixture"),
           py::arg("velocity") = std::array<double, 3>{0, 0, 0}, py::arg("jitter") = 0.5,
           py::arg("cancel") = kNoCancel, py::arg("temperature") = 0.0,
           "Seed 8 jittered particles per cell inside the posed SDF (at temperature [K], with heat); returns how many. Releases the GIL; cancel: a "
           "CancelToken polled per layer of seeds (Cancelled; the particles seeded so far stay: discard the "
           "simulation).")
        .def("add_particles", [](PySimulation& s, F64 x, F64 v, F64 alpha, py::object temperature) {
            const std::size_t n = x.ndim() == 2 ? x.shape(0) : 0;
            if (x.ndim() != 2 || x.shape(1) != 3 || v.ndim() != 2 || v.shape(0) != x.shape(0) || v.shape(1) != 3)
                throw DomainError("add_particles: x and v must be (n, 3) arrays");
            if (alpha.ndim() != 2 || static_cast<std::size_t>(alpha.shape(0)) != n ||
                static_cast<std::size_t>(alpha.shape(1)) != s.sim->numMaterials())
                throw DomainError("add_particles: alpha must be an (n, " + std::to_string(s.sim->numMaterials()) +
                                  ") array");
            if (temperature.is_none()) {
                s.sim->addParticles(x.data(), v.data(), alpha.data(), n);
                return;
            }
            const F64 T = temperature.cast<F64>();
            if (T.ndim() != 1 || static_cast<std::size_t>(T.shape(0)) != n)
                throw DomainError("add_particles: temperature must be an (n,) array [K]");
            s.sim->addParticles(x.data(), v.data(), alpha.data(), n, T.data());
        }, py::arg("x"), py::arg("v"), py::arg("alpha"), py::arg("temperature") = py::none(),
           "Add particles: positions x [m] (n, 3), velocities v [m/s] (n, 3), mixtures alpha (n, K) mass weights; "
           "with heat, temperature (n,) [K] (None: the air's).")
        .def("add_collider", [](PySimulation& s, std::shared_ptr<Sdf> sdf, const std::vector<double>& times,
                                const std::vector<std::array<double, 3>>& positions,
                                const std::vector<std::array<double, 4>>& rotations, const std::string& boundary,
                                double friction, const std::string& wetting, double temperature,
                                double heatTransfer, double contactAngle) {
            std::vector<Vec3> ps;
            std::vector<Quat> qs;
            for (const auto& p : positions) ps.push_back(vec3(p));
            for (const auto& q : rotations) qs.push_back(Quat(q[0], q[1], q[2], q[3]));
            Collider c;
            c.sdf = std::move(sdf);
            c.motion = RigidMotion(times, ps, qs);
            c.type = boundaryByName(boundary, "collider.boundary");
            if (c.type == Boundary::Periodic) throw DomainError("collider.boundary: periodic is for domain walls");
            c.friction = friction;
            c.wetting = wettingByName(wetting, "collider.wetting");
            c.contactAngle = contactAngleChecked(contactAngle, "collider.contact_angle");
            c.temperature = temperature;
            c.heatTransfer = heatTransfer;
            s.sim->addCollider(std::move(c));
        }, py::arg("sdf"), py::arg("times") = std::vector<double>{0.0},
           py::arg("positions") = std::vector<std::array<double, 3>>{{0, 0, 0}},
           py::arg("rotations") = std::vector<std::array<double, 4>>{{1, 0, 0, 0}}, py::arg("boundary") = "slip",
           py::arg("friction") = 0.0, py::arg("wetting") = "neutral", py::arg("temperature") = 0.0,
           py::arg("heat_transfer") = 0.0, py::arg("contact_angle") = kNoContactAngle,
           "A collider moved by keyframes (times [s], positions [m], rotations wxyz); wetting (air, neutral or wet): "
           "what it is to the surface tension, and with neutral its contact_angle [rad] (NaN: none, the mirror "
           "alone); with heat, a fixed temperature [K] and its heat_transfer coefficient [W/(m^2 K)] to the sauce "
           "(0: insulated).")
        .def("add_emitter", [](PySimulation& s, std::array<double, 3> c, std::array<double, 3> dir, double radius,
                               double speed, double start, double stop, const std::vector<double>& mixture,
                               double jitter, double temperature) {
            s.sim->addEmitter(Emitter{vec3(c), vec3(dir), radius, speed, start, stop, mixture, jitter, temperature});
        }, py::arg("center"), py::arg("direction"), py::arg("radius"), py::arg("speed"), py::arg("start") = 0.0,
           py::arg("stop") = 1e30, py::arg("mixture"), py::arg("jitter") = 1.0, py::arg("temperature") = 0.0,
           "A nozzle: a disk of radius [m] at center [m] extruding along direction at speed [m/s] from start to stop "
           "[s], mixture: K mass weights, jitter: each particle's random offset in its lattice cell, as a fraction "
           "of the particle spacing [-]; with heat, the sauce's temperature [K].")
        .def("advance", [](PySimulation& s, double seconds) {
            withoutGil([&] { s.sim->advance(seconds, &s.cancel); });
        }, py::arg("seconds"), "Advance by seconds [s]; releases the GIL; raises Cancelled if cancel() was called.")
        .def("cancel", [](PySimulation& s) { s.cancel = true; }, "Ask a running advance() to stop (any thread).")
        .def("reset_cancel", [](PySimulation& s) { s.cancel = false; }, "Clear a cancel() so advance() runs again.")
        .def("substep", [](PySimulation& s, double dtLimit) {
            return withoutGil([&] { return s.sim->substep(dtLimit); });
        }, py::arg("dt_limit") = 1e30, "One substep of at most dt_limit [s]; returns the dt taken [s].")
        .def("stable_dt", [](PySimulation& s) { return s.sim->stableDt(); },
             "The substep [s] the CFL and wave-speed bounds (and with surface tension the capillary one) allow now.")
        .def("stable_dt_bound", [](PySimulation& s) {
            DtBound b = DtBound::None;
            s.sim->stableDt(&b);
            return std::string(dtBoundName(b));
        }, "The bound that sets stable_dt() now: 'cfl', 'capillary' or 'dt_max'.")
        .def("save_state", [](PySimulation& s, const CancelToken* cancel) {
            std::string bytes;
            withoutGil([&] { bytes = s.sim->saveState(cancel); });
            return py::bytes(bytes);
        }, py::arg("cancel") = kNoCancel,
           "The whole evolving state as bytes (a checkpoint); views fetched before stay valid. Releases the GIL; "
           "cancel: a CancelToken polled between the particle arrays (Cancelled).")
        .def("load_state", [](PySimulation& s, const py::bytes& b) {
            std::string bytes = b;
            withoutGil([&] { s.sim->loadState(bytes); });
        }, py::arg("state"), "Restore save_state() of a simulation built from the same scene; fetch views anew.")
        .def("transfer_round_trip", [](PySimulation& s) { s.sim->transferRoundTrip(); },
             "For tests: P2G then G2P with dt = 0, no forces and no boundaries (v_p, B_p and the dynamic mixing "
             "ratios change; nothing moves).")
        .def("grid_totals", [](PySimulation& s) {
            double mass;
            Vec3 p, L;
            s.sim->gridTotals(mass, p, L);
            return py::make_tuple(mass, std::array<double, 3>{p[0], p[1], p[2]},
                                  std::array<double, 3>{L[0], L[1], L[2]});
        }, "(mass [kg], momentum [kg m/s], angular momentum [kg m^2/s]) on the grid after transfer_round_trip")
        .def_property_readonly("time", [](PySimulation& s) { return s.sim->time(); })
        .def_property_readonly("num_particles", [](PySimulation& s) { return s.sim->numParticles(); })
        .def_property_readonly("num_materials", [](PySimulation& s) { return s.sim->numMaterials(); })
        .def_property_readonly("substeps", [](PySimulation& s) { return s.sim->stats().substeps; })
        .def_property("threads", [](PySimulation& s) { return s.sim->threads(); },
                      [](PySimulation& s, int n) { s.sim->setThreads(n); },
                      "threads for this simulation's parallel loops, 0 for OpenMP's default; applied on whichever "
                      "thread advances it")
        .def_property_readonly("team_size", [](PySimulation& s) { return s.sim->stats().team; },
                               "threads that ran the last substep's particle update (0 before the first)")
        .def_property_readonly("last_dt", [](PySimulation& s) { return s.sim->stats().lastDt; })
        .def_property_readonly("last_dt_bound",
                               [](PySimulation& s) { return std::string(dtBoundName(s.sim->lastDtBound())); },
                               "the bound that set the last substep: 'cfl' (the wave speed and max |v|), 'capillary' "
                               "(surface tension's capillary waves), 'dt_max', 'limit' (advance landing on its time), "
                               "or '' before the first substep and after load_state")
        .def_property_readonly("dt_bound_substeps", [](PySimulation& s) {
            py::dict d; // in a fixed order: dt_max, cfl, capillary, deformation
            for (DtBound b : {DtBound::DtMax, DtBound::Cfl, DtBound::Capillary, DtBound::Deformation})
                d[dtBoundName(b)] = s.sim->stats().substepsSetBy(b);
            return d;
        }, "{'dt_max': n, 'cfl': n, 'capillary': n, 'deformation': n}: of the substeps since the start (part of the state), how many "
           "each bound of stable_dt set; a substep cut short to land on advance()'s time counts under the bound it "
           "was cut from, so the counts sum to substeps")
        .def_property_readonly("has_surface_tension", [](PySimulation& s) { return s.sim->hasSurfaceTension(); },
                               "whether any material has surface_tension > 0 (the grid update's surface force)")
        .def("particle_surface_tension", [](PySimulation& s) {
            const std::size_t n = s.sim->numParticles();
            py::array_t<double> out(static_cast<py::ssize_t>(n));
            for (std::size_t p = 0; p < n; ++p) out.mutable_data()[p] = s.sim->particleSurfaceTension(p);
            return out;
        }, "(n,) each particle's surface tension gamma_p [N/m], a copy: the mass-fraction mean of its (dynamic) "
           "mixture's constituents' surface_tension")
        .def_property_readonly("has_heat", [](PySimulation& s) { return s.sim->hasHeat(); },
                               "whether temperature is state (heat=True): particles carry one, heat conducts")
        .def_property_readonly("temperatures", [](py::object self) {
            auto& t = self.cast<PySimulation&>().sim->temperatures();
            return view(self, t.data(), {py::ssize_t(t.size())}, {8});
        }, "(n,) the particles' temperatures T_p [K], a writable zero-copy view (empty without heat)")
        .def_property_readonly("total_heat", [](PySimulation& s) { return s.sim->totalHeat(); },
                               "sum_p m_p c_p T_p [J] (0 without heat)")
        .def_property_readonly("conduction_dt", [](PySimulation& s) { return s.sim->conductionDt(); },
                               "the conduction's own step bound [s]: a longer substep conducts in several steps")
        .def_property_readonly("specific_heats", [](PySimulation& s) {
            const std::size_t n = s.sim->numParticles();
            py::array_t<double> out(static_cast<py::ssize_t>(n));
            for (std::size_t p = 0; p < n; ++p) out.mutable_data()[p] = s.sim->particleSpecificHeat(p);
            return out;
        }, "(n,) each particle's specific heat capacity c_p [J/(kg K)], a copy")
        .def_property_readonly("max_speed", [](PySimulation& s) { return s.sim->stats().maxSpeed; })
        .def_property_readonly("bytes_per_particle", [](PySimulation& s) { return s.sim->bytesPerParticle(); })
        .def_property_readonly("grid_bytes", [](PySimulation& s) { return s.sim->gridBytes(); })
        .def_property_readonly("total_mass", [](PySimulation& s) { return s.sim->totalMass(); })
        .def_property_readonly("total_momentum", [](PySimulation& s) {
            const Vec3 p = s.sim->totalMomentum();
            return std::array<double, 3>{p[0], p[1], p[2]};
        })
        .def_property_readonly("total_angular_momentum", [](PySimulation& s) {
            const Vec3 p = s.sim->totalAngularMomentum();
            return std::array<double, 3>{p[0], p[1], p[2]};
        })
        .def("pressure_at", [](PySimulation& s, py::array_t<double, py::array::c_style | py::array::forcecast> x) {
            if (x.ndim() != 2 || x.shape(1) != 3) throw DomainError("pressure_at: points must be n by 3");
            const auto n = static_cast<std::size_t>(x.shape(0));
            const std::vector<double> p = s.sim->pressureAt(x.data(), n);
            py::array_t<double> out(static_cast<py::ssize_t>(n));
            std::copy(p.begin(), p.end(), out.mutable_data());
            return out;
        }, py::arg("points"),
             "integrator 'projection': the pressure [Pa] (positive in compression) of the last solve in the cell of "
             "each point [m] (n by 3); 0 outside the cells that held particles, and always 0 for 'explicit'")
        .def_property_readonly("pressure_iterations", [](PySimulation& s) { return s.sim->lastPressureIterations(); },
                               "CG iterations of the last pressure solve (integrator 'projection'; else 0)")
        .def_property_readonly("pressure_iterations_total",
                               [](PySimulation& s) { return s.sim->pressureIterationsTotal(); },
                               "CG iterations of every pressure solve since the simulation was built (integrator "
                               "'projection'; else 0)")
        .def_property_readonly("pressure_seconds", [](PySimulation& s) { return s.sim->pressureSeconds(); },
                               "wall seconds [s] spent in the pressure solves since the simulation was built "
                               "(integrator 'projection'; else 0)")
        .def_property_readonly("pressure_cells", [](PySimulation& s) { return s.sim->lastPressureCells(); },
                               "cells of the last pressure solve (integrator 'projection'; else 0)")
        .def("collider_distances", [](PySimulation& s, py::array_t<double, py::array::c_style | py::array::forcecast> x) {
            if (x.ndim() != 2 || x.shape(1) != 3) throw DomainError("collider_distances: points must be n by 3");
            const auto n = static_cast<std::size_t>(x.shape(0));
            std::vector<double> phi;
            withoutGil([&] { phi = s.sim->colliderDistances(x.data(), n); });
            const auto k = static_cast<py::ssize_t>(s.sim->numColliders());
            py::array_t<double> out({static_cast<py::ssize_t>(n), k});
            std::copy(phi.begin(), phi.end(), out.mutable_data());
            return out;
        }, py::arg("points"),
             "(n, colliders) signed distances [m] (negative inside) of the points [m] to each collider, posed at the "
             "current time")
        .def_property_readonly("positions", [](py::object self) {
            auto& s = self.cast<PySimulation&>();
            auto& x = s.sim->positions();
            return view(self, x.empty() ? nullptr : x[0].data(), {py::ssize_t(x.size()), 3}, {sizeof(Vec3), 8});
        }, "(n, 3) positions [m], a writable zero-copy view")
        .def_property_readonly("velocities", [](py::object self) {
            auto& s = self.cast<PySimulation&>();
            auto& v = s.sim->velocities();
            return view(self, v.empty() ? nullptr : v[0].data(), {py::ssize_t(v.size()), 3}, {sizeof(Vec3), 8});
        }, "(n, 3) velocities [m/s], a writable zero-copy view")
        .def_property_readonly("ids", [](py::object self) {
            auto& s = self.cast<PySimulation&>();
            auto& id = s.sim->ids();
            return py::array_t<std::uint64_t>({py::ssize_t(id.size())}, {py::ssize_t(8)}, id.data(), self);
        }, "(n,) persistent particle ids: the arrays are re-sorted by grid block during advance(), so track "
           "particles by id")
        .def_property_readonly("J", [](py::object self) {
            auto& s = self.cast<PySimulation&>();
            auto& j = s.sim->J();
            return view(self, j.data(), {py::ssize_t(j.size())}, {8});
        }, "(n,) det F [-]")
        .def_property_readonly("mass", [](PySimulation& s) {
            const std::size_t n = s.sim->positions().size();
            py::array_t<double> out({py::ssize_t(n)});
            double* o = out.mutable_data();
            for (std::size_t p = 0; p < n; ++p) o[p] = s.sim->mass(p);
            return out;
        }, "(n,) particle masses [kg], a copy: V0 times the density of each particle's initial mixture")
        .def_property_readonly("kirchhoff_stress", [](PySimulation& s) {
            const std::size_t n = s.sim->positions().size();
            py::array_t<double> out({py::ssize_t(n), py::ssize_t(3), py::ssize_t(3)});
            double* o = out.mutable_data();
            for (std::size_t p = 0; p < n; ++p) { // computed from each particle's state (solver.h, stress)
                const Mat3 t = s.sim->stress(p);
                for (int r = 0; r < 3; ++r)
                    for (int c = 0; c < 3; ++c) o[9 * p + 3 * r + c] = t(r, c);
            }
            return out;
        }, "(n, 3, 3) Kirchhoff stress tau [Pa], a copy computed from the particles' J, b̄^e and parameters")
        .def_property_readonly("mixture", [](py::object self) {
            return mixtureView(self, self.cast<PySimulation&>().sim->mixture());
        }, "(n, K) initial mixing ratios alpha_p [-]")
        .def_property_readonly("dynamic_mixture", [](py::object self) {
            return mixtureView(self, self.cast<PySimulation&>().sim->dynamicMixture());
        }, "(n, K) dynamic mixing ratios of eq. (44) [-]")
        .def_property_readonly("parameters", [](PySimulation& s) {
            const std::size_t n = s.sim->positions().size();
            py::array_t<double> out({py::ssize_t(n), py::ssize_t(5)});
            double* o = out.mutable_data();
            for (std::size_t p = 0; p < n; ++p) {
                const EhbParams e = s.sim->params(p);
                const double row[5] = {e.kappa, e.mu, e.sigmaY, e.eta, e.h};
                std::copy(row, row + 5, o + 5 * p);
            }
            return out;
        }, "(n, 5) model-space kappa [Pa], mu [Pa], sigma_Y [Pa], eta [Pa s^h], h [-] per particle")
        .def_property_readonly("affine", [](py::object self) {
            auto& s = self.cast<PySimulation&>();
            auto& b = s.sim->affine();
            return view(self, b.empty() ? nullptr : b[0].data(), {py::ssize_t(b.size()), 3, 3},
                        {sizeof(Mat3), 8, 24});
        }, "(n, 3, 3) APIC affine matrices B_p [m^2/s], a writable zero-copy view");
}

} // namespace bindings
} // namespace saucepan
