"""Scene pieces: fill volumes (box, sphere, mesh), the nozzle emitter, static and moving colliders, wall friction."""

import numpy as np
import pytest

from saucepan import _core
from saucepan.sim import Simulation

DX = 0.002
DOMAIN = {"min": [0, 0, 0], "max": [0.064, 0.064, 0.064], "cell_size": DX, "gravity": [0, 0, 0]}


def cube_mesh(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0], [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]]
    t = [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5],
         [0, 4, 7], [0, 7, 3]]
    return v, t


def uv_sphere(c, r, n=24):
    verts = [[c[0], c[1], c[2] + r]]
    for i in range(1, n):
        th = np.pi * i / n
        for j in range(2 * n):
            ph = np.pi * j / n
            verts.append([c[0] + r * np.sin(th) * np.cos(ph), c[1] + r * np.sin(th) * np.sin(ph), c[2] + r * np.cos(th)])
    verts.append([c[0], c[1], c[2] - r])
    tris = []
    m = 2 * n
    for j in range(m):
        tris.append([0, 1 + j, 1 + (j + 1) % m])
    for i in range(n - 2):
        for j in range(m):
            a, b = 1 + i * m + j, 1 + i * m + (j + 1) % m
            tris += [[a, a + m, b], [b, a + m, b + m]]
    last = len(verts) - 1
    for j in range(m):
        a, b = 1 + (n - 2) * m + j, 1 + (n - 2) * m + (j + 1) % m
        tris.append([a, last, b])
    return verts, tris


def fill(shape):
    return Simulation({"domain": DOMAIN, "fills": [{**shape, "mixture": {"My": 1}}]})


def test_box_fill_has_8_particles_per_cell():
    sim = fill({"shape": "box", "min": [0.01, 0.012, 0.014], "max": [0.03, 0.032, 0.03]})
    assert sim.num_particles == 8 * 10 * 10 * 8
    assert sim.positions.min(axis=0) == pytest.approx([0.01, 0.012, 0.014], abs=DX / 2)


def test_sphere_and_mesh_fills_match_their_volume():
    r = 0.012
    expect = 8 * 4 / 3 * np.pi * r ** 3 / DX ** 3
    assert fill({"shape": "sphere", "center": [0.032] * 3, "radius": r}).num_particles == pytest.approx(expect, rel=0.02)
    v, t = uv_sphere([0.032] * 3, r)
    mesh = fill({"shape": "mesh", "vertices": v, "triangles": t})
    assert mesh.num_particles == pytest.approx(expect, rel=0.03)
    v, t = cube_mesh([0.01, 0.012, 0.014], [0.03, 0.032, 0.03])
    assert fill({"shape": "mesh", "vertices": v, "triangles": t}).num_particles == pytest.approx(6400, rel=0.03)


def test_mesh_sdf_is_negative_inside_and_a_distance_outside():
    v, t = cube_mesh([0, 0, 0], [0.02, 0.02, 0.02])
    sdf = _core.mesh_sdf(np.array(v), np.array(t), 5e-4)
    assert sdf.phi([0.01, 0.01, 0.01]) < -0.009
    assert sdf.phi([0.0215, 0.01, 0.01]) == pytest.approx(0.0015, abs=3e-4)  # within the 4-voxel outer band


def test_emitter_injects_the_flow_rate_without_gaps_or_overlaps():
    radius, speed = 0.006, 0.2  # [m], [m/s]
    sim = Simulation({"domain": DOMAIN, "emitters": [{"center": [0.032, 0.032, 0.06], "direction": [0, 0, -1],
                                                      "radius": radius, "speed": speed, "stop": 0.1,
                                                      "mixture": {"Ho": 1}, "jitter": 0}]})
    sim.advance(0.1)
    rho = 1430.0
    expected = rho * np.pi * radius ** 2 * speed * 0.1  # rho Q t [kg]
    assert sim.total_mass == pytest.approx(expected, rel=0.05)
    # spacing: every particle's nearest neighbour sits about h = dx/2 away, none on top of another
    x = sim.positions[:1500]
    d = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(d, 1)
    nearest = d.min(axis=1)
    assert nearest.min() > 0.7 * DX / 2
    assert np.median(nearest) == pytest.approx(DX / 2, rel=0.1)
    n = sim.num_particles
    sim.advance(0.02)
    assert sim.num_particles == n  # it stops at its stop time


def emitted(jitter, radius=0.005, speed=0.2, seconds=0.125):
    """Positions [m] of what a nozzle pointing down (-z) at (0.032, 0.032, 0.06) emitted in @a seconds, before it
    moved (no gravity, one substep per layer or less), and the simulation's mass [kg]."""
    domain = {**DOMAIN, "gravity": [0, 0, 0]}
    sim = Simulation({"domain": domain, "emitters": [{"center": [0.032, 0.032, 0.06], "radius": radius,
                                                      "speed": speed, "mixture": {"Ho": 1}, "jitter": jitter}]})
    sim.advance(seconds)
    return sim.positions.copy(), sim.total_mass


def test_jittered_emission_fills_the_nozzle_disk_with_the_same_particles():
    """An unjittered nozzle extrudes straight columns of particles (a pile spreading under it stretches them into
    radial streaks with empty cells between: grooves in the steak scene's surface). With the default jitter every
    layer's points lie anywhere in their own lattice cells: seen along the nozzle, the particles of 25 layers cover
    the disk almost everywhere, while the lattice's cover the few spots of its two alternating layers. The particle
    count (so the mass emitted) does not depend on the jitter, and no jittered particle leaves the disk's
    cylinder or starts back inside the nozzle."""
    radius, h = 0.005, DX / 2
    lattice, m0 = emitted(0.0)
    jittered, m1 = emitted(1.0)
    assert len(jittered) == len(lattice) and m1 == m0
    r = np.hypot(jittered[:, 0] - 0.032, jittered[:, 1] - 0.032)
    assert r.max() <= radius + 1e-12 and jittered[:, 2].max() <= 0.06 + 1e-12

    def covered(x):  # fraction of the h/4 pixels (centred on the lattice's points) within radius - h hit
        pix = np.floor((x[:, :2] - 0.032) / (h / 4) + 0.5).astype(int)
        inside = [(i, j) for i in range(-40, 41) for j in range(-40, 41) if np.hypot(i, j) * h / 4 < radius - h]
        hit = set(map(tuple, pix))
        return sum(p in hit for p in inside) / len(inside)
    assert len(np.unique(np.round(lattice[:, 2] / h))) >= 24  # 25 layers of 0.125 s x 0.2 m/s / h
    assert covered(lattice) < 0.15   # 2 spots of 16 per lattice cell
    assert covered(jittered) > 0.7   # 25 random points per cell cover most of its 16 pixels (1 - e^(-25/16) = 0.79)


def test_flow_rate_sets_the_speed():
    q = 1e-5  # [m^3/s]: 0.127 m/s through a 5 mm nozzle
    sim = Simulation({"domain": DOMAIN, "emitters": [{"center": [0.032, 0.032, 0.06], "radius": 0.005,
                                                      "flow_rate": q, "mixture": {"Ho": 1}}]})
    sim.advance(0.1)
    assert sim.total_mass == pytest.approx(1430 * q * 0.1, rel=0.06)


def test_static_sphere_collider_holds_a_falling_block():
    c, r = [0.032, 0.032, 0.02], 0.01
    sim = Simulation({"domain": {**DOMAIN, "gravity": [0, 0, -9.81]},
                      "fills": [{"shape": "box", "min": [0.026, 0.026, 0.034], "max": [0.038, 0.038, 0.046],
                                 "mixture": {"My": 1}}],
                      "colliders": [{"shape": "sphere", "center": c, "radius": r, "boundary": "sticky"}]})
    sim.advance(0.1)
    dist = np.linalg.norm(sim.positions - np.array(c), axis=1)
    assert dist.min() > r - 0.5 * DX  # nothing passes into the sphere
    assert sim.positions[:, 2].min() > 0.025  # it rests on top of the sphere, not on the floor


def test_moving_collider_stirs():
    """A cylinder 'spoon' moved round a circle by keyframes gives the sauce angular momentum in its sense."""
    times = np.linspace(0, 0.1, 21)
    ang = 2 * np.pi * times / 0.1 * 0.5  # half a turn
    centre = np.array([0.032, 0.032])
    pos = [[0.008 * np.cos(a), 0.008 * np.sin(a), 0.0] for a in ang]
    sim = Simulation({"domain": {**DOMAIN, "gravity": [0, 0, -9.81],
                                 "walls": {"default": "sticky"}},
                      "fills": [{"shape": "cylinder", "a": [0.032, 0.032, 0.0], "b": [0.032, 0.032, 0.02],
                                 "radius": 0.02, "mixture": {"Ho": 1}}],
                      "colliders": [{"shape": "cylinder", "a": [0.032, 0.032, 0.0], "b": [0.032, 0.032, 0.06],
                                     "radius": 0.003, "boundary": "sticky",
                                     "motion": {"times": list(times), "positions": pos}}],
                      "solver": {"moduli_scale": 0.01}})
    sim.advance(0.05)
    x, v = sim.positions, sim.velocities
    rel = x[:, :2] - centre
    Lz = np.sum(sim.mass * (rel[:, 0] * v[:, 1] - rel[:, 1] * v[:, 0]))
    assert Lz > 0
    # next to the spoon the sauce moves with it (sticky): speed ~ omega r = pi/0.1 * 0.008 = 0.25 m/s
    spoon = np.array([0.032 + 0.008 * np.cos(np.pi / 2), 0.032 + 0.008 * np.sin(np.pi / 2)])
    near = np.linalg.norm(x[:, :2] - spoon, axis=1) < 0.004
    assert near.sum() > 10
    assert np.mean(v[near, 0]) == pytest.approx(-np.pi / 0.1 * 0.008, rel=0.3)


@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_coulomb_friction_on_a_slip_floor(friction):
    """A block sliding on the floor keeps its speed without friction and slows by friction * g with it."""
    v0 = 0.3
    sim = Simulation({"domain": {**DOMAIN, "gravity": [0, 0, -9.81],
                                 "walls": {"default": "separate", "z-": {"boundary": "slip", "friction": friction}}},
                      "fills": [{"shape": "box", "min": [0.004, 0.02, 0.0], "max": [0.02, 0.04, 0.006],
                                 "mixture": {"My": 1}, "velocity": [v0, 0, 0]}],
                      "solver": {"moduli_scale": 0.1}})
    sim.advance(0.04)
    v = np.average(sim.velocities[:, 0], weights=sim.mass)
    drop = friction * 9.81 * 0.04  # Coulomb: dv = -friction g t [m/s]
    assert v0 - v == pytest.approx(drop, rel=0.25, abs=0.01)


@pytest.mark.slow
def test_a_moving_spoon_in_the_cup_scene_leaves_no_particle_inside_it():
    # The shipped cup scene (preview), its spoon's keyframes four times as fast: it plunges into the mayo and honey
    # by 0.1 s and circles through them. The grid's boundary conditions act on nodes, so without the particles'
    # push-out (docs/solver.md) sauce ends up inside the moving spoon; with it, every particle at every frame is
    # outside the spoon and the cup, up to the mesh distance field's interpolation (measured: at most 2 um inside,
    # 0.1% of the 2.4 mm cell)
    import json

    from saucepan.presets import builtin_dir
    from saucepan.scene import parse_scene

    path = builtin_dir() / "scenes" / "cup_spoon_mayo_honey.preview.json"
    raw = json.loads(path.read_text())
    spoon = raw["colliders"][1]
    assert "spoon" in spoon["file"]
    spoon["motion"]["times"] = [t / 4 for t in spoon["motion"]["times"]]
    scene = parse_scene(raw, base=path.parent, source=str(path))
    sim = scene.simulation()
    core = sim.core
    dx = raw["domain"]["cell_size"]
    touching = 0
    for frame in range(1, 13):  # 0.24 s at 50 fps
        sim.advance(1 / 50)
        phi = core.collider_distances(core.positions)  # [m], columns: cup, spoon
        assert phi.shape == (core.num_particles, 2)
        assert phi[:, 1].min() > -0.01 * dx, (frame, phi[:, 1].min(), int((phi[:, 1] < -0.01 * dx).sum()))
        assert phi[:, 0].min() > -0.01 * dx, (frame, phi[:, 0].min())
        touching = max(touching, int((phi[:, 1] < 0.5 * dx).sum()))
    assert touching > 200  # the spoon is in the sauce: hundreds of particles lie within half a cell of it
