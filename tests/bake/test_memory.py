"""The memory estimate (saucepan.bake.memory): its byte figures are the core's own, its particle count covers the
fills and emitters, and a bake that cannot fit is refused before it starts (unless --force)."""

import copy
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli.test_bad_input import BASE


def edit(f):
    d = copy.deepcopy(BASE)
    f(d)
    return d


def _active_blocks(sim, n, dx):
    """The grid's active blocks in an n x 2n x n cell domain of cells @a dx [m]: the blocks of 4^3 storage nodes (a
    ghost node below each wall) that hold particles, and their +1 neighbours inside the domain's n + 3 storage
    nodes per axis."""
    storage = np.floor(sim.positions / dx + 0.25).astype(int)  # first stencil node + 1 ghost
    occupied = np.unique(storage // 4, axis=0)
    reach = np.unique((occupied[:, None, :] + np.indices((2, 2, 2)).reshape(3, 8).T[None]).reshape(-1, 3), axis=0)
    last = (np.array([n, 2 * n, n]) + 3 + 3) // 4 - 1
    return int(np.all(reach <= last, axis=1).sum())


@pytest.mark.parametrize("blending", ["nonlinear", "labels"])
@pytest.mark.parametrize("labels", [["Ho"], ["Ho", "My"], ["Ho", "My", "To", "Oy", "Ms", "Bb", "Wo", "Ke"]])
def test_the_memory_formulas_are_the_cores(labels, blending):
    from saucepan.bake import FBAR_PARTICLE_BYTES, PROJECTION_PARTICLE_BYTES, grid_bytes, node_bytes, particle_bytes
    from saucepan.sim import Simulation

    for (n, dx, fill), (integrator, volume_ratio) in itertools.product(
            ((10, 0.002, 2), (7, 0.003, 2), (16, 0.002, 9)),
            (("projection", "cell"), ("explicit", "cell"), ("explicit", "particle"))):
        d = {"domain": {"min": [0, 0, 0], "max": [n * dx, 2 * n * dx, n * dx], "cell_size": dx},
             "blending": blending, "solver": {"integrator": integrator, "volume_ratio": volume_ratio},
             "fills": [{"shape": "box", "min": [0, 0, 0], "max": [fill * dx] * 3, "mixture": {m: 1 for m in labels}}]}
        sim = Simulation(d)
        core = sim.core
        mixing = "labels" if blending == "labels" else "blend"
        assert particle_bytes(len(labels), mixing) == core.bytes_per_particle
        assert core.grid_bytes == 0  # the grid is sparse: nothing before the first substep
        core.substep()
        active = _active_blocks(sim, n, dx)
        nodes = 64 * active * node_bytes(len(labels), mixing, integrator, volume_ratio)
        # the projection: each particle's cell slot; F-bar: that and its J at the substep's start
        per = PROJECTION_PARTICLE_BYTES if integrator == "projection" else FBAR_PARTICLE_BYTES
        nodes += per * sim.num_particles if (integrator, volume_ratio) != ("explicit", "particle") else 0
        # the node arrays with up to 1/4 more room, and the block lists (a few bytes per block)
        assert nodes <= core.grid_bytes <= 1.25 * nodes + 256 * active
        assert core.grid_bytes <= grid_bytes((n, 2 * n, n), len(labels), sim.num_particles, mixing, integrator,
                                             volume_ratio)


def test_the_grid_bytes_count_the_surface_tensions_arrays():
    """With surface tension the grid holds per node the force's scratch (the smoothed fraction, gradient, normal,
    velocity change, curvature marks, curvatures and column heights, and the nodes' volume: 204 bytes), and with a
    wetting solid also the fraction carried into it and each node's nearest solid (64 bytes more): core.grid_bytes
    counts them all (and so does the bake's memory estimate: the next tests)."""
    from saucepan.sim import Simulation

    n, dx = 10, 0.002

    def grid(gamma, wetting):
        d = {"domain": {"min": [0, 0, 0], "max": [n * dx, 2 * n * dx, n * dx], "cell_size": dx, "gravity": [0, 0, 0],
                        "walls": {"default": {"boundary": "separate", "wetting": wetting}}},
             "materials": [{"label": "W", "h": 1.0, "eta": 0.5, "sigma_y": 0.0, "density": 1000.0,
                            "surface_tension": gamma}],
             "solver": {"surface_tension": "on"},
             "fills": [{"shape": "box", "min": [0, 0, 0], "max": [2 * dx] * 3, "mixture": {"W": 1}}]}
        sim = Simulation(d)
        sim.core.substep()
        return sim.core.grid_bytes, 64 * _active_blocks(sim, n, dx)

    without, nodes = grid(0.0, "air")
    air, nodes_air = grid(0.07, "air")
    neutral, nodes_neutral = grid(0.07, "neutral")
    assert nodes == nodes_air == nodes_neutral
    assert air - without >= 204 * nodes
    assert neutral - air >= 64 * nodes


def _extras_scene(tension, wetting, angle, force, gammas, heat):
    """A box of sauce in a 10 x 20 x 10 cell domain with what adds to the grid's bytes switched on or off."""
    from saucepan.materials import Material

    n, dx = 10, 0.002
    wall = {"boundary": "separate", "wetting": wetting, **({"contact_angle": 60} if angle else {})}
    if heat:
        wall["temperature"] = 300.0
    mats = [Material(label=lab, name=lab, h=1.0, eta=0.5, sigma_y=0.0, density=1000.0, surface_tension=g,
                     conductivity=0.5, specific_heat=4000.0) for lab, g in zip("AB", gammas)]
    d = {"domain": {"min": [0, 0, 0], "max": [n * dx, 2 * n * dx, n * dx], "cell_size": dx, "gravity": [0, 0, 0],
                    "walls": {"default": wall}, **({"temperature": 290.0} if heat else {})},
         "materials": mats,
         "solver": {"surface_tension": "on" if tension else "off", "surface_tension_force": force},
         "fills": [{"shape": "box", "min": [0, 0, 0], "max": [9 * dx] * 3, "mixture": {"A": 1, "B": 1}}]}
    return d, mats, n


def _per_node(tension=False, wetting="air", angle=False, force="csf", gammas=(0.07, 0.07), heat=False):
    """(the core's grid bytes per active node after a substep, the estimate's node_bytes) for _extras_scene."""
    from saucepan.bake import PROJECTION_PARTICLE_BYTES, grid_extras, node_bytes, particle_bytes
    from saucepan.presets import Library
    from saucepan.schema import check_simulation
    from saucepan.sim import Simulation

    d, mats, n = _extras_scene(tension, wetting, angle, force, gammas, heat)
    lib = Library({m.label: m for m in mats}, {})
    d = {**d, "materials": [m.label for m in mats]}
    extras = grid_extras(check_simulation(copy.deepcopy(d), lib))
    assert (extras.tension, extras.heat, extras.contact_angle) == (tension, heat, tension and angle)
    sim = Simulation(d, lib)
    assert particle_bytes(2, "blend", extras) == sim.core.bytes_per_particle
    sim.core.substep()
    nodes = 64 * _active_blocks(sim, n, d["domain"]["cell_size"])
    core = (sim.core.grid_bytes - PROJECTION_PARTICLE_BYTES * sim.num_particles) / nodes
    return core, node_bytes(2, "blend", "projection", "cell", extras)


def test_the_memory_estimate_counts_the_surface_tensions_and_the_heats_bytes():
    """The estimate's bytes per node (node_bytes with grid_extras) and per particle (particle_bytes) are the core's
    with surface tension, its wetting, contact angle, balanced force and per-particle gammas, and with temperature
    as state. Each switched on in turn, the core's bytes per node grow by the estimate's step to the byte (up to
    1/4 more: the arrays' spare room), and the core holds at least the estimate's and at most 1/4 more. Before,
    the estimate left them all out: up to 300 bytes a node with surface tension and 72 with heat."""
    steps = [dict(), dict(tension=True), dict(tension=True, wetting="neutral"),
             dict(tension=True, wetting="neutral", angle=True),
             dict(tension=True, wetting="neutral", angle=True, force="balanced"),
             dict(tension=True, wetting="neutral", angle=True, force="balanced", gammas=(0.07, 0.05)),
             dict(heat=True)]
    got = [_per_node(**k) for k in steps]
    for core, est in got:
        assert est <= core <= 1.25 * est + 4, got
    for (a, b) in ((0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (0, 6)):
        grow, step = got[b][0] - got[a][0], got[b][1] - got[a][1]
        print(f"{steps[b]}: the core's bytes a node grow by {grow:.1f}, the estimate's by {step}")
        assert step - 2 <= grow <= 1.25 * step + 2, (steps[b], grow, step)


def test_the_particle_estimate_counts_fills_and_emitters():
    from saucepan.bake import estimate_memory
    from saucepan.presets import load_library
    from saucepan.schema import check_simulation
    from saucepan.sim import Simulation

    d = edit(lambda d: d.update(emitters=[{"center": [0.01, 0.01, 0.018], "radius": 0.002, "speed": 0.2,
                                           "stop": 0.05, "mixture": {"Ho": 1}}]))
    sim = {k: d[k] for k in ("domain", "fills", "emitters")}
    est = estimate_memory(check_simulation(sim, load_library()), 1.0)
    fill = Simulation(sim).num_particles
    emitted = 0.2 * 3.141592653589793 * 0.002 ** 2 * 0.05 * 8 / 0.002 ** 3  # speed x area x 0.05 s x 8 per cell
    assert est.particles == pytest.approx(fill + emitted, rel=0.01)
    assert est.total == est.grid + 2 * est.particles * est.particle_bytes


def test_a_bake_beyond_the_available_memory_is_refused_unless_forced(tmp_path, monkeypatch, capsys):
    from saucepan import cli
    from saucepan.bake import memory

    p = tmp_path / "scene.json"
    p.write_text(json.dumps(edit(lambda d: d["time"].update(frame_end=1))))
    monkeypatch.setattr(memory, "available_memory", lambda: 500_000)  # 0.5 MB left
    out = tmp_path / "out"
    assert cli.main(["bake", str(p), "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"saucepan: error: {p}: domain.cell_size: the bake would need about 0.00128 GB at its "
                           "peak, more than the 0.0005 GB this machine has available (MemAvailable)"), line
    assert "the grid over 1,000 cells takes 0.000581 GB" in line and "pass --force" in line
    assert not out.exists()
    assert cli.main(["bake", str(p), "--out", str(out), "--force"]) == 0
    assert (out / "surface_0001.vdb").exists()


def test_available_memory_reads_proc_meminfo():
    from saucepan.bake import available_memory

    text = Path("/proc/meminfo").read_text()
    kb = int(next(line for line in text.splitlines() if line.startswith("MemAvailable:")).split()[1])
    got = available_memory()
    assert got is not None and 0 < got <= kb * 1024 * 1.5  # MemAvailable (or a cgroup's lower limit), moving
