"""The sparse grid (docs/solver.md, "The grid's storage"): only the blocks of 4^3 nodes that particles reach are
allocated, so the same sauce in a larger domain with empty space around it gives the same particles to the last
bit and holds the same grid memory, far below what a dense grid over the domain would."""

import copy

import pytest

from saucepan.bake import state_digest
from saucepan.scene import load_scene
from saucepan.sim import Simulation
from tests.helpers import ROOT as REPO


def padded(data, factors):
    """@a data with each axis @a factors[a] times as long, the extra space above the maximum: the minimum corner,
    and so every node position (min + i dx) and the grid's blocks, stay as they are to the last bit."""
    out = copy.deepcopy(data)
    d = out["domain"]
    for a in range(3):
        d["max"][a] = d["min"][a] + factors[a] * (d["max"][a] - d["min"][a])
    return out


def digest(sim):
    return state_digest(sim, ("positions", "velocities", "kirchhoff_stress", "J", "dynamic_mixture"))


def dense_bytes(data, constituents):
    """What a dense grid would hold: (nx+3)(ny+3)(nz+3) nodes of 40 + 4 K bytes (mass, volume, velocity, ratios),
    and with the projection (the default integrator) its pressure solve's bytes per node too."""
    from saucepan.bake import PROJECTION_NODE_BYTES

    d = data["domain"]
    n = [round((d["max"][a] - d["min"][a]) / d["cell_size"]) + 3 for a in range(3)]
    projection = data.get("solver", {}).get("integrator", "projection") == "projection"
    return n[0] * n[1] * n[2] * (40 + 4 * constituents + (PROJECTION_NODE_BYTES if projection else 0))


def nozzle(integrator):
    data = copy.deepcopy(load_scene(REPO / "presets" / "scenes" / "nozzle_honey50_mayo50.preview.json").data)
    data.setdefault("solver", {})["integrator"] = integrator
    return data


def channel():
    """Two sauces between a sticky floor and a sliding lid, periodic in x and z, under slanted gravity."""
    dx = 0.002
    L = 16 * dx
    return {"domain": {"min": [0, 0, 0], "max": [L, 12 * dx, L], "cell_size": dx, "gravity": [2.0, -9.81, 0.5],
                       "walls": {"default": "periodic", "y-": "sticky",
                                 "y+": {"boundary": "sticky", "velocity": [0.05, 0, 0]}}},
            "fills": [{"shape": "box", "min": [0, 0, 0], "max": [L, 9 * dx, L], "mixture": {"My": 1, "Ho": 1}}],
            "blending": "nonlinear", "solver": {"moduli_scale": 0.01, "seed": 3}}


# (scene, axis factors of the larger domain, seconds advanced)
CASES = {
    "nozzle-explicit": (lambda: nozzle("explicit"), (4, 4, 4), 0.2),
    "nozzle-projection": (lambda: nozzle("projection"), (4, 4, 4), 0.2),
    "periodic-channel": (channel, (1, 3, 1), 0.01),  # x and z periodic: only y can grow
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_larger_empty_domain_gives_the_same_bits_and_grid_memory(case):
    make, factors, seconds = CASES[case]
    small, large = make(), padded(make(), factors)
    a, b = Simulation(small), Simulation(large)
    a.advance(seconds)
    b.advance(seconds)
    # the sauce kept 3 cells from the small domain's walls it could reach, which the large one moved
    d, dx = small["domain"], small["domain"]["cell_size"]
    x = a.positions
    for ax in range(3):
        if factors[ax] > 1:
            assert x[:, ax].max() < d["max"][ax] - 3 * dx
    assert a.num_particles == b.num_particles > 500
    assert a.substeps == b.substeps
    assert digest(a) == digest(b)
    # the grid holds the blocks the sauce reaches, whatever the domain: the same bytes (the issue asks for 20%),
    # under half of what the dense grid held over the large domain; the nozzle's stream and pile fill little of
    # even the small domain: under a tenth of its dense grid and a five-hundredth of the large one's (64 times the
    # volume)
    assert 1 / 1.2 < b.grid_bytes / a.grid_bytes < 1.2
    K = a.core.num_materials
    assert b.grid_bytes < 0.5 * dense_bytes(large, K)
    if case.startswith("nozzle"):
        assert a.grid_bytes < 0.1 * dense_bytes(small, K)
        assert b.grid_bytes < 0.002 * dense_bytes(large, K)


def test_a_new_simulation_allocates_no_grid():
    # before its first substep a scene holds no grid at all, however large its domain (the dense grid of this one
    # would take 2.3 GB)
    data = padded(nozzle("explicit"), (4, 4, 4))
    sim = Simulation(data)
    assert sim.grid_bytes == 0
    sim.advance(0.02)  # the nozzle's first layer is due at about 0.012 s
    assert sim.num_particles > 0
    assert 0 < sim.grid_bytes < 2 ** 20
