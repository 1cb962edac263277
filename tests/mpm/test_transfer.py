"""P2G -> G2P conserves mass, linear and angular momentum (APIC, Jiang et al. 2015); rigid rotation stays rigid."""

import numpy as np
import pytest

from saucepan import _core

from tests.helpers import material, simulation

DX = 0.01
DOMAIN = {"min": [0, 0, 0], "max": [0.16, 0.16, 0.16], "cell_size": DX, "gravity": [0, 0, 0]}


def random_block(seed=0, n=3000, k=1):
    sim = simulation([material("A"), material("B", density=1400)][:k] if k else [material()], DOMAIN)
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.03, 0.13, (n, 3))
    v = rng.normal(0, 0.3, (n, 3))
    alpha = rng.random((n, sim.num_materials)) + 0.01
    sim.core.add_particles(x, v, alpha)
    sim.affine[:] = rng.normal(0, 1e-3, (n, 3, 3))
    return sim


def test_p2g_g2p_conserves_mass_and_linear_momentum():
    sim = random_block(k=2)
    m0, p0 = sim.total_mass, np.array(sim.total_momentum)
    sim.core.transfer_round_trip()
    gm, gp, _ = sim.core.grid_totals()
    assert gm == pytest.approx(m0, rel=1e-13)
    assert np.allclose(gp, p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    assert np.allclose(sim.total_momentum, p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    assert sim.total_mass == m0


def test_p2g_g2p_conserves_angular_momentum_including_the_affine_part():
    sim = random_block(seed=3)
    L0 = np.array(sim.total_angular_momentum)
    sim.core.transfer_round_trip()
    _, _, Lg = sim.core.grid_totals()
    scale = np.abs(L0).max()
    assert np.allclose(Lg, L0, rtol=0, atol=1e-10 * scale)                       # P2G
    assert np.allclose(sim.total_angular_momentum, Lg, rtol=0, atol=1e-10 * scale)  # G2P


def test_transfer_without_affine_part_loses_angular_momentum():
    """The check above can fail: dropping B_p (PIC) loses the affine part's angular momentum."""
    sim = random_block(seed=3)
    L0 = np.array(sim.total_angular_momentum)
    sim.affine[:] = 0.0
    assert not np.allclose(sim.total_angular_momentum, L0, rtol=1e-3)


def test_rigidly_rotating_block_stays_rigid():
    # the transfers alone: the explicit integrator with the material's mu = 1e5 Pa and each particle's own J. The
    # projection's pressure correction moves the spin rate of the block's corner particles by up to 0.9% in 0.02 s
    # (measured), which tests/mpm/test_projection.py::test_rigid_rotation_is_kept bounds (2%); the explicit F-bar
    # (volume_ratio "cell", its cells' mean J in the bulk stress) by 0.76%
    sim = simulation([material("A", eta=1.0)], DOMAIN,
                     fills=[{"shape": "box", "min": [0.04, 0.04, 0.04], "max": [0.12, 0.12, 0.12],
                             "mixture": {"A": 1}}], solver={"integrator": "explicit", "volume_ratio": "particle"})
    c = np.array([0.08, 0.08, 0.08])
    omega = np.array([0.0, 0.0, 2.0])  # [rad/s]
    W = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]])
    x = sim.positions
    sim.velocities[:] = np.cross(omega, x - c)
    # APIC carries a rigid field exactly when B_p = W D_p, D_p from the uGIMP kernel (diagonal)
    D = np.array([[_core.ugimp_axis_weights(xa / DX, 0.25, DX)[3] for xa in p] for p in x])
    sim.affine[:] = W[None, :, :] * D[:, None, :]
    L0 = np.array(sim.total_angular_momentum)
    sim.advance(0.02)
    x, v = sim.positions, sim.velocities
    r = x - c
    r[:, 2] = 0
    # the spin rate of every particle is still omega (a PIC transfer would damp it at every step) ...
    tangential = np.cross(r, v)[:, 2] / np.einsum("ij,ij->i", r, r).clip(1e-12)
    far = np.linalg.norm(r, axis=1) > 0.01
    assert np.abs(tangential[far] / omega[2] - 1).max() < 0.005
    # ... and the block neither spreads nor shrinks, beyond the small stretch that carries the centripetal force
    radial = np.einsum("ij,ij->i", r, v) / np.linalg.norm(r, axis=1).clip(1e-12)
    assert np.abs(radial).max() < 0.05 * omega[2] * np.linalg.norm(r, axis=1).max()
    assert np.abs(sim.J - 1).max() < 1e-3
    # the spin is kept: angular momentum about the centre (total is about the origin; linear momentum ~ 0)
    assert np.array(sim.total_angular_momentum)[2] == pytest.approx(L0[2], rel=0.02)
