"""The command line's exact forms, as scripts rely on them, and its error path: status 2, one line, no traceback."""

import json

import numpy as np
import pytest

from tests.helpers import run_cli


def test_presets_list_json():
    r = run_cli("presets", "list", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert len(rows) == 21
    for row in rows:
        assert {"label", "name", "h", "eta", "sigma_y", "density"} <= set(row)
    my = next(row for row in rows if row["label"] == "My")
    assert (my["h"], my["eta"], my["sigma_y"], my["name"]) == (0.442, 30.5, 70.8, "mayonnaise")


def test_presets_list_text_and_show():
    r = run_cli("presets", "list")
    assert r.returncode == 0 and "Ho_b" in r.stdout and "sigma_y [Pa]" in r.stdout
    r = run_cli("presets", "show", "honey", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["label"] == "Ho"


def test_presets_show_gives_the_surface_tension_with_its_unit(tmp_path):
    """Every quantity with its unit: the text's numbers carry [unit], the JSON a units object; surface_tension
    gamma [N/m] is one (water's at the specimen's temperature for the built-in presets, a user preset's own)."""
    r = run_cli("presets", "show", "honey")
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line.split(None, 1)[1] for line in r.stdout.splitlines()}
    assert rows["surface_tension"] == "0.07285 [N/m]" and rows["surface_tension_source"].startswith("IAPWS")
    assert rows["eta"] == "17.4 [Pa s^h]" and rows["density"].endswith(
        " [kg/m^3]")
    d = json.loads(run_cli("presets", "show", "honey", "--json").stdout)
    assert d["surface_tension"] == 0.07285 and d["units"]["surface_tension"] == "N/m" and d["units"]["eta"] == "Pa s^h"
    sx = json.loads(run_cli("presets", "show", "Ho", "--json").stdout)
    sx = {k: v for k, v in sx.items() if k not in ("path", "units")} | {
        "schema": "saucepan.preset/1", "label": "Sx", "name": "tense test sauce", "aliases": [],
        "surface_tension": 0.065}
    (tmp_path / "Sx.json").write_text(json.dumps(sx))
    r = run_cli("--presets", tmp_path, "presets", "show", "Sx")
    assert r.returncode == 0, r.stderr
    assert "surface_tension        0.065 [N/m]" in r.stdout
    assert json.loads(run_cli("--presets", tmp_path, "presets", "show", "Sx", "--json").stdout)[
        "surface_tension"] == 0.065


def test_blend_shows_the_mass_fraction_mean_of_the_surface_tension(tmp_path):
    """gamma = sum_i alpha_i gamma_i [N/m] over the mass fractions alpha_i: 1:3 of 0.064 and 0 N/m is 0.016."""
    sx = json.loads(run_cli("presets", "show", "My", "--json").stdout)
    sx = {k: v for k, v in sx.items() if k not in ("path", "units")} | {
        "schema": "saucepan.preset/1", "label": "Sx", "name": "tense test sauce", "aliases": [],
        "surface_tension": 0.064}
    (tmp_path / "Sx.json").write_text(json.dumps(sx))
    (tmp_path / "Sz.json").write_text(json.dumps(sx | {"label": "Sz", "name": "slack test sauce",
                                                       "surface_tension": 0.0}))
    b = json.loads(run_cli("--presets", tmp_path, "blend", "Sx=1", "Sz=3", "--json").stdout)
    assert b["surface_tension"] == pytest.approx(0.016, rel=1e-15) and b["units"]["surface_tension"] == "N/m"
    r = run_cli("--presets", tmp_path, "blend", "Sx=1", "Sz=3")
    assert r.returncode == 0 and "  gamma   = 0.016 [N/m]" in r.stdout, r.stdout
    r = run_cli("blend", "Ho=1", "Ho_b=1")  # the built-in presets carry water's at 19.27 and 26.2 degC
    assert "  gamma   = 0.07232 [N/m]" in r.stdout, r.stdout


def test_blend_prints_the_paper_models_numbers():
    r = run_cli("blend", "Ho_b=0.5", "My_b=0.5", "--json")
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout)
    # eqs. (28)-(31), written out
    f = lambda h: 0.116 - 3.2 * h + 2.7 * h * h
    h = (0.5 * 0.995 ** 1.4 + 0.5 * 0.45 ** 1.4) ** (1 / 1.4)
    eta = (0.5 * 6.88 ** f(0.995) + 0.5 * 28.9 ** f(0.45)) ** (1 / f(h))
    sy = (8.42e-2 * 53.0) ** 0.5
    assert (b["h"], b["eta"], b["sigma_y"]) == pytest.approx((h, eta, sy), rel=1e-12)
    assert b["model"] == "nonlinear"


def test_blend_weights_are_normalised_and_artist_names_work():
    a = json.loads(run_cli("blend", "honey=1", "mayo=3", "--json").stdout)
    b = json.loads(run_cli("blend", "Ho=0.25", "My=0.75", "--json").stdout)
    assert (a["h"], a["eta"], a["sigma_y"]) == (b["h"], b["eta"], b["sigma_y"])


@pytest.mark.parametrize("model", ["linear", "multiplicative", "bingham", "kendall-monroe", "refutas",
                                   "refutas-approx", "general:q=0.6,p=0,f=0.116-3.2h+2.7h^2"])
def test_blend_models_differ_from_the_paper_model(model):
    base = json.loads(run_cli("blend", "Ho_b=1", "My_b=1", "--json").stdout)
    r = run_cli("blend", "Ho_b=1", "My_b=1", "--model", model, "--json")
    assert r.returncode == 0, r.stderr
    other = json.loads(r.stdout)
    assert (other["h"], other["eta"], other["sigma_y"]) != (base["h"], base["eta"], base["sigma_y"])


def test_blend_text_output_states_units():
    r = run_cli("blend", "Ho_b=0.5", "My_b=0.5")
    assert r.returncode == 0 and "[Pa s^h]" in r.stdout and "[Pa]" in r.stdout and "0.743183" in r.stdout


BAD_INPUT = [
    (["blend", "Ho_b=abc"], "Ho_b: weight must be a number >= 0, got 'abc'"),
    (["blend", "Ho_b"], "'Ho_b': write LABEL=WEIGHT"),
    (["blend", "Ho_b=-1", "My=1"], "Ho_b: weight must be a finite number >= 0, got -1"),
    (["blend", "Ho_b=0", "My=0"], "weights: must not all be zero"),
    (["blend", "Xyz=1"], "preset 'Xyz': no such label or name"),
    (["blend", "Ho=1", "Ho=1"], "Ho: given twice"),
    (["blend", "Ho=1", "--model", "magic"], "--model magic: unknown model; allowed: nonlinear"),
    (["blend", "Ho=1", "Wo=1", "--model", "refutas"], "constituent 'Wo': eta must be > 0.2"),
    (["blend", "Ho=1", "--model", "general:q=1"], "f is required"),
    (["blend", "Ho=1", "--model", "general:q=x,f=1"], "q and p must be numbers"),
    (["blend"], "the following arguments are required: LABEL=WEIGHT"),
    (["nonsense"], "invalid choice: 'nonsense'"),
    (["fit", "/nonexistent.csv"], "/nonexistent.csv: cannot read"),
    (["plot", "Ho=1", "My=1", "--out", "x.jpg"], "--out x.jpg: must be a .png file"),
    (["--presets", "/nonexistent", "presets", "list"], "--presets /nonexistent: not a folder"),
    (["blend", "Ho=1", "honey=1"], "blend: Ho and honey are the same preset 'Ho' (honey)"),
    (["blend"] + [f"{m}=1" for m in ("Ho", "My", "To", "Oy", "Ms", "Bb", "Wo", "Ke", "Ho_b")],
     "blend: at most 8 constituents (as in a scene), got 9"),
    (["blend", "Ho=1", "My=1", "--model", "general:q=-5,p=1e300,f=0.116-3.2h+2.7h^2"],
     "--model general:q=-5,p=1e300,f=0.116-3.2h+2.7h^2: gives sigma_y = inf for this mixture"),
    (["blender", "extension", "--out", "no/such/x.zip"], "--out no/such/x.zip: the folder no/such does not exist"),
    (["preview", "somewhere", "--out", "sheets"], "--out sheets: is a folder; give a file path ending in .png"),
    (["bake", "missing.json", "--preview", "no/such/x.png"], "--preview no/such/x.png: the folder no/such does not"),
    (["bake", "missing.json", "--preview", "x.jpg"], "--preview x.jpg: must be a .png file"),
    (["fit", "binary.csv"], "binary.csv: not a flow-curve table: it holds binary data"),
    (["fit", "broken.csv"], "broken.csv: not a flow-curve table: new-line character seen in unquoted field"),
    (["fit", "constant.csv"], "constant.csv: the stress hardly grows with the shear rate (5 to 5 Pa over 1 to 8 1/s)"),
]


@pytest.fixture(autouse=True)
def bad_files(tmp_path):
    """Files the bad-input cases name, in the folder they run in."""
    (tmp_path / "sheets").mkdir()
    (tmp_path / "binary.csv").write_bytes(bytes(range(256)) * 8)
    (tmp_path / "broken.csv").write_bytes(b'shear rate [1/s],shear\r stress [Pa]\n1,"2\r3\n' +
                                          bytes(range(1, 255)) * 3)  # a stray CR: the csv module's own error
    (tmp_path / "constant.csv").write_text("shear rate [1/s],shear stress [Pa]\n1,5\n2,5\n4,5\n8,5\n")


@pytest.mark.parametrize("args,msg", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_exits_2_with_one_line(args, msg, tmp_path):
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("saucepan: error: ")
    assert msg in lines[0]


def test_plot_writes_log_log_flow_curves(tmp_path):
    out = tmp_path / "curves.png"
    r = run_cli("plot", "Ho_b=0.5", "My_b=0.5", "--model", "nonlinear", "--model", "linear", "--out", out)
    assert r.returncode == 0, r.stderr
    import matplotlib.image

    img = matplotlib.image.imread(out)
    assert img.shape[0] > 300 and img.shape[1] > 800
    # the nonlinear blend's colour (matplotlib C0, #1f77b4) and the linear's (#d62728) are both drawn
    rgb = img[..., :3]
    for colour in ((0x1F, 0x77, 0xB4), (0xD6, 0x27, 0x28)):
        close = np.all(np.abs(rgb - np.array(colour) / 255.0) < 0.05, axis=-1)
        assert close.sum() > 200, colour


def test_demo_is_the_main_job_until_a_bake_exists(tmp_path):
    r = run_cli("demo", "--out", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo" / "flow_curves.png").stat().st_size > 10_000
    assert "nonlinear blend" in r.stdout and "linear blend" in r.stdout


MAIN_REFUSALS = [
    (["--out", "afile"], "--out afile: is a file, not a folder"),
    (["--out", "afile/x"], "--out afile/x: the folder is not writable"),
    (["--out", "/proc/self/fuzz"], "--out /proc/self/fuzz: the folder is not writable"),
    (["--out", "loop/x"], "--out loop/x: Too many levels of symbolic links"),
    (["--out", "x" * 300], "--out xxxxxxxxxx"),
    (["--out", "linked"], "--out linked: linked is a symbolic link"),
    (["--threads", "0"], "--threads: must be a whole number from 1 to 1024, got 0"),
    (["--blender", "afile"], "--blender afile: is not a program"),
    (["--blender", "no-such-blender"], "--blender: no such program: no-such-blender"),
    (["--blender", ""], "--blender: is empty"),
]


@pytest.mark.parametrize("args,msg", MAIN_REFUSALS, ids=[" ".join(a)[:30] for a, _ in MAIN_REFUSALS])
def test_main_refuses_before_it_logs_or_bakes(args, msg, tmp_path):
    """Issue 31: saucepan main logged "baking ... into ..." before its --out was refused (the folder's checks ran
    inside the bake), and a --blender given that is no program was found out only after minutes of baking."""
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "loop").symlink_to("loop")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "linked").symlink_to("elsewhere")
    before = sorted(p.name for p in tmp_path.iterdir())
    r = run_cli("main", *args, cwd=tmp_path, env={"BLENDER": ""})
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("saucepan: error: ") and msg in lines[0], r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no out/main made
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_main_refuses_a_users_frame_in_its_render_folder_before_it_bakes(tmp_path):
    """Issue 31: a frame_0001.png of the user's in out/main/render (no render.json lists it) was refused only by the
    render, after minutes of baking, with exit 1; now main refuses it first, and it stays as it was."""
    render = tmp_path / "out" / "main" / "render"
    render.mkdir(parents=True)
    (render / "frame_0001.png").write_bytes(b"the user's picture")
    r = run_cli("main", cwd=tmp_path, env={"BLENDER": ""})
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "holds frame_0001.png, which saucepan render did not write" in lines[0], r.stderr
    assert sorted(p.name for p in (tmp_path / "out" / "main").iterdir()) == ["render"]
    assert (render / "frame_0001.png").read_bytes() == b"the user's picture"


def test_models_lists_every_model():
    r = run_cli("models", "--json")
    names = {m["name"] for m in json.loads(r.stdout)}
    assert names == {"nonlinear", "linear", "multiplicative", "bingham", "kendall-monroe", "refutas",
                     "refutas-approx", "general"}


def test_a_bug_of_ours_is_one_line_and_a_log_to_report(tmp_path, monkeypatch, capsys):
    """Tracebacks are for our own bugs, and even those reach the user as one line that says so and names a log
    holding the traceback, the command and the versions; exit status 70 (EX_SOFTWARE), not 2 (bad input)."""
    from saucepan import cli

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli.presets, "cmd_list", broken)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cli.main(["presets", "list"]) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "saucepan: internal error: ZeroDivisionError: a bug. This is a bug in saucepan" in err
    (log,) = (tmp_path / "saucepan").glob("crash-*.log")
    assert str(log) in err
    text = log.read_text()
    assert "Traceback" in text and "ZeroDivisionError: a bug" in text and "presets list" in text


@pytest.mark.parametrize("delay", [0.25, 0.5, 1.0])
def test_sigterm_from_the_first_instant_is_130_and_one_line(delay):
    """A command stopped while it still loads (the compiled core, numpy, the presets: most of a second on a busy
    machine) ends as one stopped later does: exit status 130 and one line, not the default SIGTERM death (-15).
    (Only the interpreter's own start, some 50 ms before saucepan.__main__ runs, is too early to catch.)"""
    import signal
    import subprocess
    import time

    from tests.helpers import SAUCEPAN

    p = subprocess.Popen([str(SAUCEPAN), "rheometer", "Ho=1", "--rates", "1,2,5,10,20,50"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130, (p.returncode, err)
    assert err.count("\n") == 1 and err.startswith("saucepan: ") and "Traceback" not in err, err


def _stop_while_a_class_is_made():
    """What a SIGTERM does when it lands while a module's dataclass is being made: the handler's KeyboardInterrupt
    raised in a field's __set_name__, which Python 3.11 wraps in a RuntimeError (the failure seen once in 1,087 fast
    tests: the previous test at 0.25 s, its stop landing in saucepan.presets' Library as it loaded)."""

    class Field:
        def __set_name__(self, owner, name):
            raise KeyboardInterrupt

    try:
        type("Library", (), {"warnings": Field()})
    except BaseException as e:
        return e
    raise AssertionError("no exception")


def test_a_stop_that_python_wraps_is_still_a_stop(monkeypatch, capsys):
    """The wrapped stop (or the bare one, on a Python that does not wrap it) ends the command as any stop does: exit
    status 130 and one line, not a traceback (python -m saucepan, while it loads) nor "internal error" (70, the
    command line's own net), and no crash log."""
    import runpy

    from saucepan import cli
    from saucepan.signals import stopped_by

    wrapped = _stop_while_a_class_is_made()
    assert stopped_by(wrapped)
    assert not stopped_by(RuntimeError("a bug"))

    def broken(args):
        raise wrapped

    monkeypatch.setattr(cli.presets, "cmd_list", broken)
    assert cli.main(["presets", "list"]) == 130
    assert capsys.readouterr().err == "saucepan: interrupted\n"

    def loading():
        raise _stop_while_a_class_is_made()

    main = runpy.run_module("saucepan.__main__")["main"]
    monkeypatch.setattr(cli, "main", loading)
    assert main() == 130
    assert capsys.readouterr().err == "saucepan: interrupted\n"
