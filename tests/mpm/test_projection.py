"""solver.integrator "projection" (docs/solver.md, The projection integrator): the volumetric stress as a pressure
solve on the grid. The checks of the explicit path that carry over: a column at rest with its hydrostatic pressure,
the volume of a falling, splashing block, rigid rotation (Newtonian Couette and Poiseuille flow run for both
integrators in test_physics.py); and what is its own:
the time step follows the shear wave speed, results are bit-identical for 1 and 2 threads and after a resume, and a
solve that does not converge fails with the field to change."""

import json

import numpy as np
import pytest

from saucepan import _core
from saucepan.errors import InputError
from tests.helpers import film_fill, material, run_cli, simulation, tiny_nozzle_scene, write_scene

RHO = 1000.0  # [kg/m^3]
G = 9.81      # [m/s^2]


def column(kappa, integrator="projection", height_cells=10, **solver):
    """A 16 x 16 mm column of water-like sauce, height_cells cells of 2 mm deep, on a sticky floor in slip walls."""
    dx = 0.002
    H, L = height_cells * dx, 8 * dx
    m = material("W", h=1.0, eta=1.0, sigma_y=0.0, density=RHO, kappa=kappa, mu=1e5)
    sim = simulation([m], {"min": [0, 0, 0], "max": [L, L, 2 * H], "cell_size": dx, "gravity": [0, 0, -G],
                           "walls": {"default": "slip", "z-": "sticky"}},
                     fills=[{"shape": "box", "min": [0, 0, 0], "max": [L, L, H], "mixture": {"W": 1},
                             "jitter": 0.0}],
                     solver={"moduli_scale": 0.01, "integrator": integrator, **solver})
    return sim, dx, H


def test_hydrostatic_column_stays_at_rest_with_rho_g_depth():
    # kappa 1e11 Pa (x 0.01): nearly incompressible; the explicit path would need dt ~ 2e-6 s, this one takes dt_max
    sim, dx, H = column(1e11)
    sim.advance(0.05)
    assert sim.core.substeps <= 51  # dt_max = 1 ms: not bound by the bulk wave speed (c = 3.2 km/s)
    x = sim.positions
    assert np.abs(sim.velocities).max() < 1e-6  # [m/s]: at rest (gravity is balanced by the pressure)
    depth = H - (np.floor(x[:, 2] / dx) + 0.5) * dx  # [m] of each particle's cell centre
    p = sim.core.pressure_at(x)
    assert p / (RHO * G * depth) == pytest.approx(1.0, abs=1e-3)
    assert sim.core.pressure_iterations > 1
    # the explicit path's pressure query is 0: it has none
    e, _, _ = column(1e6, integrator="explicit", height_cells=4)
    e.advance(0.002)
    assert not e.core.pressure_at(e.positions).any()


def test_compressible_column_settles_to_the_same_pressure():
    """With the presets' kappa (1e6 Pa x 0.01) the column compresses by p / kappa and settles, its pressure still
    rho g (the mass above), and sum J V0 is the compressed volume."""
    sim, dx, H = column(1e6)
    sim.advance(0.3)
    assert np.abs(sim.velocities).max() < 2e-3
    J = np.asarray(sim.J)
    # mean pressure rho g H / 2 [Pa] over kappa = 1e4 Pa: the column's mean compression
    assert 1 - J.mean() == pytest.approx(RHO * G * H / 2 / 1e4, rel=0.1)


def _block_volume(integrator):
    """A 2 x 2 x 2 cm block dropped from 2 cm onto a sticky floor (water-like, eta 0.05 Pa s): sum_p J_p V0_p
    relative to its start, its extremes over 0.25 s (impact and splash)."""
    dx = 0.002
    m = material("W", h=1.0, eta=0.05, sigma_y=0.0, density=RHO)
    sim = simulation([m], {"min": [0, 0, 0], "max": [0.06, 0.06, 0.06], "cell_size": dx, "gravity": [0, 0, -G],
                           "walls": {"default": "separate", "z-": "sticky"}},
                     fills=[{"shape": "box", "min": [0.02, 0.02, 0.02], "max": [0.04, 0.04, 0.04],
                             "mixture": {"W": 1}}],
                     solver={"moduli_scale": 0.1, "integrator": integrator})
    v0 = float(np.sum(sim.J))  # equal V0 per particle
    ratios, speeds = [], []
    while sim.time < 0.25 - 1e-9:
        sim.advance(0.01)
        ratios.append(float(np.sum(sim.J)) / v0)
        speeds.append(float(np.abs(sim.velocities).max()))
    return np.array(ratios), max(speeds), sim


@pytest.mark.slow
def test_volume_of_a_falling_splashing_block_within_1_percent():
    ratios, vmax, sim = _block_volume("projection")
    assert vmax > 0.5  # it fell (sqrt(2 g 2 cm) = 0.63 m/s at impact) and splashed
    assert np.abs(ratios - 1).max() < 0.01
    # spread on the floor, not bounced back up as a block (with the default shear modulus rule, 25 Pa for this
    # water-like sauce, a splash's single drop may fly above 2 cm: measured 2.07 cm)
    z = sim.positions[:, 2]
    assert np.percentile(z, 99) < 0.02 and z.mean() < 0.008, (np.percentile(z, 99), z.mean())


def test_stable_dt_follows_the_shear_wave_speed():
    """dt = C dx / (sqrt(mu / rho) + max|v|) for 'projection', C dx / (sqrt((kappa + 4 mu / 3) / rho) + max|v|)
    for 'explicit' (at rest, J = 1)."""
    for integ, c in (("projection", np.sqrt(1e3 / RHO)), ("explicit", np.sqrt((1e4 + 4e3 / 3) / RHO))):
        sim, dx, _ = column(1e6, integrator=integ, height_cells=4)
        assert sim.core.stable_dt() == pytest.approx(0.5 * dx / c, rel=1e-12), integ


def _spin(integrator):
    """A ball spinning at 5 rad/s in zero gravity, reaching no wall, for 0.05 s: its angular momentum about its
    centre of mass [kg m^2/s] before and after, and after, L / I and the rate fitted to the velocities,
    sum (r x v)_z / sum r_xy^2 [rad/s] (lower: APIC keeps part of the spin in B_p, and the ball swells)."""
    dx, w = 0.002, 5.0  # [m], [rad/s]
    m = material("R", h=1.0, eta=0.5, sigma_y=0.0, density=RHO)
    sim = simulation([m], {"min": [0, 0, 0], "max": [0.04, 0.04, 0.04], "cell_size": dx, "gravity": [0, 0, 0]},
                     fills=[{"shape": "sphere", "center": [0.02, 0.02, 0.02], "radius": 0.01, "mixture": {"R": 1}}],
                     solver={"moduli_scale": 0.1, "integrator": integrator})
    sim.velocities[:] = np.cross([0, 0, w], sim.positions - 0.02)

    def spin():
        c = np.average(sim.positions, axis=0, weights=sim.mass)
        r = sim.positions - c
        L = (np.array(sim.core.total_angular_momentum) - np.cross(c, sim.core.total_momentum))[2]
        rr = r[:, 0] ** 2 + r[:, 1] ** 2
        return L, L / np.sum(sim.mass * rr), np.sum(np.cross(r, sim.velocities)[:, 2]) / np.sum(rr)

    L0, _, _ = spin()
    sim.advance(0.05)
    return (L0,) + spin()


def test_rigid_rotation_is_kept():
    """Rigid motion has no divergence, so the pressure leaves it alone: angular momentum is kept to round-off, and
    the spin is the explicit path's within 0.5%."""
    L0, L1, rate, fitted = _spin("projection")
    assert L1 == pytest.approx(L0, rel=1e-9)
    assert rate == pytest.approx(5.0, rel=0.02)
    _, _, e_rate, e_fitted = _spin("explicit")
    assert rate == pytest.approx(e_rate, rel=0.005) and fitted == pytest.approx(e_fitted, rel=0.005)


def _nozzle_run(threads, frames=20):
    from saucepan.sim import Simulation
    d = tiny_nozzle_scene(frame_end=frames)
    d["solver"] = {**d.get("solver", {}), "integrator": "projection", "threads": threads}
    sim = Simulation(d)
    sim.advance(frames / d["time"]["fps"])
    return sim


def test_bit_identical_run_to_run_and_for_1_and_2_threads():
    runs = [_nozzle_run(t) for t in (1, 2, 2)]
    assert runs[0].core.num_particles > 100 and runs[0].core.pressure_iterations > 0
    arrays = [(s.ids.copy(), s.positions.copy(), s.velocities.copy(), np.array(s.J), s.dynamic_mixture.copy(),
               s.core.pressure_at(s.positions)) for s in runs]
    for other in arrays[1:]:
        for a, b in zip(arrays[0], other):
            assert np.array_equal(a, b)


def test_a_pressure_solve_that_does_not_converge_names_the_field(tmp_path):
    sim, _, _ = column(1e11, pressure_max_iterations=3)
    with pytest.raises(_core.InstabilityError, match=r"solver\.pressure_max_iterations"):
        sim.advance(0.01)
    d = tiny_nozzle_scene(frame_end=3)
    d["solver"] = {**d.get("solver", {}), "integrator": "projection", "pressure_max_iterations": 1,
                   "pressure_tolerance": 1e-9, "pressure_preconditioner": "jacobi"}  # IC(0) is exact on a few cells
    scene = write_scene(tmp_path, d)
    r = run_cli("bake", str(scene), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    errors = [line for line in r.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("saucepan: error: ") and "Traceback" not in r.stderr
    assert "solver.pressure_max_iterations" in errors[0] and "did not converge" in errors[0]


def test_bad_integrator_is_refused():
    with pytest.raises(InputError, match=r"solver\.integrator.*'explicit', 'projection'|solver\.integrator.*explicit"):
        column(1e6, integrator="implicit")


@pytest.mark.slow
@pytest.mark.parametrize("labels", [["Ho_b"], ["My_b"], ["Ho_b", "My_b"]], ids=["Ho_b", "My_b", "50:50"])
def test_rheometer_reproduces_the_flow_curve(labels, library):
    """The virtual rheometer (planar Couette, saucepan.rheometer) on the projection path, its default: within 0.5%
    of sigma_Y + eta rate^h at 2-100 /s (measured with the shear modulus rule at each rate: at most 0.02% for the
    50:50 blend; the explicit path 0.21%, 0.05% and 0.14%), in no more substeps than explicit (the rule at the
    measured rate gives the explicit path's stiffness, mu = tau / 0.02, so the shear waves and the steps are the
    same; the explicit path's kappa is scaled down with mu to keep them so)."""
    from saucepan import blend, rheometer

    mats = [library.resolve(m) for m in labels]
    w = [1.0 / len(labels)] * len(labels)
    b = blend(mats, w)
    rates = [2, 5, 10, 30, 100]
    rows = rheometer.measure(mats, w, rates, threads=1, integrator="projection")
    for row in rows:
        assert row.stress == pytest.approx(b.sigma_y + b.eta * row.rate ** b.h, rel=0.005), row
    explicit = rheometer.measure(mats, w, rates[-1:], threads=1, integrator="explicit")[0]
    assert rows[-1].substeps <= explicit.substeps


@pytest.mark.slow
def test_kill_9_then_resume_gives_the_frames_of_an_uninterrupted_bake(tmp_path):
    """The projection keeps no state between substeps (CG starts from p = 0), so a bake killed mid-way and resumed
    from its checkpoint writes the states of an uninterrupted one (bake.json's state hashes)."""
    import signal

    from tests.bake.test_bake import _bake_proc, _wait_for_frames, scene, states

    d = scene(solver={"moduli_scale": 0.1, "integrator": "projection"})
    ref = tmp_path / "reference"
    r = run_cli("bake", write_scene(tmp_path, d, "ref.json"), "--out", ref)
    assert r.returncode == 0, r.stderr
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    proc = _bake_proc(p, out)
    _wait_for_frames(out, 5, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    done = json.loads((out / "bake.json").read_text())["completed"]
    assert 5 <= len(done) < 12
    r = run_cli("bake", p, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "resuming from the checkpoint of frame" in r.stderr
    assert states(out) == states(ref) and len(states(ref)) == 12


FILM = (1e-3, 5e-3, 1.0, 2.0)  # the film tests' cell [m], thickness H [m], viscosity eta [Pa s], drive g_x [m/s^2]


def _film(integrator, alpha_deg, **solver):
    """A Newtonian film 5 cells thick on a sticky plane collider tilted alpha about x through the grid nodes at
    y = 12, z = 9 mm (at 0 degrees a plane of nodes; else the plane cuts cells), driven along x (periodic) by
    g_x = 2 m/s^2, gravity's rest pressing it onto the plane. Returns the simulation, a point of the plane [m], its
    normal and the direction in it across the flow."""
    dx, H, eta, gx = FILM
    a = np.radians(alpha_deg)
    n = np.array([0.0, np.sin(a), np.cos(a)])  # the plane's normal, out of the solid
    t = np.cross(n, [1.0, 0.0, 0.0])  # in the plane, across the flow
    Lx, Ly, Lz = 8 * dx, 24 * dx, 24 * dx
    p0 = np.array([0.0, Ly / 2, Lz / 2 - 3 * dx])
    sim = simulation([material("N", h=1.0, eta=eta, sigma_y=0.0, density=RHO)],
                     {"min": [0, 0, 0], "max": [Lx, Ly, Lz], "cell_size": dx,
                      "gravity": list(np.array([gx, 0, 0]) - G * n),
                      "walls": {"default": "slip", "x-": "periodic", "x+": "periodic"}},
                     fills=[{**film_fill(p0, n, H, Lx, Ly), "mixture": {"N": 1}}],
                     colliders=[{"shape": "plane", "point": list(p0), "normal": list(n), "boundary": "sticky"}],
                     solver={"moduli_scale": 0.1, "integrator": integrator, **solver})
    return sim, p0, n, t


def _slanted_film(integrator, alpha_deg=30.0, T=0.3, **solver):
    """The film of _film after @a T [s]: per layer of distance d from the plane, the mean x velocity and the
    analytic (rho g_x / eta) (H d - d^2 / 2), both over the surface speed rho g_x H^2 / (2 eta)."""
    dx, H, eta, gx = FILM
    sim, p0, n, t = _film(integrator, alpha_deg, **solver)
    sim.advance(T)
    x, v = sim.positions, sim.velocities
    d = (x - p0) @ n
    mid = np.abs((x - p0) @ t) < 6 * dx  # away from the side walls
    us = RHO * gx * H ** 2 / (2 * eta)
    layer = np.digitize(d, np.linspace(0, H, 6)) - 1
    exact = RHO * gx / eta * (H * d - d ** 2 / 2)
    sim_u = np.array([v[mid & (layer == i), 0].mean() for i in range(5)]) / us
    exact_u = np.array([exact[mid & (layer == i)].mean() for i in range(5)]) / us
    return sim_u, exact_u


@pytest.mark.slow
def test_newtonian_film_on_a_slanted_sticky_plane_against_its_profile():
    """Across the film's 5 layers within 0.2 of the surface speed, its top within 20%, and a shear profile. A sticky
    collider acts on the nodes inside it and on it, so on a tilted plane the no-slip surface lies up to a cell inside
    the solid and the film slides (measured at 30 degrees and 0.3 s: top 1.140 against 0.985, bottom layer 0.311
    against 0.167, the same at 0.05 s; explicit 1.286 at 0.25 s; at 45 degrees 1.070 and 1.008, docs/solver.md).
    Before the nodes on the surface took the condition, the film read closer to its profile here (top 1.048), partly
    because more particles sank into the plane and stuck on it as a still layer (from 160 of 8864 at 0.01 s to 544
    at 0.25 s; now 144 to 368, and 96 throughout with "explicit").
    Those figures are for the material's own mu (1e4 Pa here: elastic_strain 0). With the default shear modulus rule
    (mu = 500 Pa for eta = 1 Pa s at 10 /s) the film slides more on the staircase of sticky nodes: top 1.219 against
    0.985, bottom layer 0.420 against 0.162 (issue 29, boundaries at the true surface: not done)."""
    sim_u, exact_u = _slanted_film("projection", elastic_strain=0)
    assert np.abs(sim_u - exact_u).max() < 0.2, (sim_u, exact_u)
    assert sim_u[-1] == pytest.approx(exact_u[-1], rel=0.20)
    assert np.all(np.diff(sim_u) > 0)  # a shear profile, fastest at the top
    sim_u, exact_u = _slanted_film("projection")  # the default: held where it is, so that it gets no worse
    assert np.abs(sim_u - exact_u).max() < 0.28, (sim_u, exact_u)
    assert sim_u[-1] == pytest.approx(exact_u[-1], rel=0.25)
    assert np.all(np.diff(sim_u) > 0)


@pytest.mark.parametrize("integrator", ["explicit", "projection"])
def test_a_sticky_plane_through_a_plane_of_nodes_holds_the_film(integrator):
    """The same film on a sticky plane collider laid through a plane of grid nodes (0 degrees: z = 9 mm with 1 mm
    cells). The nodes on the surface take its condition, as a sticky domain wall's do, so the no-slip surface is the
    plane itself: every layer within 0.1 of the analytic profile and the film keeps its 5 layers. When only the
    nodes strictly inside took it, no node the sauce reaches was held: with "explicit" the film slid as a whole
    (its bottom layer at 3.8 times the analytic surface speed), with "projection" it sank into the plane and lost
    its top 2 layers within 0.25 s."""
    sim_u, exact_u = _slanted_film(integrator, alpha_deg=0.0, T=0.1)
    assert np.all(np.isfinite(sim_u)), sim_u  # no layer emptied
    assert np.abs(sim_u - exact_u).max() < 0.1, (sim_u, exact_u)
    assert np.all(np.diff(sim_u) > 0)


@pytest.mark.slow
def test_the_projection_keeps_the_film_off_a_sticky_plane_through_grid_nodes():
    """At 45 degrees the plane passes through a diagonal plane of grid nodes (y + z = 21 mm). The particles within
    0.05 mm of it (the fill's bottom layer) stay as many from 0.01 s to 0.25 s, as with "explicit" (672 of 8864
    throughout).
    When only the nodes strictly inside took the condition, the projection's film sank onto the plane: 1072 lay on
    it at 0.25 s."""
    sim, p0, n, _ = _film("projection", 45.0)
    sim.advance(0.01)
    before = int((((sim.positions - p0) @ n) < 5e-5).sum())
    sim.advance(0.24)
    after = int((((sim.positions - p0) @ n) < 5e-5).sum())
    assert after <= before * 1.02, (before, after)


def test_bit_identical_for_1_and_2_threads_when_the_solve_runs_in_parallel():
    """From 4096 cells on the pressure solve runs in parallel (below, on the calling thread): a 16 x 16 x 17-cell
    block splashing in a box, 4352 cells, a few substeps with 1 and with 2 threads."""
    dx = 0.002
    runs = []
    for threads in (1, 2):
        m = material("W", h=1.0, eta=0.1, sigma_y=0.0, density=RHO)
        sim = simulation([m], {"min": [0, 0, 0], "max": [0.04, 0.04, 0.04], "cell_size": dx, "gravity": [0, 0, -G],
                               "walls": {"default": "slip", "z-": "sticky"}},
                         fills=[{"shape": "box", "min": [0.004, 0.004, 0.0], "max": [0.036, 0.036, 0.034],
                                 "mixture": {"W": 1}}],
                         solver={"moduli_scale": 0.1, "integrator": "projection", "threads": threads})
        sim.velocities[:, 0] = 0.1 * np.sin(200 * sim.positions[:, 2])  # something to project
        for _ in range(4):
            sim.core.substep()
        assert sim.core.pressure_cells >= 4096 and sim.core.pressure_iterations > 2
        runs.append((sim.positions.copy(), sim.velocities.copy(), np.array(sim.J), sim.core.pressure_at(sim.positions)))
    for a, b in zip(*runs):
        assert np.array_equal(a, b)


def test_shear_modulus_by_the_elastic_strain_rule(library):
    """solver.elastic_strain: every constituent's mu is its measured flow stress at solver.reference_rate over the
    strain, sigma_y + eta rate^h over elastic_strain [Pa], whatever moduli_scale says (which still scales kappa);
    a mixture's is the mass-fraction average, and the projection's step follows the new shear wave speed."""
    def dam(solver):
        from saucepan.sim import Simulation
        return Simulation({"domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002},
                           "solver": {"integrator": "projection", "moduli_scale": 0.1, **solver},
                           "fills": [{"shape": "box", "min": [0, 0, 0], "max": [0.01, 0.02, 0.01],
                                      "mixture": {"Ho": 1}},
                                     {"shape": "box", "min": [0.01, 0, 0], "max": [0.02, 0.02, 0.01],
                                      "mixture": {"My": 1}}]})
    ho, my = library.resolve("Ho"), library.resolve("My")
    rule = {m.label: (m.sigma_y + m.eta * 8.0 ** m.h) / 0.02 for m in (ho, my)}  # [Pa]
    sim = dam({"elastic_strain": 0.02, "reference_rate": 8.0})
    mu = np.unique(np.asarray(sim.core.parameters)[:, 1])
    # a blending scene stores each particle's blended parameters as float (docs/solver.md, Memory): 1e-7 relative
    assert mu == pytest.approx(sorted(rule.values()), rel=1e-6)
    kappa = np.unique(np.asarray(sim.core.parameters)[:, 0])
    assert kappa == pytest.approx([0.1 * ho.kappa], rel=1e-6)  # kappa keeps moduli_scale
    c = max(np.sqrt(rule[m.label] / m.density) for m in (ho, my))  # [m/s]
    assert sim.core.stable_dt() == pytest.approx(0.5 * 0.002 / c, rel=1e-7)  # from the particles' float mu
    assert rule["My"] < 0.1 * my.mu  # mayonnaise: 7.4e3 Pa against the presets' 1e5 x 0.1
    with pytest.raises(InputError, match=r"solver\.elastic_strain"):
        dam({"elastic_strain": 0.9})


def test_projection_step_follows_the_particles_own_shear_wave_speed(library):
    """'projection': c is the fastest shear wave of the sauce there is, sqrt(mu_p / rho_p) over the particles (a
    blend's mu is the mass-fraction average, its density the mixture's), and of the sauce the emitters add; not the
    stiffest constituent's of the scene. With labels each particle is pure, so the stiffer constituent's counts.
    The explicit path keeps its bound over the constituents."""
    from saucepan.sim import Simulation

    dx = 0.002  # [m]
    ho, my = library.resolve("Ho"), library.resolve("My")
    mu = 0.1 * my.mu  # [Pa]: both presets carry the paper's mu = 1e5 Pa, times moduli_scale
    assert ho.mu == my.mu

    def sim(blending="nonlinear", fills=(), emitters=(), integrator="projection"):
        return Simulation({"domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": dx},
                           "blending": blending,
                           "solver": {"integrator": integrator, "moduli_scale": 0.1, "elastic_strain": 0},
                           "materials": ["Ho", "My"], "fills": list(fills), "emitters": list(emitters)})

    mix = {"Ho": 0.5, "My": 0.5}
    fill = {"shape": "box", "min": [0, 0, 0], "max": [0.02, 0.02, 0.006], "mixture": mix}
    rho_blend = 1.0 / (0.5 / ho.density + 0.5 / my.density)  # [kg/m^3], the mixture's (mass fractions)
    c_blend, c_my = np.sqrt(mu / rho_blend), np.sqrt(mu / my.density)  # [m/s]
    assert c_blend < 0.95 * c_my  # 0.91
    assert sim(fills=[fill]).core.stable_dt() == pytest.approx(0.5 * dx / c_blend, rel=1e-7)
    # random labels: pure honey and pure mayo particles, the mayo's wave is the fastest
    assert sim("labels", fills=[fill]).core.stable_dt() == pytest.approx(0.5 * dx / c_my, rel=1e-12)
    # no particle yet: the emitters' sauce sets c (and their speed is in max |v|)
    nozzle = {"center": [0.01, 0.01, 0.015], "direction": [0, 0, -1], "radius": 0.003, "speed": 0.1}
    for m, c in ((mix, c_blend), ({"My": 1}, c_my)):
        s = sim(emitters=[dict(nozzle, mixture=m)])
        assert s.num_particles == 0
        assert s.core.stable_dt() == pytest.approx(0.5 * dx / (c + 0.1), rel=1e-12)
    # explicit: over the constituents, as before
    c_exp = np.sqrt((0.1 * my.kappa + 4.0 / 3.0 * mu) / my.density)
    assert sim(fills=[fill], integrator="explicit").core.stable_dt() == pytest.approx(0.5 * dx / c_exp, rel=1e-12)


@pytest.mark.slow
def test_default_scene_takes_4x_fewer_substeps_at_frame_30_and_keeps_its_volume():
    """The default scene (nozzle_honey50_mayo50.preview) to frame 30 with both integrators: with the shear modulus
    rule (elastic_strain 0.02 at 8 /s, docs/solver.md) the projection takes <= 120 substeps at frame 30, at least 4
    times fewer than the explicit path (measured 102 against 460), and sum J_p V0_p stays within 1% of its start for
    both (measured 2.5e-4 and 4.4e-4). The projection keeps every particle's volume too: J_p within 3% of 1 on every
    frame (measured 0.987-1.005; the explicit path's, with the presets' kappa, 0.706-1.092)."""
    import copy
    from pathlib import Path

    from saucepan.scene import load_scene
    from saucepan.sim import Simulation

    scene = load_scene(Path(__file__).resolve().parents[2] / "presets" / "scenes" / "nozzle_honey50_mayo50.preview.json")
    got = {}
    for integrator, extra in (("explicit", {}), ("projection", {"elastic_strain": 0.02, "reference_rate": 8.0})):
        data = copy.deepcopy(scene.data)
        data["solver"].update(integrator=integrator, **extra)
        sim = Simulation(data)
        worst = spread = 0.0
        for frame in range(scene.frame_start + 1, 31):
            s0 = sim.core.substeps
            sim.advance(1.0 / scene.fps)
            worst = max(worst, abs(float(np.mean(sim.J)) - 1.0))  # every V0 is (dx/2)^3
            spread = max(spread, float(np.max(np.abs(np.asarray(sim.J) - 1.0))))
        got[integrator] = (sim.core.substeps - s0, worst, spread)
    (n_exp, v_exp, _), (n_proj, v_proj, j_proj) = got["explicit"], got["projection"]
    assert n_proj <= 120, got
    assert n_exp >= 4 * n_proj, got
    assert v_exp < 0.01 and v_proj < 0.01, got
    assert j_proj < 0.03, got


def _splash(preconditioner, threads=1, periodic_y=False):
    """A block of water-like sauce splashing in a box (slip walls, sticky floor), kicked so that there is something
    to project; 10 substeps with solver.pressure_preconditioner @a preconditioner. @a periodic_y: the box 8 cells
    wide (the fewest a periodic axis takes) and periodic in y, filled across it (the factor's rows wrap)."""
    dx = 0.002
    ny = 8 * dx if periodic_y else 0.02
    walls = {"default": "slip", "z-": "sticky", **({"y-": "periodic", "y+": "periodic"} if periodic_y else {})}
    m = material("W", h=1.0, eta=0.1, sigma_y=0.0, density=RHO)
    sim = simulation([m], {"min": [0, 0, 0], "max": [0.024, ny, 0.024], "cell_size": dx, "gravity": [0, 0, -G],
                           "walls": walls},
                     fills=[{"shape": "box", "min": [0.004, 0.0 if periodic_y else 0.004, 0.0],
                             "max": [0.02, ny if periodic_y else 0.016, 0.016], "mixture": {"W": 1}}],
                     solver={"pressure_preconditioner": preconditioner, "threads": threads})
    sim.velocities[:, 0] = 0.1 * np.sin(300 * sim.positions[:, 2])
    iterations = []
    for _ in range(10):
        sim.core.substep()
        iterations.append(sim.core.pressure_iterations)
    return sim, iterations


@pytest.mark.parametrize("periodic_y", [False, True], ids=["box", "periodic in y"])
def test_incomplete_cholesky_solves_the_same_system_in_fewer_iterations(periodic_y):
    """solver.pressure_preconditioner (docs/solver.md, The preconditioner): IC(0) of the assembled cell matrix gives
    the pressures of the Jacobi-preconditioned solve to the solve's tolerance, in at least 2.5 times fewer CG
    iterations (measured 3.4-3.9 on the shipped scenes); a factor that is not S's (a wrong entry, a lost coupling)
    leaves CG converging to the same answer but no faster than Jacobi, or fails the comparison."""
    ic, it_ic = _splash("incomplete_cholesky", periodic_y=periodic_y)
    ja, it_ja = _splash("jacobi", periodic_y=periodic_y)
    assert ic.core.pressure_cells > 50 and min(it_ja) > 5
    p_ic, p_ja = ic.core.pressure_at(ic.positions), ja.core.pressure_at(ja.positions)
    scale = np.abs(p_ja).max()
    assert scale > 1.0  # [Pa]: a real pressure field
    assert np.abs(p_ic - p_ja).max() <= 1e-3 * scale, np.abs(p_ic - p_ja).max() / scale
    assert np.abs(ic.positions - ja.positions).max() < 1e-9  # [m]
    assert sum(it_ja) >= 2.5 * sum(it_ic), (it_ja, it_ic)
    assert ic.core.pressure_iterations_total == sum(it_ic) and ic.core.pressure_seconds > 0


def test_incomplete_cholesky_is_bit_identical_for_1_and_2_threads():
    runs = [_splash("incomplete_cholesky", threads=t)[0] for t in (1, 2)]
    for a, b in zip(*[(s.positions.copy(), s.velocities.copy(), np.array(s.J), s.core.pressure_at(s.positions))
                      for s in runs]):
        assert np.array_equal(a, b)


def test_a_bad_preconditioner_is_refused():
    with pytest.raises(InputError, match=r"solver\.pressure_preconditioner.*incomplete_cholesky.*jacobi"):
        _splash("ilu")
