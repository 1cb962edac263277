"""solver.volume_ratio (docs/solver.md, "The explicit integrator's volume ratio"): the explicit path's bulk stress
sees each substep's change of J averaged over the particles of a cell (F-bar, "cell", the default) or each
particle's own ("particle", earlier builds). What F-bar must do: one J change a cell, the same total volume as the
particles' own changes, the same bits for any thread count, and a honey block on a sticky floor at the paper's
moduli spreading as the projection's does, where each particle's own J locks it."""

import numpy as np
import pytest

from tests.helpers import material, simulation

RHO, ETA, G = 1430.0, 17.4, 9.81  # Table 1's honey (Ho) as a Newtonian sauce [kg/m^3], [Pa s], [m/s^2]


def block(volume_ratio, integrator="explicit", dx=0.002, length=0.02, height=0.02, domain_length=0.05,
          moduli_scale=1.0, threads=None):
    """A block of Newtonian honey released against a slip wall (x = 0) on a sticky floor, periodic in y."""
    m = material("N", h=1.0, eta=ETA, sigma_y=0.0, density=RHO)
    ly = 8 * dx
    solver = {"integrator": integrator, "volume_ratio": volume_ratio, "moduli_scale": moduli_scale}
    if threads:
        solver["threads"] = threads
    return simulation([m], {"min": [0, 0, 0], "max": [domain_length, ly, 1.5 * height], "cell_size": dx,
                            "gravity": [0, 0, -G],
                            "walls": {"default": "separate", "x-": "slip", "y-": "periodic", "y+": "periodic",
                                      "z-": "sticky"}},
                      fills=[{"shape": "box", "min": [0, 0, 0], "max": [length, ly, height], "mixture": {"N": 1}}],
                      solver=solver)


def cells_of(x, dx):
    return [tuple(c) for c in np.floor(x / dx).astype(int)]


def test_fbar_gives_one_volume_change_a_cell_and_keeps_the_total():
    """From rest every particle has J = 1, so after one substep F-bar gives all the particles of a cell (by their
    place at the substep's start) one J; each particle's own J differs within a cell. The grid velocities of that
    first substep are the same for both (the stress is zero at J = 1), and F-bar's average keeps the cells'
    volume: sum J is the same to round-off."""
    out = {}
    for mode in ("cell", "particle"):
        sim = block(mode)
        start = dict(zip(np.array(sim.ids).tolist(), cells_of(np.array(sim.positions), 0.002)))
        sim.core.substep()  # which may reorder the particles: they are matched by id
        J = np.array(sim.J)
        by_cell = {}
        for i, j in zip(np.array(sim.ids).tolist(), J):
            c = start[i]
            by_cell.setdefault(c, []).append(j)
        out[mode] = (J, max(np.ptp(v) for v in by_cell.values()))
    J_cell, spread_cell = out["cell"]
    J_own, spread_own = out["particle"]
    assert spread_cell < 1e-12
    assert spread_own > 1e-7  # the test can fail: each particle's own J is not its cell's
    assert np.abs(J_own - 1).max() > 1e-7
    assert J_cell.sum() == pytest.approx(J_own.sum(), rel=1e-13)


def test_fbar_is_the_same_for_one_and_two_threads():
    runs = []
    for threads in (1, 2):
        sim = block("cell", moduli_scale=0.1, threads=threads)
        sim.advance(0.01)
        runs.append((np.array(sim.positions), np.array(sim.J), sim.core.substeps))
    assert runs[0][2] == runs[1][2]
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


@pytest.mark.slow
def test_explicit_fbar_does_not_lock_at_the_papers_moduli():
    """The paper's moduli (kappa 1e6, mu 1e5 Pa: moduli_scale 1) on a sticky floor: with each particle's own J the
    block locks (measured: its front 23.44 mm at 0.5 s, as a yield-stress paste would); with F-bar it spreads as
    far as the projection's (measured 32.80 against 32.98 mm, -0.5%). Thin-film theory gives 35.2 mm, but this
    early the block is still collapsing (as high as long at the start), which the theory does not model;
    benchmarks/gravity_current.py compares the later film."""
    front = {}
    for name, mode, integrator in (("projection", "cell", "projection"), ("cell", "cell", "explicit"),
                                   ("particle", "particle", "explicit")):
        sim = block(mode, integrator=integrator)
        sim.advance(0.5)
        front[name] = float(sim.positions[:, 0].max() + 0.002 / 4)  # [m]
        assert abs(float(np.mean(sim.J)) - 1) < 1e-3  # every path keeps the volume
    print({k: round(1e3 * v, 2) for k, v in front.items()})
    assert front["cell"] / front["projection"] == pytest.approx(1.0, abs=0.05)  # issue 29: within 5%
    assert front["particle"] < 0.75 * front["projection"]  # locked
    assert front["particle"] < 0.8 * front["cell"]
