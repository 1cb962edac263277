"""Fuzzed bad input: random scenes, preset files and rheometer CSVs, valid and corrupted, through the command line's
own entry point (saucepan.cli.main, in-process so that hundreds of cases fit CI). Each must either pass or fail
with exit status 2 and one line naming what is wrong. Never a traceback, never status 70 (a bug of ours), never
a hang: Hypothesis's deadline bounds each case, and the sizes are bounded (a 10 x 10 x 10 cell domain)."""

import copy
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from saucepan import cli
from tests.fuzzing import paths

SCENE = {
    "format": "saucepan.scene/1", "units": "SI", "time": {"fps": 50, "frame_start": 1, "frame_end": 3},
    "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002, "walls": {"z-": "sticky"}},
    "solver": {"moduli_scale": 0.1},
    "fills": [{"shape": "box", "min": [0.004, 0.004, 0], "max": [0.016, 0.016, 0.01], "mixture": {"Ho": 1, "My": 1}}],
    "emitters": [{"center": [0.01, 0.01, 0.018], "radius": 0.002, "speed": 0.2, "mixture": {"Ho": 1}}],
    "colliders": [{"shape": "sphere", "center": [0.01, 0.01, 0.0], "radius": 0.003, "boundary": "slip"}],
    "surfacing": {"half_width": 3}, "output": {"checkpoint_every": 5},
}
PRESET = {
    "schema": "saucepan.preset/1", "label": "Gv", "name": "gravy", "aliases": ["gravy"], "h": 0.8, "eta": 2.0,
    "sigma_y": 1.5, "density": 1050, "color": "#6b3e1f", "source": "fuzz", "density_source": "fuzz",
    "density_from_paper": False,
}
CSV = "shear rate [1/s],shear stress [Pa]\n" + "".join(f"{g},{2 + 3 * g ** 0.7}\n" for g in (0.1, 1, 10, 100))

# values a clumsy or hostile user might put anywhere; no small positive floats, which would be valid sizes that
# make huge grids (those limits have their own tests)
ODD = st.sampled_from([None, True, False, 0, -1, 1, 3, 0.5, -0.002, 1e300, -1e300, 1e-300, "", "x", "Ho", "sticky",
                       "box", [], [0], [0, 0, 0], [1e300, 0, 0], ["a", "b", "c"], {}, {"Ho": 1}, {"Zz": -1},
                       float("inf"), float("nan")])


@st.composite
def mutated(draw, base):
    """@a base with 1-3 random edits: a value replaced, a key removed or an unknown key added."""
    d = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        spots = [p for p, _ in paths(d) if p]
        if not spots:
            break
        p = draw(st.sampled_from(spots))
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "remove", "add"]))
        if op == "replace":
            parent[p[-1]] = copy.deepcopy(draw(ODD))
        elif op == "remove" and isinstance(parent, dict):
            del parent[p[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "extra", "fps", "Shape"]))] = copy.deepcopy(draw(ODD))
    return d


def json_text(d):
    return json.dumps(d, allow_nan=True)


def corrupted(text):
    """Text bytes, some flipped, cut or padded."""
    raw = text.encode()
    return st.one_of(
        st.just(raw[: len(raw) // 2]),
        st.binary(min_size=0, max_size=300),
        st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)).map(
            lambda t: raw[:t[0]] + bytes([t[1]]) + raw[t[0] + 1:]),
    )


def run(capsys, *args):
    rc = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    assert rc in (0, 2), (rc, args, out.err)  # never 70: a bug of ours
    if rc == 2:
        lines = out.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("saucepan: error: "), out.err
    return rc


FUZZ = settings(max_examples=120, deadline=10_000, suppress_health_check=[HealthCheck.function_scoped_fixture],
                derandomize=True)


@FUZZ
@given(d=mutated(SCENE))
def test_fuzzed_scenes_validate_or_fail_in_one_line(tmp_path, capsys, d):
    p = tmp_path / "scene.json"
    p.write_text(json_text(d))
    run(capsys, "scene", "check", p)


@FUZZ
@given(raw=corrupted(json_text(SCENE)))
def test_corrupted_scene_files_fail_in_one_line(tmp_path, capsys, raw):
    p = tmp_path / "scene.json"
    p.write_bytes(raw)
    rc = run(capsys, "scene", "check", p)
    try:
        json.loads(raw)
    except ValueError:  # not JSON (or not UTF-8) at all: that must be refused; a flip of a digit may stay valid
        assert rc == 2


@FUZZ
@given(d=st.one_of(mutated(PRESET), st.just(PRESET)))
def test_fuzzed_preset_files_load_or_fail_in_one_line(tmp_path, capsys, d):
    folder = tmp_path / "presets"
    folder.mkdir(exist_ok=True)
    (folder / "Gv.json").write_text(json_text(d))
    run(capsys, "--presets", folder, "presets", "list")


@FUZZ
@given(raw=corrupted(json_text(PRESET)))
def test_corrupted_preset_files_fail_in_one_line(tmp_path, capsys, raw):
    folder = tmp_path / "presets"
    folder.mkdir(exist_ok=True)
    (folder / "Gv.json").write_bytes(raw)
    run(capsys, "--presets", folder, "presets", "list")


@FUZZ
@given(raw=st.one_of(corrupted(CSV), st.lists(st.tuples(st.sampled_from(["0", "-1", "1e300", "x", "", "1,5", "nan",
                                                                          "inf", "2", "10"]),
                                                         st.sampled_from(["0", "5", "-3", "1e-300", "y", "7"])),
                                               max_size=8).map(
    lambda rows: ("shear rate [1/s];shear stress [Pa]\n" + "".join(f"{a};{b}\n" for a, b in rows)).encode())))
def test_fuzzed_flow_curves_fit_or_fail_in_one_line(tmp_path, capsys, raw):
    p = tmp_path / "curve.csv"
    p.write_bytes(raw)
    run(capsys, "fit", p)


def test_the_unfuzzed_inputs_are_valid(tmp_path, capsys):
    """The bases of the fuzzing pass, so the failures above come from the edits."""
    p = tmp_path / "scene.json"
    p.write_text(json_text(SCENE))
    assert run(capsys, "scene", "check", p) == 0
    (tmp_path / "presets").mkdir()
    (tmp_path / "presets" / "Gv.json").write_text(json_text(PRESET))
    assert run(capsys, "--presets", tmp_path / "presets", "presets", "list") == 0
    (tmp_path / "c.csv").write_text(CSV)
    assert run(capsys, "fit", tmp_path / "c.csv") == 0
