"""uGIMP kernel invariants (docs/physics.md, Kernel (uGIMP) and APIC transfers): partition of unity, zero gradient
sum, linear reproduction, the APIC D_p, continuity; and the flow-rule relaxation of the return mapping."""

import numpy as np
import pytest

from saucepan import _core

XS = np.linspace(3.0, 4.0, 401)  # positions within a cell [cells]


@pytest.mark.parametrize("l", [0.25, 0.125, 0.5])
def test_partition_of_unity_and_zero_gradient_sum(l):
    for x in XS:
        base, w, dw, d = _core.ugimp_axis_weights(x, l, 0.01)
        assert sum(w) == pytest.approx(1.0, abs=1e-14)
        assert sum(dw) == pytest.approx(0.0, abs=1e-11)
        assert min(w) >= 0


@pytest.mark.parametrize("l", [0.25, 0.125, 0.5])
def test_linear_reproduction_and_gradient_of_x(l):
    dx = 0.01
    for x in XS:
        base, w, dw, d = _core.ugimp_axis_weights(x, l, dx)
        nodes = np.arange(base, base + 3) * dx
        assert np.dot(w, nodes) == pytest.approx(x * dx, abs=1e-15)  # sum w x_i = x_p
        assert np.dot(dw, nodes) == pytest.approx(1.0, abs=1e-12)    # sum grad w x_i = 1


def test_kernel_values_match_the_closed_form_for_l_quarter():
    # docs/physics.md, Kernel (uGIMP), with l = 1/4: S = 7/8 - 2 xi^2, 1 - |xi|, (5/4 - |xi|)^2
    for x in XS:
        base, w, dw, d = _core.ugimp_axis_weights(x, 0.25, 1.0)
        for k in range(3):
            xi = abs(x - (base + k))
            expect = 7 / 8 - 2 * xi ** 2 if xi < 0.25 else (1 - xi if xi < 0.75 else max(0.0, 1.25 - xi) ** 2)
            assert w[k] == pytest.approx(expect, abs=1e-14)


def test_apic_D_matches_reference_and_is_never_singular():
    # D_aa = dx^2 d(xi): xi(1 - xi) in the linear zone, (l^2 + delta^2)/(2l) - delta^2 near a node (l = 1/4)
    l = 0.25
    for x in XS:
        base, w, dw, d = _core.ugimp_axis_weights(x, l, 1.0)
        xi = x - np.floor(x)
        delta = min(xi, 1 - xi)
        expect = xi * (1 - xi) if l <= xi <= 1 - l else (l * l + delta * delta) / (2 * l) - delta * delta
        assert d == pytest.approx(expect, abs=1e-13)
        assert 1 / 8 - 1e-12 <= d <= 1 / 4 + 1e-12


def test_kernel_is_continuous_with_continuous_gradient():
    eps = 1e-7
    for x in np.linspace(3.0, 4.0, 97):
        b0, w0, dw0, _ = _core.ugimp_axis_weights(x - eps, 0.25, 1.0)
        b1, w1, dw1, _ = _core.ugimp_axis_weights(x + eps, 0.25, 1.0)
        f0 = dict(zip(range(b0, b0 + 3), zip(w0, dw0)))
        f1 = dict(zip(range(b1, b1 + 3), zip(w1, dw1)))
        for node in set(f0) | set(f1):
            a, b = f0.get(node, (0.0, 0.0)), f1.get(node, (0.0, 0.0))
            assert a[0] == pytest.approx(b[0], abs=1e-6)
            assert a[1] == pytest.approx(b[1], abs=1e-5)  # C1


# --- the flow rule's relaxation (backward Euler, docs/physics.md, Return mapping) ------------------------------

@pytest.mark.parametrize("h", [0.04, 0.3, 0.5, 0.997, 1.0, 1.14, 2.5])
@pytest.mark.parametrize("x0,a,eta", [(10.0, 1e-3, 1.0), (1e3, 5.0, 30.0), (1e-4, 1e-2, 0.01), (50.0, 1e3, 3.0)])
def test_relaxation_solves_backward_euler(h, x0, a, eta):
    x = _core.relax_excess_stress(x0, a, eta, h)
    assert 0 <= x <= x0
    assert x + a * (x / eta) ** (1 / h) == pytest.approx(x0, rel=1e-10)


def test_relaxation_closed_forms():
    assert _core.relax_excess_stress(3.0, 2.0, 4.0, 1.0) == pytest.approx(3.0 / (1 + 2.0 / 4.0))
    x0, a, eta = 5.0, 0.7, 1.3
    expect = 2 * x0 / (1 + np.sqrt(1 + 4 * a * x0 / eta ** 2))  # h = 1/2
    assert _core.relax_excess_stress(x0, a, eta, 0.5) == pytest.approx(expect, rel=1e-12)
    assert _core.relax_excess_stress(-1.0, 1.0, 1.0, 0.5) == 0.0


@pytest.mark.parametrize("h", [0.04, 0.3, 0.74, 1.0, 1.14, 2.5])
@pytest.mark.parametrize("guess_factor", [1e-6, 0.3, 0.999, 1.7])
def test_relaxation_converges_from_any_warm_start(h, guess_factor):
    x0, a, eta = 40.0, 3.0, 2.0
    cold = _core.relax_excess_stress(x0, a, eta, h)
    warm = _core.relax_excess_stress(x0, a, eta, h, guess=min(cold * guess_factor, 0.999 * x0))
    assert warm == pytest.approx(cold, rel=1e-11)
