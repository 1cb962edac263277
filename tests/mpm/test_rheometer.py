"""The virtual rheometer reproduces the measured-space flow curve sigma_Y + eta rate^h within 10% (2-100 /s)."""

import json

import pytest

from saucepan import blend

from tests.helpers import run_cli

RATES = [2, 5, 10, 30, 100]


@pytest.mark.slow
@pytest.mark.parametrize("mixture", [["Ho_b=1"], ["My_b=1"], ["Ho_b=0.5", "My_b=0.5"]], ids=["Ho_b", "My_b", "50:50"])
def test_rheometer_reproduces_the_flow_curve(mixture, library):
    r = run_cli("rheometer", *mixture, "--rates", ",".join(map(str, RATES)), "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert [row["rate"] for row in rows] == RATES
    mats = [library.resolve(m.split("=")[0]) for m in mixture]
    b = blend(mats, [float(m.split("=")[1]) for m in mixture])
    for row in rows:
        expect = b.sigma_y + b.eta * row["rate"] ** b.h  # eq. (1) of the (blended) measured material
        assert row["stress"] == pytest.approx(expect, rel=0.10), row
        assert row["stress"] == pytest.approx(expect, rel=0.02), row  # in fact much closer


@pytest.mark.slow
def test_rheometer_shows_the_honey_mayo_dip():
    rows = {m: json.loads(run_cli("rheometer", *mix, "--rates", "22", "--json").stdout)[0]["stress"]
            for m, mix in {"Ho_b": ["Ho_b=1"], "My_b": ["My_b=1"], "mix": ["Ho_b=1", "My_b=1"],
                           "linear": ["Ho_b=1", "My_b=1", "--model", "linear"]}.items()}
    assert rows["mix"] < 0.5 * min(rows["Ho_b"], rows["My_b"])  # Fig. 4a, now through the solver
    assert rows["linear"] > min(rows["Ho_b"], rows["My_b"])


def test_paper_calibration_feeds_raw_values():
    """With calibration 'paper' the raw (sigma_Y, eta) go to the 3D model, whose simple-shear consistency is
    eta / 2^((h+1)/2) (docs/physics.md, Calibration): for Newtonian honey-like material, half the stress."""
    r = run_cli("rheometer", "Ho=1", "--rates", "10", "--calibration", "paper", "--json")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)[0]
    assert row["stress"] / row["expected"] == pytest.approx(2 ** (-(0.997 + 1) / 2), rel=0.03)


@pytest.mark.parametrize("args,msg", [(["--rates", "0"], "every rate must be a number > 0"),
                                      (["--rates", "a,b"], "must be numbers separated by commas"),
                                      (["--rates", "10", "--model", "nope"], "unknown model")])
def test_rheometer_bad_input(args, msg):
    r = run_cli("rheometer", "Ho_b=1", *args)
    assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_rheometer_matches_every_table_1_sauce_within_half_a_percent(library):
    """The default integrator (the projection, every mu by the shear modulus rule at the measured rate) reproduces
    each of Table 1's 21 measured flow curves within 0.5% at 3, 30 and 90 /s (issue 29; measured: at most 0.05%)."""
    from saucepan.rheometer import measure

    labels = [m.label for m in library]
    assert len(labels) >= 21
    worst = 0.0
    for label in labels:
        m = library.resolve(label)
        for row in measure([m], [1.0], [3, 30, 90], threads=1):
            expect = m.sigma_y + m.eta * row.rate ** m.h  # eq. (1), rheometer values [Pa]
            assert row.stress == pytest.approx(expect, rel=0.005), (label, row)
            worst = max(worst, abs(row.stress / expect - 1))
    print(f"worst relative error over {len(labels)} sauces: {worst:.2e}")
