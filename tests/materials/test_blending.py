"""The blending models of section 4: the paper's numbers, the laws of blending (4.1), the Newtonian models (4.4), the
honey-mayo dip (Fig. 4a) and the model's domain."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saucepan import InputError, _core, blend, get_model
from saucepan.blending import parse_polynomial
from saucepan.materials import Material

ALL_MODELS = ["nonlinear", "linear", "multiplicative", "bingham", "kendall-monroe", "refutas", "refutas-approx",
              "general:q=0.6,p=0.5,f=-0.2/h-0.3+0.1h"]


def paper_blend(hs, etas, sigmas, alphas):
    """Eqs. (28)-(31) written out independently of the product (a test oracle)."""
    a = np.asarray(alphas, float) / np.sum(alphas)
    f = lambda h: 0.116 - 3.2 * h + 2.7 * h ** 2  # eq. (31)
    h = np.sum(a * np.asarray(hs) ** 1.4) ** (1 / 1.4)  # eq. (29), q = 1.4
    eta = np.sum(a * np.asarray(etas) ** f(np.asarray(hs))) ** (1 / f(h))  # eq. (30)
    sig = math.exp(np.sum(a * np.log(sigmas)))  # eq. (28), p = 0
    return h, eta, sig


def mat(label, h, eta, sigma_y, density=1000.0):
    return Material(label=label, name=label, h=h, eta=eta, sigma_y=sigma_y, density=density)


# --- the paper's model -------------------------------------------------------------------------------------------

def test_honey_mayo_5050_matches_eqs_28_to_31(library):
    ho, my = library.resolve("Ho_b"), library.resolve("My_b")
    b = blend([ho, my], [0.5, 0.5])
    h, eta, sig = paper_blend([0.995, 0.45], [6.88, 28.9], [8.42e-2, 53.0], [1, 1])
    assert b.h == pytest.approx(h, rel=1e-12)
    assert b.eta == pytest.approx(eta, rel=1e-12)
    assert b.sigma_y == pytest.approx(sig, rel=1e-12)
    # Literal values (hand-checked): h = 0.7432, eta = 5.464 Pa s^h, sigma_Y = sqrt(0.0842 * 53) = 2.112 Pa.
    assert (b.h, b.eta, b.sigma_y) == pytest.approx((0.743183, 5.46411, 2.112487), rel=1e-5)


@pytest.mark.parametrize("alphas", [(1, 3), (1, 1, 1), (0.2, 0.5, 0.3), (5, 1, 0.25)])
def test_nonlinear_matches_oracle_for_n_constituents(library, alphas):
    labels = ["My_b", "Ho_b", "Ms_b"][: len(alphas)]
    ms = [library.resolve(l) for l in labels]
    b = blend(ms, list(alphas))
    h, eta, sig = paper_blend([m.h for m in ms], [m.eta for m in ms], [m.sigma_y for m in ms], alphas)
    assert (b.h, b.eta, b.sigma_y) == pytest.approx((h, eta, sig), rel=1e-12)


def test_honey_mayo_dip_at_22_per_second(library):
    """Fig. 4a: at 22 /s the constituents' stresses nearly coincide and the mixtures' are lower."""
    ho, my = library.resolve("Ho_b"), library.resolve("My_b")
    rate = 22.0  # [1/s]
    s_ho, s_my = float(ho.stress(rate)), float(my.stress(rate))
    assert abs(s_ho - s_my) / s_my < 0.15  # they (nearly) coincide there
    for a in np.linspace(0.1, 0.9, 9):
        s_mix = float(blend([ho, my], [a, 1 - a]).stress(rate))
        assert s_mix < min(s_ho, s_my), a
    # "almost an order of magnitude" at 50:50: well below half of either constituent
    assert float(blend([ho, my], [1, 1]).stress(rate)) < 0.4 * min(s_ho, s_my)
    # linear blending cannot dip (it is what the paper argues against)
    assert float(blend([ho, my], [1, 1], "linear").stress(rate)) > min(s_ho, s_my)


def test_general_family_reproduces_the_paper_model(library):
    ms = [library.resolve("Ho_b"), library.resolve("My_b"), library.resolve("Ke")]
    a = blend(ms, [1, 2, 3], "nonlinear")
    g = blend(ms, [1, 2, 3], "general:q=1.4,p=0,f=0.116-3.2h+2.7h^2")
    assert (g.h, g.eta, g.sigma_y) == pytest.approx((a.h, a.eta, a.sigma_y), rel=1e-14)


def test_general_family_q_changes_h(library):
    ms = [library.resolve("Ho_b"), library.resolve("My_b")]
    q06 = blend(ms, [1, 1], "general:q=0.6,p=0,f=0.116-3.2h+2.7h^2")
    expect = (0.5 * 0.995 ** 0.6 + 0.5 * 0.45 ** 0.6) ** (1 / 0.6)  # eq. (29) with q = 0.6
    assert q06.h == pytest.approx(expect, rel=1e-12)
    p_half = blend(ms, [1, 1], "general:q=1.4,p=0.5,f=-0.384")
    assert p_half.sigma_y == pytest.approx((0.5 * 8.42e-2 ** 0.5 + 0.5 * 53.0 ** 0.5) ** 2, rel=1e-12)  # eq. (28)


def test_linear_and_multiplicative_definitions():
    A, B = mat("A", 0.5, 10.0, 20.0), mat("B", 0.9, 2.0, 5.0)
    lin = blend([A, B], [0.25, 0.75], "linear")  # eq. (16)
    assert (lin.h, lin.eta, lin.sigma_y) == pytest.approx((0.8, 4.0, 8.75), rel=1e-14)
    mul = blend([A, B], [0.25, 0.75], "multiplicative")  # eq. (17)
    expect = (0.5 ** 0.25 * 0.9 ** 0.75, 10 ** 0.25 * 2 ** 0.75, 20 ** 0.25 * 5 ** 0.75)
    assert (mul.h, mul.eta, mul.sigma_y) == pytest.approx(expect, rel=1e-13)


# --- section 4.4: Newtonian models ---------------------------------------------------------------------------------

NEWTONIAN = {"bingham": lambda x: 1 / x, "kendall-monroe": lambda x: x ** (1 / 3),
             "refutas-approx": lambda x: x ** -0.384, "multiplicative": math.log,
             "refutas": lambda x: 14.534 * math.log(math.log(x + 0.8)) + 10.975}


@pytest.mark.parametrize("model", sorted(NEWTONIAN))
@given(ea=st.floats(0.3, 1e3), eb=st.floats(0.3, 1e3), a=st.floats(0.01, 0.99))
@settings(max_examples=60, deadline=None)
def test_newtonian_models_are_sublinear(model, ea, eb, a):
    A, B = mat("A", 1.0, ea, 0.0), mat("B", 1.0, eb, 0.0)
    b = blend([A, B], [a, 1 - a], model)
    assert b.h == pytest.approx(1.0, rel=1e-14)
    F = NEWTONIAN[model]
    # each reduces to its eq. (20)-(23) for Newtonian fluids: F(eta) = a F(eta_A) + (1 - a) F(eta_B)
    assert F(b.eta) == pytest.approx(a * F(ea) + (1 - a) * F(eb), rel=1e-9, abs=1e-9)
    linear = a * ea + (1 - a) * eb
    if abs(ea - eb) > 1e-6 * max(ea, eb):
        assert b.eta < linear * (1 + 1e-12)
    assert min(ea, eb) * (1 - 1e-12) <= b.eta <= max(ea, eb) * (1 + 1e-12)


@pytest.mark.parametrize("model", sorted(NEWTONIAN))
def test_newtonian_models_cannot_dip_when_viscosities_coincide(model):
    """Section 3.2: with eta_A = eta_B these models give eta_A for every ratio: they miss the dip."""
    A, B = mat("A", 1.0, 7.0, 0.0), mat("B", 1.0, 7.0, 0.0)
    for a in (0.1, 0.5, 0.9):
        assert blend([A, B], [a, 1 - a], model).eta == pytest.approx(7.0, rel=1e-12)


# --- section 4.1: laws of blending, property-based --------------------------------------------------------------

h_in_domain = st.floats(0.3, 1.1)
eta_values = st.floats(0.25, 100.0)
sigma_values = st.one_of(st.just(0.0), st.floats(1e-6, 200.0))
materials = st.builds(lambda h, e, s: mat("M", h, e, s), h_in_domain, eta_values, sigma_values)
weights = st.floats(0.01, 10.0)


def same(x, y, rel=1e-9):
    return (x.h, x.eta, x.sigma_y) == pytest.approx((y.h, y.eta, y.sigma_y), rel=rel, abs=1e-300)


def as_material(b, label="AB"):
    return mat(label, b.h, b.eta, b.sigma_y)


@pytest.mark.parametrize("model", ALL_MODELS)
@given(A=materials, B=materials, wa=weights, wb=weights)
@settings(max_examples=40, deadline=None)
def test_commutative_law(model, A, B, wa, wb):  # eq. (3), (11)
    assert same(blend([A, B], [wa, wb], model), blend([B, A], [wb, wa], model), rel=1e-12)


@pytest.mark.parametrize("model", ALL_MODELS)
@given(A=materials, B=materials, wa=weights, wb=weights, k=st.floats(1e-3, 1e3))
@settings(max_examples=40, deadline=None)
def test_distributive_law(model, A, B, wa, wb, k):  # eq. (4)
    assert same(blend([A, B], [wa, wb], model), blend([A, B], [k * wa, k * wb], model), rel=1e-10)


@pytest.mark.parametrize("model", ALL_MODELS)
@given(A=materials, B=materials, wa=weights)
@settings(max_examples=40, deadline=None)
def test_zero_law(model, A, B, wa):  # eqs. (5), (12), (13)
    m = get_model(model)
    rows = [("A", A.h, A.eta, A.sigma_y), ("B", B.h, B.eta, B.sigma_y)]
    r = _core.Blender(rows, m).blend([wa, 0.0])  # B kept but with zero mass
    assert (r.h, r.eta, r.sigma_y) == pytest.approx((A.h, A.eta, A.sigma_y), rel=1e-12, abs=1e-300)
    assert same(blend([A, B], [wa, 0.0], model), A, rel=1e-12)


@pytest.mark.parametrize("model", ALL_MODELS)
@given(A=materials, w1=weights, w2=weights)
@settings(max_examples=40, deadline=None)
def test_identity_law(model, A, w1, w2):  # eqs. (7), (15)
    assert same(blend([A, A], [w1, w2], model), A, rel=1e-12)


@pytest.mark.parametrize("model", ALL_MODELS)
@given(A=materials, B=materials, C=materials, ma=weights, mb=weights, mc=weights)
@settings(max_examples=40, deadline=None)
def test_associative_law(model, A, B, C, ma, mb, mc):  # eqs. (6), (14): a blend of blends is the direct blend
    direct = blend([A, B, C], [ma, mb, mc], model)
    left = blend([as_material(blend([A, B], [ma, mb], model)), C], [ma + mb, mc], model)
    right = blend([A, as_material(blend([B, C], [mb, mc], model))], [ma, mb + mc], model)
    assert same(direct, left, rel=1e-8)
    assert same(direct, right, rel=1e-8)


@given(A=materials, B=materials, wa=weights, wb=weights)
@settings(max_examples=30, deadline=None)
def test_mass_conservation_and_volume_additivity(A, B, wa, wb):  # eq. (8); section 4 assumes volume conservation
    A = mat("A", A.h, A.eta, A.sigma_y, density=900.0)
    B = mat("B", B.h, B.eta, B.sigma_y, density=1400.0)
    b = blend([A, B], [wa, wb])
    assert sum(a for _, a in b.constituents) == pytest.approx(1.0, rel=1e-14)
    volume = wa / 900.0 + wb / 1400.0
    assert b.density == pytest.approx((wa + wb) / volume, rel=1e-12)


# --- the model's domain --------------------------------------------------------------------------------------------

def test_nonlinear_h_domain_is_between_the_roots_of_f():
    lo, hi = _core.nonlinear_h_domain()
    f = get_model("nonlinear").f
    assert abs(f(lo)) < 1e-12 and abs(f(hi)) < 1e-12
    assert lo == pytest.approx(0.0374, abs=1e-4) and hi == pytest.approx(1.1478, abs=1e-4)
    assert float(f(0.5)) < 0


@pytest.mark.parametrize("h", [0.02, 0.0374, 1.1478, 1.3])
def test_nonlinear_refuses_h_outside_its_domain(h):
    with pytest.raises(ValueError, match=r"constituent 'X': h must lie in \(0\.037.*1\.147.*got"):
        blend([mat("X", h, 1.0, 1.0), mat("Y", 0.5, 1.0, 1.0)], [1, 1])


def test_shear_thickening_blends_under_models_without_f_roots():
    b = blend([mat("X", 1.3, 1.0, 1.0), mat("Y", 0.5, 2.0, 1.0)], [1, 1], "multiplicative")
    assert b.h == pytest.approx(math.sqrt(1.3 * 0.5))


def test_general_model_refuses_f_changing_sign_between_constituents():
    with pytest.raises(ValueError, match="changes sign"):
        blend([mat("X", 0.3, 1.0, 1.0), mat("Y", 0.9, 2.0, 1.0)], [1, 1], "general:q=1,p=0,f=h-0.5")


def test_zero_weight_constituent_need_not_be_in_domain():
    b = blend([mat("X", 0.5, 2.0, 3.0), mat("Y", 1.5, 2.0, 3.0)], [1, 0])
    assert (b.h, b.eta, b.sigma_y) == pytest.approx((0.5, 2.0, 3.0))


def test_zero_yield_stress_floor_rule():
    """ln sigma_Y is undefined at 0: sub-floor values count as SIGMA_Y_FLOOR unless every constituent is sub-floor."""
    floor = _core.SIGMA_Y_FLOOR
    assert floor == 1e-7
    water, mayo = mat("W", 1.0, 1e-3 + 0.3, 0.0), mat("My", 0.442, 30.5, 70.8)
    b = blend([water, mayo], [1, 1])
    assert b.sigma_y == pytest.approx(math.sqrt(floor * 70.8), rel=1e-12)
    both_zero = blend([water, mat("W2", 0.9, 2.0, 0.0)], [1, 1])
    assert both_zero.sigma_y == 0.0
    tiny = blend([mat("a", 1.0, 1.0, 2e-8), mat("b", 1.0, 1.0, 6e-8)], [1, 1])
    assert tiny.sigma_y == pytest.approx(4e-8)  # linear below the floor


def test_eta_must_be_positive_for_power_warps():
    with pytest.raises(ValueError, match="constituent 'X': eta must be > 0"):
        blend([mat("X", 0.5, 0.0, 1.0), mat("Y", 0.5, 1.0, 1.0)], [1, 1])
    # linear blending has no such restriction
    assert blend([mat("X", 0.5, 0.0, 1.0), mat("Y", 0.5, 1.0, 1.0)], [1, 1], "linear").eta == pytest.approx(0.5)


@pytest.mark.parametrize("weights,msg", [([-1, 1], "weight of 'A' must be a finite number >= 0, got -1"),
                                         ([0, 0], "must not all be zero"),
                                         ([float("nan"), 1], "weight of 'A' must be a finite number >= 0")])
def test_bad_weights_are_named(weights, msg):
    with pytest.raises(ValueError, match=msg.replace("(", r"\(")):
        blend([mat("A", 0.5, 1.0, 1.0), mat("B", 0.6, 1.0, 1.0)], weights)


@pytest.mark.parametrize("text,terms", [("0.116-3.2h+2.7h^2", [(0, 0.116), (1, -3.2), (2, 2.7)]),
                                        ("1.5/h-0.4+h", [(-1, 1.5), (0, -0.4), (1, 1.0)]),
                                        ("-2/h^2+1e-1/h+3", [(-2, -2.0), (-1, 0.1), (0, 3.0)]),
                                        ("-0.384", [(0, -0.384)])])
def test_polynomial_parser(text, terms):
    got = parse_polynomial(text)
    assert [k for k, _ in got] == [k for k, _ in terms]
    assert [c for _, c in got] == pytest.approx([c for _, c in terms])


@pytest.mark.parametrize("text", ["", "0.1x", "h^", "2h3", "0.1**h"])
def test_polynomial_parser_rejects(text):
    with pytest.raises(InputError):
        parse_polynomial(text)


def test_blend_many_is_the_same_code_in_parallel(library):
    """The solver's per-particle path (blendMany, OpenMP) equals the one-off blend bit for bit."""
    ms = [library.resolve(l) for l in ("Ho_b", "My_b", "Ke")]
    rows = [(m.label, m.h, m.eta, m.sigma_y) for m in ms]
    bl = _core.Blender(rows, get_model("nonlinear"))
    rng = np.random.default_rng(1)
    alpha = rng.random((5000, 3))
    alpha[::7, 1] = 0.0
    many = bl.blend_many(alpha)
    for i in range(0, 5000, 97):
        one = bl.blend(list(alpha[i]))
        assert tuple(many[i]) == (one.h, one.eta, one.sigma_y)


def test_a_blends_surface_tension_is_the_mean_by_mass_fraction():
    """gamma = sum_i alpha_i gamma_i [N/m] over the mass fractions alpha_i (the solver's rule per particle), for
    every model: weights 1 and 3 of 0.072 and 0.02 N/m give 0.033 N/m; none is 0."""
    a = Material(label="A", name="A", h=1.0, eta=1.0, sigma_y=0.0, density=1000.0, surface_tension=0.072)
    b = Material(label="B", name="B", h=0.5, eta=2.0, sigma_y=1.0, density=1200.0, surface_tension=0.02)
    for model in ("nonlinear", "linear", "multiplicative"):
        got = blend([a, b], [1, 3], model)
        assert got.surface_tension == pytest.approx(0.25 * 0.072 + 0.75 * 0.02, rel=1e-15)
        assert got.to_json()["surface_tension"] == got.surface_tension
        assert got.to_json()["units"]["surface_tension"] == "N/m"
    assert blend([a], [2]).surface_tension == 0.072  # one constituent: its own
    assert blend([mat("X", 0.5, 1.0, 1.0), mat("Y", 0.6, 1.0, 1.0)], [1, 1]).surface_tension == 0.0


@pytest.mark.parametrize("fractions, gammas, msg", [
    ([0.5], [0.1, 0.2], "got 1 fractions for 2 surface tensions"),
    ([0.5, -0.5], [0.1, 0.2], "fractions[1] must be a finite number >= 0, got -0.5"),
    ([0.5, 0.5], [0.1, float("nan")], "surface_tensions[1] must be a finite number >= 0 [N/m], got nan"),
    ([0.5, 0.5], [-0.1, 0.2], "surface_tensions[0] must be a finite number >= 0 [N/m], got -0.1"),
    ([0, 0], [0.1, 0.2], "the fractions must not all be zero"),
])
def test_the_surface_tension_mean_names_a_bad_value(fractions, gammas, msg):
    with pytest.raises(_core.DomainError, match=re.escape(msg)):
        _core.blend_surface_tension(fractions, gammas)
