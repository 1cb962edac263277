"""Steady simple shear at finite elastic strain (docs/physics.md, Simple shear): the solver's return mapping with the
"shift" determinant fix has an exact steady state, parametrised by k = b_xy / b_yy, which differs both from the
small-strain flow curve and from the steady state of the "scale" fix. Planar Couette flow through the full solver must
land on the shift fix's value."""

import numpy as np
import pytest

from tests.helpers import material, simulation


def steady_shear_stress(mu, sigma_y, eta, h, rate, p):
    """tau_xy [Pa] of the exact steady state; p = 1 for the shift fix, p = 2 for the scale fix (model parameters:
    mu [Pa], sigma_y [Pa], eta [Pa s^h], h [-], rate [1/s])."""

    def rate_of(k):
        s = np.sqrt(2) * mu * k * (1 + k * k) ** (-1 / 3) * (1 + 4 * k * k / 3) ** 0.5  # ||s|| [Pa]
        flow = max(0.0, (s - np.sqrt(2 / 3) * sigma_y) / eta) ** (1 / h)  # eq. (42) [1/s]
        return np.sqrt(2) * flow * (1 + 2 * k * k / 3) ** p * (1 + 4 * k * k / 3) ** -0.5

    lo, hi = 0.0, 100.0
    for _ in range(200):  # bisection: rate_of is increasing in k
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rate_of(mid) < rate else (lo, mid)
    k = 0.5 * (lo + hi)
    return mu * k * (1 + k * k) ** (-1 / 3)


def test_steady_state_formula_has_the_small_strain_limit():
    sy, eta, h, rate = 100.0, 20.0, 0.5, 30.0
    small = sy / np.sqrt(3) + eta * 2 ** (-(h + 1) / 2) * rate ** h
    for p in (1, 2):
        assert steady_shear_stress(1e9, sy, eta, h, rate, p) == pytest.approx(small, rel=1e-6)
    # to leading order the deviation is -(2/3)(tau/mu)^2 for the shift fix, whatever h; the scale fix adds
    # -(2/3) h phi (tau/mu)^2, phi the viscous share of the stress
    mu = small / 0.05
    phi = (small - sy / np.sqrt(3)) / small
    assert steady_shear_stress(mu, sy, eta, h, rate, 1) / small - 1 == pytest.approx(-(2 / 3) * 0.05 ** 2, rel=0.02)
    assert steady_shear_stress(mu, sy, eta, h, rate, 2) / small - 1 == \
        pytest.approx(-(2 / 3) * (1 + h * phi) * 0.05 ** 2, rel=0.02)


@pytest.mark.slow
def test_couette_flow_at_finite_strain_reaches_the_shift_fixs_steady_state():
    # model parameters (calibration "paper": the values go to the 3D model as they are)
    sy, eta, h, rate = 100.0, 20.0, 1.0, 100.0  # [Pa], [Pa s], [-], [1/s]
    mu = 1000.0  # [Pa]: tau/mu ~ 0.7, far from small strain
    dx, cells = 5e-4, 8
    H, L = cells * dx, 8 * dx
    m = material("F", h=h, eta=eta, sigma_y=sy, kappa=1e6, mu=1e5)
    sim = simulation(
        [m], {"min": [0, 0, 0], "max": [L, H, L], "cell_size": dx, "gravity": [0, 0, 0],
              "walls": {"default": "periodic", "y-": "sticky",
                        "y+": {"boundary": "sticky", "velocity": [rate * H, 0, 0]}}},
        fills=[{"shape": "box", "min": [0, 0, 0], "max": [L, H, L], "mixture": {"F": 1}, "jitter": 0.0}],
        calibration="paper", solver={"moduli_scale": mu / 1e5, "seed": 7, "elastic_strain": 0})  # mu as given
    sim.velocities[:, 0] = rate * sim.positions[:, 1]
    prev, tau = None, None
    while sim.time < 0.15:
        sim.advance(1.0 / rate)  # 1 strain unit per reading
        tau = float(np.mean(sim.kirchhoff_stress[:, 0, 1] / sim.J))  # mean Cauchy sigma_xy [Pa]
        if prev is not None and sim.time > 0.05 and abs(tau - prev) < 1e-4 * tau:
            break
        prev = tau
    shift = steady_shear_stress(mu, sy, eta, h, rate, 1)    # 712.8 Pa
    scale = steady_shear_stress(mu, sy, eta, h, rate, 2)    # 613.0 Pa
    small = sy / np.sqrt(3) + eta * 2 ** (-(h + 1) / 2) * rate ** h  # 1057.7 Pa
    assert tau == pytest.approx(shift, rel=0.01)
    assert abs(tau / scale - 1) > 0.1 and abs(tau / small - 1) > 0.2
