"""Fitting eq. (2): recovery of known parameters, the sigma_Y >= 0 bound, rheometer exports, errors."""

import json

import numpy as np
import pytest

from saucepan import InputError, _core, fit_file, read_flow_curve

from tests.helpers import run_cli

RATES = np.geomspace(1, 200, 21)  # the paper's range [1/s]


def rel_objective(rates, stresses, h, eta, sy):
    return float(np.sum(((sy + eta * rates ** h - stresses) / stresses) ** 2))


@pytest.mark.parametrize("label,h,eta,sy", [("My", 0.442, 30.5, 70.8), ("Ho", 0.997, 17.4, 0.0),
                                            ("Wo", 0.928, 0.012, 0.016), ("Ke", 0.524, 3.4, 27.2),
                                            ("thick", 1.6, 0.5, 3.0)])
def test_recovers_exact_parameters(label, h, eta, sy):
    stress = sy + eta * RATES ** h
    r = _core.fit_herschel_bulkley(list(RATES), list(stress))
    assert r.h == pytest.approx(h, rel=1e-6)
    assert r.eta == pytest.approx(eta, rel=1e-5)
    assert r.sigma_y == pytest.approx(sy, rel=1e-4, abs=1e-6 * sy + 1e-9)
    assert max(abs(e) for e in r.relative_error) < 1e-6


def test_noisy_fit_is_the_relative_least_squares_minimum():
    rng = np.random.default_rng(3)
    stress = (53.0 + 28.9 * RATES ** 0.45) * (1 + 0.03 * rng.standard_normal(RATES.size))
    r = _core.fit_herschel_bulkley(list(RATES), list(stress))
    best = rel_objective(RATES, stress, r.h, r.eta, r.sigma_y)
    assert r.objective == pytest.approx(best, rel=1e-9)
    # no nearby parameter set does better (a local check of the argmin of eq. 2)
    for dh, de, ds in [(1e-3, 0, 0), (-1e-3, 0, 0), (0, 1e-2, 0), (0, -1e-2, 0), (0, 0, 0.1), (0, 0, -0.1)]:
        assert best <= rel_objective(RATES, stress, r.h + dh, r.eta * (1 + de), r.sigma_y + ds)
    assert r.h == pytest.approx(0.45, abs=0.05) and r.sigma_y == pytest.approx(53, rel=0.2)


def test_yield_stress_bound_is_active_when_data_want_a_negative_one():
    # A power law with an offset below zero: the unconstrained fit would give sigma_Y = -5 Pa.
    stress = -5.0 + 12.0 * RATES ** 0.6
    r = _core.fit_herschel_bulkley(list(RATES), list(stress))
    assert r.sigma_y == 0.0
    # ...and it is the best power law: the bound-constrained optimum
    for h in np.linspace(0.5, 0.8, 31):
        x = RATES ** h
        w = 1 / stress
        eta = np.sum(w * w * x * stress) / np.sum(w * w * x * x)
        assert r.objective <= rel_objective(RATES, stress, h, eta, 0.0) + 1e-12


def _csv(tmp_path, name, text, encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding))
    return p


def _rows(sep=",", dec=".", rate_scale=1.0, stress_scale=1.0):
    out = []
    for r in RATES:
        s = 70.8 + 30.5 * r ** 0.442
        out.append(sep.join(f"{v:.8g}".replace(".", dec) for v in (r * rate_scale, s * stress_scale)))
    return "\n".join(out)


def test_reads_plain_csv(tmp_path):
    p = _csv(tmp_path, "a.csv", "shear rate [1/s],shear stress [Pa]\n" + _rows())
    f = fit_file(p)
    assert (f.h, f.eta, f.sigma_y) == pytest.approx((0.442, 30.5, 70.8), rel=1e-4)


def test_reads_anton_paar_style_utf16_tab_export_with_unit_row_and_decimal_commas(tmp_path):
    text = ("Project:\tsauces\r\nTest:\tflow curve\r\n\r\nInterval and data points:\t1\t21\r\n"
            "Point No.\tShear Rate\tShear Stress\tViscosity\r\n\t[1/s]\t[mPa]\t[Pa·s]\r\n")
    rows = []
    for i, r in enumerate(RATES):
        s = 70.8 + 30.5 * r ** 0.442
        rows.append("\t".join([str(i + 1), f"{r:.8g}".replace(".", ","), f"{s * 1000:.8g}".replace(".", ","),
                               f"{s / r:.6g}".replace(".", ",")]))
    p = _csv(tmp_path, "export.csv", "\ufeff" + text + "\r\n".join(rows) + "\r\n", encoding="utf-16-le")
    c = read_flow_curve(p)
    assert len(c.rates) == 21 and c.rates[0] == pytest.approx(1.0)
    assert c.stresses[0] == pytest.approx(70.8 + 30.5, rel=1e-6)  # mPa converted to Pa
    f = fit_file(p)
    assert (f.h, f.eta, f.sigma_y) == pytest.approx((0.442, 30.5, 70.8), rel=1e-4)


def test_reads_semicolons_and_per_minute(tmp_path):
    p = _csv(tmp_path, "b.csv", "Shear rate (1/min);Shear stress (kPa)\n" + _rows(";", ",", 60.0, 1e-3))
    f = fit_file(p)
    assert (f.h, f.eta, f.sigma_y) == pytest.approx((0.442, 30.5, 70.8), rel=1e-4)


@pytest.mark.parametrize("text,msg", [
    ("rate,stress\n1,2\n2,3\n3,4\n", "column 'rate' has no unit"),
    ("speed [1/s],force [N]\n1,2\n", "no header row with a shear-rate column and a shear-stress column"),
    ("shear rate [1/s],shear stress [psi]\n1,2\n", "unit 'psi' is not a stress unit"),
    ("shear rate [rpm],shear stress [Pa]\n1,2\n", "unit 'rpm' is not a shear-rate unit"),
    ("shear rate [1/s],shear stress [Pa]\n1,2\n2,3\n", "needs at least 3 data rows"),
    ("shear rate [1/s],shear stress [Pa]\n1,2\n2,-3\n3,4\n", "line 3: shear stress [Pa] must be > 0"),
    ("shear rate [1/s],shear stress [Pa]\n0,2\n2,3\n3,4\n", "line 2: shear rate [1/s] must be > 0"),
])
def test_bad_flow_curves_are_named(tmp_path, text, msg):
    p = _csv(tmp_path, "bad.csv", text)
    with pytest.raises(InputError, match=None) as e:
        read_flow_curve(p)
    assert msg in str(e.value)
    r = run_cli("fit", p)
    assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr


def test_cli_fit_json_and_save_preset_round_trip(tmp_path):
    p = _csv(tmp_path, "gravy.csv", "shear rate [1/s],shear stress [Pa]\n" + _rows())
    presets = tmp_path / "presets"
    r = run_cli("--presets", presets, "fit", p, "--json", "--save-preset", "Gravy", "--density", "1050",
                "--color", "#6b3e1f", env={})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"h", "eta", "sigma_y", "relative_error"} <= set(out)
    assert len(out["relative_error"]) == 21 and max(map(abs, out["relative_error"])) < 1e-5
    saved = presets / "Gravy.json"
    assert out["saved_preset"] == str(saved)
    # the saved preset loads through the schema and blends like any other
    r = run_cli("--presets", presets, "blend", "Gravy=1", "--json")
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout)
    assert (b["h"], b["eta"], b["sigma_y"], b["density"]) == pytest.approx((out["h"], out["eta"], out["sigma_y"],
                                                                           1050.0))
    # saving again refuses to overwrite
    r = run_cli("--presets", presets, "fit", p, "--save-preset", "Gravy")
    assert r.returncode == 2 and "exists" in r.stderr
    r = run_cli("--presets", presets, "fit", p, "--save-preset", "Bad label")
    assert r.returncode == 2 and "label: must be a label" in r.stderr
