"""solver.surface_tension_force "balanced" (docs/solver.md, "Surface tension", "The balanced force"): the surface
tension as the traction of a pressure gamma kappa on the projection's own pressure operator, against the continuum
surface force ("csf", the default). A drop of one curvature is then at rest under the solve's pressure, so an almost
inviscid drop does not grow the flow that the continuum surface force feeds it, and a drop's mode-2 oscillation
decays at Lamb's rate where the continuum surface force's does not. SI units throughout."""

import math

import numpy as np
import pytest

from saucepan.bake import state_digest
from saucepan.errors import InputError
from saucepan.sim import Simulation
from tests.helpers import simulation
from tests.mpm.test_surface_tension import (ETA, GAMMA, RHO, TENSION, _scene, drop, drop_figures, mode2_oscillation,
                                            newtonian)

BALANCED = {"surface_tension_force": "balanced"}


def test_the_balanced_force_needs_the_projection_and_a_known_name():
    """Bad input names the field, the value and what is allowed."""
    sauce = newtonian(gamma=TENSION, label="N")
    box = {"min": [0, 0, 0], "max": [0.01, 0.01, 0.01], "cell_size": 0.001, "gravity": [0, 0, 0]}
    fill = [{"shape": "sphere", "center": [0.005] * 3, "radius": 0.003, "mixture": {"N": 1}}]
    with pytest.raises(InputError, match=r"solver\.surface_tension_force: 'balanced'.*needs solver\.integrator "
                                         r"'projection', got 'explicit'"):
        simulation([sauce], box, fills=fill, solver={"integrator": "explicit", "surface_tension": "on", **BALANCED})
    with pytest.raises(InputError, match=r"solver\.surface_tension_force: must be one of csf, balanced, got 'sharp'"):
        simulation([sauce], box, fills=fill, solver={"surface_tension": "on", "surface_tension_force": "sharp"})


def test_the_balanced_force_is_the_same_for_any_thread_count_and_resumes_bit_for_bit():
    """The falling drop onto a sticky floor in two constituents of different gamma: 1 and 2 threads give the same
    bits (each node's traction gathers from its own cells), a checkpoint loaded into a fresh simulation goes on with
    the bits of the run straight through, and the balanced force is not the continuum surface force."""
    a = {"label": "W", "h": 1.0, "eta": ETA, "sigma_y": 0.0, "density": RHO, "surface_tension": GAMMA}
    b = {"label": "B", "h": 1.0, "eta": ETA, "sigma_y": 0.0, "density": 1200.0, "surface_tension": 0.02}

    def scene(threads, force="balanced"):
        d = _scene(a)
        d["materials"] = [a, b]
        d["fills"][0]["mixture"] = {"W": 1, "B": 1}
        d["solver"] = {"threads": threads, "surface_tension": "on", "surface_tension_force": force}
        return d

    def steps(sim, n):
        for _ in range(n):
            sim.core.substep()
        return state_digest(sim, ("positions", "velocities", "kirchhoff_stress", "J"))

    one, two, csf = Simulation(scene(1)), Simulation(scene(2)), Simulation(scene(2, "csf"))
    assert steps(one, 20) == steps(two, 20) != steps(csf, 20)
    checkpoint = two.core.save_state()
    through = steps(two, 20)
    fresh = Simulation(scene(2))
    fresh.core.load_state(checkpoint)
    assert steps(fresh, 20) == through


def _inviscid_drop_speed(force, seconds=0.08):
    """The rms particle speed [m/s] after @a seconds of a drop released round and at rest (R = 5 mm, 10 cells a
    radius, no gravity) of an almost inviscid sauce (eta 1e-5 Pa s, rho 1160 kg/m^3, gamma 0.05 N/m): all of it is
    the solver's, since the drop should stay at rest."""
    dx, R, L = 0.0005, 0.005, 0.024
    sauce = newtonian(gamma=TENSION, label="N", density=1160.0, eta=1e-5)
    sim = simulation([sauce], {"min": [0, 0, 0], "max": [L, L, L], "cell_size": dx, "gravity": [0, 0, 0],
                               "walls": {"default": "separate"}},
                     fills=[{"shape": "sphere", "center": [L / 2] * 3, "radius": R, "mixture": {"N": 1}}],
                     solver={"integrator": "projection", "surface_tension": "on", "surface_tension_force": force})
    sim.core.threads = 2
    sim.advance(seconds)
    return math.sqrt((np.asarray(sim.velocities) ** 2).sum(axis=1).mean())


@pytest.mark.slow
def test_the_balanced_force_holds_an_almost_inviscid_drop_at_rest():
    """The continuum surface force's curvature noise drives a flow that only the transfers' damping holds: measured
    12.5 mm/s rms at 0.08 s, 20 mm/s at 0.16 s and growing (24.6 at 0.12 s at 12.5 cells a radius). With the
    balanced force it levels off: measured 4.3 mm/s at 0.08 s, 4.6 at 0.16 s (1.9 mm/s at 0.12 s at 12.5 cells)."""
    csf, balanced = _inviscid_drop_speed("csf"), _inviscid_drop_speed("balanced")
    print(f"rms speed at 0.08 s: csf {csf * 1000:.2f} mm/s, balanced {balanced * 1000:.2f} mm/s")
    assert balanced < 0.006  # [m/s]
    assert csf > 2 * balanced


@pytest.mark.slow
def test_the_balanced_force_holds_laplaces_pressure():
    """The resting-drop test (R = 5 mm in 0.5 mm cells, eta 0.5 Pa s, gamma 0.07 N/m, 0.1 s) with the balanced
    force: the inside pressure within 2% of 2 gamma / R (measured -0.3% and -0.2% at 0.05 and 0.1 s; the
    continuum surface force's +1.1%), round within 5% (measured 1.8% and 2.7%), spurious currents under 1 cm/s
    (2.3 and 3.7 mm/s)."""
    dx = 0.0005
    sim = drop(dx, **BALANCED)
    sim.core.threads = 2
    for _ in range(2):
        sim.advance(0.05)
        error, spread, speed = drop_figures(sim, dx)
        print(f"Laplace error {error:+.2%}, radius spread {spread:.2%}, max speed {speed:.4f} m/s")
        assert abs(error) < 0.02
        assert spread < 0.05
        assert speed < 0.01  # [m/s]


@pytest.mark.slow
def test_the_balanced_force_oscillates_and_damps_a_drop_as_rayleigh_and_lamb_say_at_twelve_and_a_half_cells():
    """The Newtonian mode-2 test (eta 0.012 Pa s, rho 1160 kg/m^3, gamma 0.05 N/m, released as a prolate
    ellipsoid) at 12.5 cells a radius (0.4 mm cells), over two Rayleigh periods, where the continuum surface
    force's decay read -38% of Lamb's 5 nu / R^2 (its period +6.8%). Measured with the balanced force over three
    periods: period +3.4%, +2.6% and +1.8% and decay -4.5%, -6.2% and +2.2% at 10, 12.5 and 15 cells a radius.
    With each free body's net force taken off (docs/solver.md, "Momentum"): +3.5% and -4.5% at 10 cells (three
    periods), +2.7% and -8.0% here; the continuum force's -30.5% here."""
    sauce = newtonian(gamma=TENSION, label="N", density=1160.0, eta=0.012)
    period_error, decay_error, rms, _ = mode2_oscillation(sauce, dx=0.0004, samples=60, **BALANCED)
    assert rms < 0.01
    assert abs(period_error) < 0.05
    assert abs(decay_error) < 0.10
