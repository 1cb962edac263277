"""The solver against analytic solutions (docs/physics.md, Time step and Analytic flows): elastic wave period,
Newtonian Couette and Poiseuille, Herschel-Bulkley Poiseuille with its plug, and a yield-stress film on an incline,
each for both integrators (solver.integrator "explicit" and "projection", docs/solver.md) with the same bounds."""

import numpy as np
import pytest

from tests.helpers import material, simulation

RHO = 1000.0  # [kg/m^3]


def channel(mat, dx, cells_y, gravity, top="sticky", top_velocity=(0, 0, 0), fill_to=None, height=None,
            moduli_scale=0.01, integrator="explicit"):
    """Periodic in x and z (8 cells each), walls at y = 0 (sticky) and y = height; solver.integrator @a integrator."""
    L = 8 * dx
    H = height if height is not None else cells_y * dx
    wall_top = {"boundary": top, "velocity": list(top_velocity)}
    return simulation(
        [mat], {"min": [0, 0, 0], "max": [L, H, L], "cell_size": dx, "gravity": list(gravity),
                "walls": {"default": "periodic", "y-": "sticky", "y+": wall_top}},
        fills=[{"shape": "box", "min": [0, 0, 0], "max": [L, fill_to or H, L], "mixture": {mat.label: 1},
                "jitter": 0.0}],
        solver={"moduli_scale": moduli_scale, "seed": 3, "integrator": integrator})


def profile(sim, edges):
    """Mean x velocity [m/s] of the particles in each y bin."""
    y, u = sim.positions[:, 1], sim.velocities[:, 0]
    idx = np.digitize(y, edges) - 1
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres, np.array([u[idx == i].mean() for i in range(len(centres))])


def test_elastic_wave_period():
    """A standing P wave in a periodic elastic block oscillates with period L / c, c = sqrt((kappa + 4mu/3)/rho):
    the explicit integrator's elastic waves (the projection integrates the kappa term by backward Euler, which damps
    them by design)."""
    dx, n = 0.002, 32
    L = n * dx
    m = material("E", sigma_y=1e9, eta=1.0, density=RHO)  # never yields: purely elastic
    sim = simulation([m], {"min": [0, 0, 0], "max": [L, 8 * dx, 8 * dx], "cell_size": dx, "gravity": [0, 0, 0],
                           "walls": {"default": "periodic"}},
                     fills=[{"shape": "box", "min": [0, 0, 0], "max": [L, 8 * dx, 8 * dx], "mixture": {"E": 1},
                             "jitter": 0.0}], solver={"integrator": "explicit"})
    k = 2 * np.pi / L
    sim.velocities[:, 0] = 1e-3 * np.sin(k * sim.positions[:, 0])
    c = np.sqrt((1e6 + 4e5 / 3) / RHO)
    T = L / c
    times, proj = [0.0], [1.0]
    p0 = np.sum(sim.velocities[:, 0] * np.sin(k * sim.positions[:, 0]))
    while sim.time < 1.3 * T:
        sim.core.substep()
        times.append(sim.time)
        proj.append(np.sum(sim.velocities[:, 0] * np.sin(k * sim.positions[:, 0])) / p0)
    times, proj = np.array(times), np.array(proj)
    # zero crossings of cos(2 pi t / T): T/4 and 3T/4
    crossings = [times[i] - proj[i] * (times[i + 1] - times[i]) / (proj[i + 1] - proj[i])
                 for i in range(len(proj) - 1) if proj[i] * proj[i + 1] < 0]
    assert len(crossings) >= 2
    period = 2 * (crossings[1] - crossings[0])
    assert period == pytest.approx(T, rel=0.03)
    assert proj.min() < -0.9  # it swings back: elastic, not damped away


INTEGRATORS = ("explicit", "projection")  # solver.integrator: both must give the analytic flows below


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_newtonian_couette_profile_and_stress(integrator):
    dx, n = 5e-4, 16
    H = n * dx
    eta, V = 1.0, 0.08  # [Pa s], top plate speed [m/s]
    sim = channel(material("N", h=1.0, eta=eta, sigma_y=0.0, density=RHO), dx, n, (0, 0, 0),
                  top_velocity=(V, 0, 0), integrator=integrator)
    sim.advance(0.06)  # ~ 10 momentum-diffusion times rho H^2 / (pi^2 eta)
    y, u = profile(sim, np.linspace(0, H, 9))
    assert np.abs(u - V * y / H).max() < 0.02 * V
    tau = np.mean(sim.kirchhoff_stress[:, 0, 1] / sim.J)
    assert tau == pytest.approx(eta * V / H, rel=0.03)  # the measured viscosity, not the model's 2 eta


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_newtonian_poiseuille_profile(integrator):
    dx, n = 5e-4, 16
    H = n * dx
    eta, g = 1.0, 2.0
    sim = channel(material("N", h=1.0, eta=eta, sigma_y=0.0, density=RHO), dx, n, (g, 0, 0), integrator=integrator)
    sim.advance(0.08)
    y, u = profile(sim, np.linspace(0, H, 9))
    exact = RHO * g / (2 * eta) * y * (H - y)
    umax = RHO * g * H ** 2 / (8 * eta)
    assert np.abs(u - exact).max() < 0.04 * umax
    assert u.max() == pytest.approx(umax, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_herschel_bulkley_poiseuille_with_plug(integrator):
    """docs/physics.md, Herschel-Bulkley plane Poiseuille flow: u = c[(Hh - y0)^m - (|y| - y0)^m] outside the plug
    |y| <= y0 = tau0 / G."""
    dx, n = 5e-4, 16
    H = n * dx
    Hh = H / 2
    K, nn, tau0, g = 5.0, 0.5, 6.0, 5.0
    G = RHO * g
    sim = channel(material("HB", h=nn, eta=K, sigma_y=tau0, density=RHO), dx, n, (g, 0, 0), integrator=integrator)
    sim.advance(0.12)
    y, u = profile(sim, np.linspace(0, H, 17))
    yc = np.abs(y - Hh)
    y0 = tau0 / G
    m = (nn + 1) / nn
    c = nn / (nn + 1) * (G / K) ** (1 / nn)
    exact = np.where(yc <= y0, c * (Hh - y0) ** m, c * ((Hh - y0) ** m - np.clip(yc - y0, 0, None) ** m))
    uplug = c * (Hh - y0) ** m
    assert np.abs(u - exact).max() < 0.06 * uplug
    plug = yc < 0.8 * y0
    assert plug.sum() >= 2
    assert np.ptp(u[plug]) < 0.03 * uplug  # the plug moves as one


@pytest.mark.slow
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("angle,flows", [(10.0, False), (60.0, True)])
def test_yield_stress_film_on_an_incline(angle, flows, integrator):
    """A film of thickness H stays put when tau0 >= rho g H sin(theta) and flows with the film profile above."""
    dx = 5e-4
    Hf = 12 * dx  # film thickness [m]
    K, nn, tau0 = 5.0, 0.5, 30.0
    th = np.radians(angle)
    g = 9.81
    sim = channel(material("F", h=nn, eta=K, sigma_y=tau0, density=RHO), dx, 16,
                  (g * np.sin(th), -g * np.cos(th), 0), top="separate", fill_to=Hf, integrator=integrator)
    L = 8 * dx

    def by_id(a):  # the solver re-sorts particles by grid block: compare them by their persistent ids
        return a[np.argsort(sim.ids)]

    x0 = by_id(sim.positions[:, 0])
    surface = by_id(sim.positions[:, 1]) > Hf - 2 * dx

    def shift():  # mean x displacement of the surface particles [m], minimum image across the periodic x walls
        d = (by_id(sim.positions[:, 0]) - x0 + L / 2) % L - L / 2
        return d[surface].mean()

    sim.advance(0.05)
    s1 = shift()
    sim.advance(0.05)
    s2 = shift()
    G = RHO * g * np.sin(th)
    u_s = by_id(sim.velocities[:, 0])[surface].mean()
    if not flows:
        assert tau0 >= G * Hf
        # only an elastic sag, rho g sin(theta) H^2 / (2 mu) ~ 0.1 mm, that rings but does not grow
        sag = G * Hf ** 2 / (2 * 1e5 * 0.01)
        assert abs(s2) < 3 * sag and abs(s2 - s1) < 2 * sag
    else:
        y0 = tau0 / G  # the unyielded layer at the top
        c = nn / (nn + 1) * (G / K) ** (1 / nn)
        expect = c * (Hf - y0) ** ((nn + 1) / nn)  # surface speed of the film [m/s]
        assert u_s == pytest.approx(expect, rel=0.12)
        assert (s2 - s1) / 0.05 == pytest.approx(expect, rel=0.12)  # steady: it keeps moving at that speed
