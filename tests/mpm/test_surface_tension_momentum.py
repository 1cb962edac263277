"""Surface tension conserves a free body's momentum (docs/solver.md, "Surface tension", "Momentum"): the integral of
gamma kappa n over a closed surface is 0, so a drop that touches no solid must not move off under its own surface
tension. The discrete curvature's errors leave a net force, which the solver takes off each free body's nodes as one
velocity change; bodies that touch a solid keep theirs, since the solid takes the contact line's pull. SI units."""

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

from saucepan import _core
from tests.helpers import simulation
from tests.mpm.test_surface_tension import drop, newtonian

FORCES = [{}, {"surface_tension_force": "balanced"}, {"integrator": "explicit", "moduli_scale": 0.01}]


@pytest.mark.parametrize("solver", FORCES, ids=["csf", "balanced", "explicit"])
def test_a_free_drop_does_not_move_off_under_its_own_surface_tension(solver):
    """A 4 mm drop in 1 mm cells at rest, no gravity, 0.1 s. Before the net force was taken off, its mean velocity
    reached 2.4 (csf), 5.6 (balanced) and 1.6 (explicit) mm/s within 0.1 s and its centroid had moved 0.05-0.26 mm;
    at 1 s it ran into the domain's walls, where its particles piled up and it imploded. Now both stay at
    round-off."""
    sim = drop(0.001, R=0.004, **solver)
    start = np.asarray(sim.positions).mean(axis=0)
    sim.advance(0.1)
    speed = np.linalg.norm(sim.core.total_momentum) / sim.core.total_mass  # [m/s]
    moved = np.linalg.norm(np.asarray(sim.positions).mean(axis=0) - start)  # [m]
    assert speed < 1e-10
    assert moved < 1e-9


def test_a_drop_on_a_floor_keeps_its_net_force_and_stays_on_it():
    """A body that touches a solid is not corrected: the surface tension of a drop sitting on a floor pulls it down
    onto the floor (the contact line's pull, 2 pi gamma R for a hemisphere, which the floor's pressure balances).
    Taken off, it would lift this hemisphere off its "separate" floor at about 13 m/s^2 (1.8 mN on 0.135 g), 16 mm
    in the first 0.05 s. Its lowest particle stays on the floor and its centroid within 0.5 mm of its start (1.50
    mm high; on a slip floor, which cannot let it go, it settles at 1.71 mm, a 100-degree cap; on this separate
    floor it sinks to 0.60 mm as it spreads, a known failure:
    test_a_hemisphere_on_a_neutral_floor_keeps_its_footprint)."""
    sauce = newtonian()
    L, dx = 0.016, 0.001
    sim = simulation([sauce], {"min": [0, 0, 0], "max": [L, L, L], "cell_size": dx, "gravity": [0, 0, 0],
                               "walls": {"default": "separate"}},
                     fills=[{"shape": "sphere", "center": [L / 2, L / 2, 0.0], "radius": 0.004, "mixture": {"W": 1}}],
                     solver={"integrator": "projection", "surface_tension": "on"})
    start = np.asarray(sim.positions)[:, 2].mean()  # [m]
    for _ in range(4):
        sim.advance(0.05)
        x = np.asarray(sim.positions)
        assert x[:, 2].min() < 0.5 * dx
        assert x[:, 2].mean() < start + 0.0005


def settled_drop(solver, seconds):
    """A 4 mm drop in 1 mm cells (4 cells a radius) after @a seconds [s]: the most particles in one cell (8 at rest)
    and the volume the surface a bake writes encloses over the particles' volume."""
    dx = 0.001
    sim = drop(dx, R=0.004, **solver)
    sim.advance(seconds)
    x = np.asarray(sim.positions)
    _, counts = np.unique(np.floor(x / dx).astype(int), axis=0, return_counts=True)
    with tempfile.TemporaryDirectory() as tmp:
        s = _core.write_surface(str(Path(tmp) / "s.vdb"), x, np.asarray(sim.velocities),
                                np.ones((len(x), 1), np.float32), ["W"], dx / 4, dx / 2, 1.2 * dx / 2)
    return int(counts.max()), s.enclosed_volume / s.particle_volume


@pytest.mark.slow
@pytest.mark.parametrize("solver", FORCES[:2], ids=["csf", "balanced"])
def test_a_small_drop_keeps_its_volume_for_two_seconds(solver):
    """The 4-cell drop at 2 s. With the net force left in, it ran into a wall and imploded: 1,695 particles in one
    cell and its surface enclosing 0.19 of its volume (csf). Measured now: 56 in a cell, 0.981 (csf); 16, 1.000
    (balanced). The continuum surface force still gathers the particles slowly (92 in a cell and 0.74 of the
    volume at 3 s), so this holds it at 2 s."""
    most, volume = settled_drop(solver, 2.0)
    assert most < 100
    assert volume > 0.95
    assert math.isfinite(volume)


@pytest.mark.parametrize("floor", ["slip", "sticky",
                                   pytest.param("separate", marks=pytest.mark.xfail(strict=True, reason=(
                                       "known: with the projection a separate floor lets the drop spread")))])
def test_a_hemisphere_on_a_neutral_floor_keeps_its_footprint(floor):
    """A hemisphere meets a neutral floor square (90 degrees), so with no gravity it should keep its footprint.
    Measured at 0.4 s (footprint: the farthest particle from the axis within a cell of the floor, 3.56 mm at the
    start): slip 3.89 mm, sticky 3.86; the explicit integrator on a separate floor 4.35. With the projection a
    separate floor lets it spread to 5.24 mm (its centroid from 1.50 to 0.60 mm high), a failure of the separate
    condition under surface tension that this test holds as known (xfail, strict: it fails once that is fixed)."""
    L, dx = 0.016, 0.001
    sim = simulation([newtonian()], {"min": [0, 0, 0], "max": [L, L, L], "cell_size": dx, "gravity": [0, 0, 0],
                                     "walls": {"default": "separate", "z-": floor}},
                     fills=[{"shape": "sphere", "center": [L / 2, L / 2, 0.0], "radius": 0.004, "mixture": {"W": 1}}],
                     solver={"integrator": "projection", "surface_tension": "on"})

    def footprint():
        x = np.asarray(sim.positions)
        low = x[:, 2] < dx
        return np.linalg.norm(x[low, :2] - L / 2, axis=1).max()  # [m]

    start = footprint()
    sim.advance(0.4)
    assert footprint() < 1.15 * start
