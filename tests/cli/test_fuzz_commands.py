"""Fuzzed arguments of every command and damaged versions of every file the project reads (scene, preset, CSV,
OBJ/PLY, bake.json, wedge.json, render.json, VDB, checkpoints), through the command line's own entry point
(saucepan.cli.main, in-process). Every case must end with exit 0, or exit 2 and one line naming what is wrong;
never a traceback, never exit 70, never a hang, and the user's files (sentinels in every folder a command reads
or writes, another bake reachable through symlinks) untouched. The harness is tests/fuzzing.py.

Each example runs in a world of its own: the input files, a bake, a wedge, a render's folder, a user's folder
holding files named as ours (variants/000_speed0.1.json, compare/contact_sheet.png, render.json, blender.log), a
victim bake that symlinks point into, a symlink loop, a file where a folder is expected, an unwritable folder.
What runs is bounded: tiny scenes (10 x 10 x 10 cells, 2 frames), a fake Blender (a Python script that writes
good images, nothing, garbage, or malformed lines), Dask's cluster replaced by a stand-in that ends the case
where a valid wedge would start baking, an extension built from a fake wheel. Bounded counts that could exhaust
memory (10,000 emitters, 100,000 fills) run in a subprocess limited to 4 GB and 30 s."""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from tests import fuzzing as fz
from tests.helpers import ROOT, run_cli

pytestmark = pytest.mark.slow  # about 4 minutes on 2 cores: the fast subset leaves it out, CI runs it

SCENE = {
    "format": "saucepan.scene/1", "name": "fz", "units": "SI", "time": {"fps": 50, "frame_start": 1, "frame_end": 2},
    "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002, "walls": {"z-": "sticky"}},
    "solver": {"moduli_scale": 0.1},
    "fills": [{"shape": "box", "min": [0.006, 0.006, 0], "max": [0.014, 0.014, 0.008], "mixture": {"Ho": 1}}],
    "emitters": [{"center": [0.01, 0.01, 0.016], "radius": 0.002, "speed": 0.2, "mixture": {"My": 1}}],
    "colliders": [{"shape": "plane", "point": [0.01, 0.01, 0.001], "normal": [0.2, 0, 1], "boundary": "sticky"}],
    "output": {"checkpoint_every": 1},
}
MESH_SCENE = {**SCENE, "name": "fz mesh", "emitters": [],
              "fills": [{"shape": "mesh", "file": "cube.obj", "mixture": {"Ho": 1}}],
              "colliders": [{"shape": "mesh", "file": "cube.ply", "boundary": "sticky"}]}
PRESET = {"schema": "saucepan.preset/1", "label": "Gv", "name": "gravy", "aliases": ["gravy"], "h": 0.8, "eta": 2.0,
          "sigma_y": 1.5, "density": 1050, "color": "#6b3e1f", "source": "fuzz", "density_source": "fuzz",
          "density_from_paper": False}
CSV = "shear rate [1/s],shear stress [Pa]\n" + "".join(f"{g},{2 + 3 * g ** 0.7}\n" for g in (0.1, 1, 10, 100))
SPEC = {"format": "saucepan.wedge/1", "name": "fz wedge", "base": "scene.json", "frames": [1, 2],
        "vary": [{"path": "emitters[0].speed", "values": [0.1]}]}
VARIANT = "000_speed0.1"  # the variant the wedge of the assets bakes (and the name of a user's file in out/variants/)


def cube(lo=0.006, size=0.008):
    v = [[lo + size * (i & 1), lo + size * ((i >> 1) & 1), lo + size * ((i >> 2) & 1)] for i in range(8)]
    t = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2],
         [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return v, t


def obj_text(v, t):
    return "".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in t)


def ply_text(v, t):
    return ("ply\nformat ascii 1.0\n" f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {len(t)}\nproperty list uchar int vertex_indices\nend_header\n"
            + "".join(f"{a} {b} {c}\n" for a, b, c in v) + "".join(f"3 {a} {b} {c}\n" for a, b, c in t))


# --- the fake Blender --------------------------------------------------------------------------------------------

FAKE_BLENDER = r'''#!{python}
"""A stand-in for Blender: it reads the render job after "--" and behaves as KIND says."""
import json, os, signal, sys
KIND = {kind!r}
job = json.load(open(sys.argv[sys.argv.index("--") + 1])) if "--" in sys.argv else {{}}
outs = job.get("outputs") or []
w, h = (job.get("resolution") or [32, 24])[:2]
def png(path):
    from PIL import Image
    Image.new("RGBA", (int(w), int(h)), (200, 120, 40, 255)).save(path)
if KIND == "ok":
    print("SAUCEPAN_INFO " + json.dumps({{"blender": "9.9 (fake)", "denoiser": "none"}}), flush=True)
    for f, p in zip(job.get("frames") or [], outs):
        png(p)
        print("SAUCEPAN_FRAME " + json.dumps({{"frame": f, "path": p, "seconds": 0.01}}), flush=True)
elif KIND == "nothing":
    pass
elif KIND == "info-only":
    print("SAUCEPAN_INFO " + json.dumps({{"blender": "9.9 (fake)", "denoiser": "none"}}))
elif KIND == "exit1":
    print("Error: something went wrong in the fake Blender"); sys.exit(1)
elif KIND == "segv":
    print("Blender 9.9 (fake)", flush=True); os.kill(os.getpid(), signal.SIGSEGV)
elif KIND == "error-line":
    print("SAUCEPAN_ERROR Blender 3.0.0 is too old"); sys.exit(1)
elif KIND == "bad-json":
    print("SAUCEPAN_INFO {{not json"); print("SAUCEPAN_FRAME {{\"frame\": ")
elif KIND == "bad-shape":
    print("SAUCEPAN_INFO [1, 2]"); print("SAUCEPAN_FRAME {{}}"); print('SAUCEPAN_FRAME "x"')
    print('SAUCEPAN_FRAME {{"frame": "one", "path": 3, "seconds": "slow"}}')
elif KIND == "garbage-png":
    for p in outs:
        open(p, "wb").write(os.urandom(64))
    print("SAUCEPAN_INFO " + json.dumps({{"blender": "9.9 (fake)", "denoiser": "none"}}))
elif KIND == "binary":
    sys.stdout.buffer.write(b"\xff\xfe\x00SAUCEPAN_INFO \xff\n" * 3); sys.exit(3)
elif KIND == "wrong-files":
    for p in outs:
        png(p + ".other.png")
'''
FAKE_KINDS = ["ok", "nothing", "info-only", "exit1", "segv", "error-line", "bad-json", "bad-shape", "garbage-png",
              "binary", "wrong-files"]


# --- the assets, made once; each example's world is a copy -------------------------------------------------------


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    a = tmp_path_factory.mktemp("fuzz-assets")
    (a / "scene.json").write_text(json.dumps(SCENE))
    r = run_cli("bake", a / "scene.json", "--out", a / "bake")
    assert r.returncode == 0, r.stderr
    r = run_cli("wedge", a / "scene.json", "--vary", "emitters[0].speed=0.1", "--out", a / "wedge", "--workers",
                "1", "--frames", "1:2")
    assert r.returncode == 0, r.stderr
    fakes = a / "fakes"
    fakes.mkdir()
    for kind in FAKE_KINDS:
        p = fakes / f"fake-blender-{kind}"
        p.write_text(FAKE_BLENDER.format(python=sys.executable, kind=kind))
        p.chmod(0o755)
    r = run_cli("render", a / "bake", "--frames", "2", "--out", a / "renders", "--blender", fakes / "fake-blender-ok",
                "--resolution", "32x24", "--samples", "1")
    assert r.returncode == 0, r.stderr
    wheels = a / "wheels"
    wheels.mkdir()
    with zipfile.ZipFile(wheels / "saucepan-0.1.0-cp311-cp311-manylinux_2_17_x86_64.whl", "w") as z:
        z.writestr("saucepan/__init__.py", "")
    (a / "wheels-empty").mkdir()
    r = run_cli("blender", "extension", "--out", a / "ext.zip", "--wheels", wheels)
    assert r.returncode == 0, r.stderr
    # a folder nothing may write to: immutable (root writes through a mode of 555), else read-only
    ro = a / "unwritable"
    ro.mkdir()
    (ro / "user.txt").write_text("the user's\n")
    immutable = subprocess.run(["chattr", "+i", str(ro)], capture_output=True).returncode == 0 if shutil.which(
        "chattr") else False
    if not immutable:
        ro.chmod(0o555)
    yield a
    if immutable:
        subprocess.run(["chattr", "-i", str(ro)], capture_output=True)
    ro.chmod(0o755)


@pytest.fixture(scope="module")
def no_cluster():
    """Dask's LocalCluster and Client replaced by a stand-in that ends the case: a wedge that gets that far would
    start baking, which the fuzzing does not do (tests/wedge bakes)."""
    import distributed

    saved = distributed.LocalCluster, distributed.Client

    def refuse(*args, **kwargs):
        raise ClusterReached("a valid wedge reached Dask")

    distributed.LocalCluster = distributed.Client = refuse
    yield
    distributed.LocalCluster, distributed.Client = saved


class ClusterReached(BaseException):
    pass


#: In every world: files no command may change or delete, whatever it is given (prefixes of relative paths).
NEVER_TOUCH = ("victim/", "out/", "user.txt", "afile", "project/", "scene.json", "scene_mesh.json", "cube.obj",
               "cube.ply", "spec.json", "curve.csv", "presets/", "inputs/")


def make_world(assets: Path, parent: Path, parts=()) -> Path:
    """A fresh world (see the module's docstring); @a parts: which of "bakes", "wedges", "renders", "ext" it holds
    besides the input files and the user's folders (copying them all for every example would double the time)."""
    w = fz.fresh(parent)
    for name in ("scene.json",):
        shutil.copy(assets / name, w / name)
    (w / "scene_mesh.json").write_text(json.dumps(MESH_SCENE))
    (w / "cube.obj").write_text(obj_text(*cube()))
    (w / "cube.ply").write_text(ply_text(*cube(0.0, 0.004)))
    (w / "spec.json").write_text(json.dumps(SPEC))
    (w / "curve.csv").write_text(CSV)
    (w / "presets").mkdir()
    (w / "presets" / "Gv.json").write_text(json.dumps(PRESET))
    (w / "inputs").mkdir()
    shutil.copytree(assets / "bake", w / "victim", symlinks=True)  # another bake, reached through symlinks
    if "bakes" in parts:
        for name in ("bake", "dbake"):
            shutil.copytree(assets / "bake", w / name, symlinks=True)
        # a bake whose checkpoints and a frame are symlinks into the victim
        shutil.copytree(assets / "bake", w / "bake_linked", symlinks=True)
        shutil.rmtree(w / "bake_linked" / "checkpoints")
        (w / "bake_linked" / "checkpoints").symlink_to(w / "victim" / "checkpoints")
        (w / "bake_linked" / "surface_0002.vdb").unlink()
        (w / "bake_linked" / "surface_0002.vdb").symlink_to(w / "victim" / "surface_0002.vdb")
    if "wedges" in parts:
        for name in ("wedge", "dwedge"):
            shutil.copytree(assets / "wedge", w / name, symlinks=True)
        # a wedge whose variant folder is a symlink to another bake (the victim)
        shutil.copytree(assets / "wedge", w / "wedge_linked", symlinks=True)
        shutil.rmtree(w / "wedge_linked" / VARIANT)
        (w / "wedge_linked" / VARIANT).symlink_to(w / "victim")
    if "renders" in parts:
        shutil.copytree(assets / "renders", w / "renders")
    if "ext" in parts:
        shutil.copy(assets / "ext.zip", w / "ext.zip")
    # a user's folder holding files named as ours: none listed in a record of ours
    out = w / "out"
    (out / "variants").mkdir(parents=True)
    (out / "compare").mkdir()
    (out / "user.txt").write_text("the user's notes\n")
    (out / "variants" / f"{VARIANT}.json").write_text('{"the user": "variant"}\n')
    (out / "compare" / "contact_sheet.png").write_bytes(b"\x89PNG the user's sheet")
    (out / "render.json").write_text('{"the user": "render record"}\n')
    (out / "blender.log").write_text("the user's log\n")
    (w / "user.txt").write_text("the user's\n")
    (w / "afile").write_text("a file, not a folder\n")
    (w / "project").mkdir()  # a source tree
    (w / "project" / "pyproject.toml").write_text("[project]\nname = 'theirs'\n")
    (w / "project" / ".git").mkdir()
    (w / "project" / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (w / "loop").symlink_to(w / "loop")
    (w / "loopa").symlink_to(w / "loopb")
    (w / "loopb").symlink_to(w / "loopa")
    (w / "tovictim").symlink_to(w / "victim")
    (w / "xdg").mkdir()
    return w


def place(p: Path, raw: bytes) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(raw)
    return p


#: Paths a user might give where a file or folder is read: good ones are added per command.
BAD_INPUTS = ["", "x" * 301, "missing", "missing/deeper/x", "afile/x", "loop", "loop/x", "loopa", "/proc/self/cmdline",
              "/proc/self/mem", "/proc", "/dev/null", "/", "-", "~", "project"]
#: Paths a user might give where a file or folder is written: good ones are added per command. No /dev and no
#: existing /proc file: an atomic rename must never be pointed at a device (root runs these tests).
BAD_OUTPUTS = ["", "x" * 301, "missing/deeper/x", "afile", "afile/x", "loop", "loop/x", "loopa", "/proc/saucepan-fuzz",
               "/proc/self/fuzz", "UNWRITABLE", "UNWRITABLE/x", "out", "project", "/proc/saucepan-fuzz/x"]


def resolve(arg, assets: Path, world: Path):
    """An argument as given: UNWRITABLE and FAKE-<kind> name the assets' folder and fake Blenders."""
    if not isinstance(arg, str):
        return arg
    if arg.startswith("UNWRITABLE"):
        return str(assets / "unwritable") + arg[len("UNWRITABLE"):]
    if arg.startswith("FAKE-"):
        return str(assets / "fakes" / f"fake-blender-{arg[5:]}")
    if arg == "WHEELS":
        return str(assets / "wheels")
    if arg == "WHEELS-EMPTY":
        return str(assets / "wheels-empty")
    return arg


def flags(**spec):
    """argv pieces: for each flag, absent or with a value drawn from its strategy (None: a switch)."""
    parts = []
    for name, strat in spec.items():
        flag = "--" + name.rstrip("_").replace("_", "-")
        if strat is None:
            parts.append(st.sampled_from([[], [flag]]))
        else:
            parts.append(st.one_of(st.just([]), strat.map(lambda v, f=flag: [f, v]),
                                   strat.map(lambda v, f=flag: [f"{f}={v}"])))
    return st.tuples(*parts).map(lambda ps: [x for p in ps for x in p])


FUZZ = dict(deadline=fz.DEADLINE_MS, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                   HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                   HealthCheck.large_base_example])


def check(entry, assets, world, argv, capfd, writes=(), extra=None):
    """Run @a argv in @a world and check it; @a writes are the paths (relative to the world) it may change on
    exit 0. @a extra(result, before) returns more problems."""
    before = fz.snapshot(world)
    r = fz.call([resolve(a, assets, world) for a in argv], world, capfd, stop_at=(ClusterReached,))
    after = fz.snapshot(world)
    found = fz.problems(r)
    never = [c for c in fz.changed(before, after) if c.startswith(NEVER_TOUCH)]
    if never:
        found.append("a user's file lost: " + ", ".join(never[:4]))
    reached = isinstance(r.rc, str) and r.rc.startswith("stopped here")  # valid up to Dask: as far as a run goes
    if r.rc != 0 and not reached:
        lost = [c for c in fz.changed(before, after) if not c.startswith(NEVER_TOUCH)]
        if lost:
            found.append(f"a failure (rc {r.rc}) changed what was there: " + ", ".join(lost[:4]))
    else:
        lost = [c for c in fz.changed(before, after, under=writes) if not c.startswith(NEVER_TOUCH)]
        if lost:
            found.append("changed files it does not write: " + ", ".join(lost[:4]))
    if extra:
        found += extra(r, before)
    fz.report(entry, r, found)
    return r


@pytest.fixture
def env(tmp_path, monkeypatch):
    """Crash logs, presets and Blender's user scripts of the commands in the test's own folders."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("BLENDER_USER_SCRIPTS", str(tmp_path / "bscripts"))
    monkeypatch.setenv("SAUCEPAN_PROGRESS", "log")
    monkeypatch.delenv("BLENDER", raising=False)  # and no case gives --blender "" (the real one on PATH)
    return tmp_path


def world_for(assets, env, *parts):
    return make_world(assets, env, parts)


# --- presets, models, blend, plot, fit, rheometer -----------------------------------------------------------------

LABELS = ["Ho", "My", "Gv", "honey", "Zz", "", "x" * 301, "a\nb", "ho", "../Gv", "Gv.json", "-Ho"]
MIXTURE_ITEMS = st.one_of(st.tuples(st.sampled_from(LABELS), fz.odd_number()).map(lambda t: f"{t[0]}={t[1]}"),
                          st.sampled_from(["Ho=1", "My=1", "Ho=1", "=1", "Ho=", "Ho", "Ho==1", "Ho=1=2", "=", "Ho=0"]))
MODELS = st.sampled_from(["nonlinear", "linear", "labels", "", "x" * 301, "Nonlinear", "log", "a\nb"])
PRESET_DIRS = st.sampled_from(["presets", "inputs/presets", "missing", "afile", "loop", "/proc/self", "", "/dev/null",
                               "x" * 301, "UNWRITABLE"])


@st.composite
def preset_folder(draw):
    """The --presets folders: the good one, one with a damaged preset file, odd paths."""
    return draw(st.lists(PRESET_DIRS, max_size=2)), draw(st.one_of(st.none(), fz.damaged_json(PRESET)))


@settings(max_examples=fz.examples(180), **FUZZ)
@example(dirs=([], None), sub="show", label=["x" * 301], json_=False)  # a 301-character label: exit 70
@given(dirs=preset_folder(), sub=st.sampled_from(["list", "show", "dirs", "remove", ""]),
       label=st.lists(st.sampled_from(LABELS), max_size=2), json_=st.booleans())
def test_presets(assets, env, capfd, dirs, sub, label, json_):
    w = world_for(assets, env)
    folders, raw = dirs
    if raw is not None:
        place(w / "inputs" / "presets" / "Gv.json", raw)
    argv = [x for d in folders for x in ("--presets", d)] + ["presets"] + ([sub] if sub else []) + label + \
        (["--json"] if json_ else [])
    check("presets", assets, w, argv, capfd)
    fz.remove(w)


@settings(max_examples=fz.examples(150), **FUZZ)
@given(cmd=st.sampled_from(["blend", "models", "blend"]), mix=st.lists(MIXTURE_ITEMS, max_size=4),
       extra=flags(model=MODELS, json=None), dirs=st.lists(PRESET_DIRS, max_size=1))
def test_blend_and_models(assets, env, capfd, cmd, mix, extra, dirs):
    w = world_for(assets, env)
    argv = [x for d in dirs for x in ("--presets", d)] + [cmd] + (mix if cmd == "blend" else []) + extra
    check(cmd, assets, w, argv, capfd)
    fz.remove(w)


@settings(max_examples=fz.examples(50), **FUZZ)
@given(mix=st.lists(MIXTURE_ITEMS, min_size=1, max_size=2),
       out=st.sampled_from(["plot.png", "plot.svg", "plot.PNG", *BAD_OUTPUTS, "out/user.txt", "bake"]),
       model=st.lists(MODELS, max_size=2))
def test_plot(assets, env, capfd, mix, out, model):
    w = world_for(assets, env)
    argv = ["plot", *mix, "--out", out] + [x for m in model for x in ("--model", m)]
    check("plot", assets, w, argv, capfd)
    fz.remove(w)


CSV_ROWS = st.lists(st.tuples(fz.odd_number(), fz.odd_number()), max_size=6).map(
    lambda rows: ("shear rate [1/s],shear stress [Pa]\n" + "".join(f"{a},{b}\n" for a, b in rows)).encode())


@settings(max_examples=fz.examples(150), **FUZZ)
@given(csv=st.one_of(st.just(CSV.encode()), fz.corrupted_bytes(CSV.encode()), CSV_ROWS),
       where=st.sampled_from(["inputs/c.csv", "inputs/c.csv", "curve.csv", *BAD_INPUTS, "bake"]),
       extra=flags(json=None, save_preset=st.sampled_from(LABELS + ["Fz", "Fz2"]), replace=None,
                   name=fz.odd_string(), density=fz.odd_number(),
                   color=st.sampled_from(["#112233", "red", "", "#GGGGGG", "#1234567", "x" * 301, "#fff"])))
def test_fit(assets, env, capfd, csv, where, extra):
    w = world_for(assets, env)
    os.environ["XDG_CONFIG_HOME"] = str(w / "xdg")
    place(w / "inputs" / "c.csv", csv)
    check("fit", assets, w, ["fit", where, *extra], capfd, writes=("xdg",))
    fz.remove(w)


@settings(max_examples=fz.examples(60), **FUZZ)
@given(mix=st.lists(MIXTURE_ITEMS, max_size=2),
       rates=st.sampled_from(["", "0", "-1", "nan", "inf", "1e308", ",", "100,", "a", "1e-308", "99999999999999999999",
                              "100,-5", "100;200", "x" * 301, "0x10", "1e20"]),
       extra=flags(model=MODELS, calibration=st.sampled_from(["measured", "paper", "", "x"]),
                   threads=fz.odd_number(), integrator=st.sampled_from(["projection", "explicit", "", "x"]),
                   json=None))
def test_rheometer_refuses_bad_arguments(assets, env, capfd, mix, rates, extra):
    """Only arguments that must be refused (every --rates here is bad): a valid rheometer run takes seconds."""
    w = world_for(assets, env)
    check("rheometer", assets, w, ["rheometer", *mix, "--rates", rates, *extra], capfd)
    fz.remove(w)


# --- scene files, meshes ------------------------------------------------------------------------------------------

SCENES = ["scene.json", "scene_mesh.json", "inputs/scene.json", "inputs/scene.json", *BAD_INPUTS, "bake/bake.json",
          "spec.json", "curve.csv", "cube.obj"]


@settings(max_examples=fz.examples(160), **FUZZ)
@given(raw=fz.damaged_json(SCENE), scenes=st.lists(st.sampled_from(SCENES), min_size=1, max_size=3),
       json_=st.booleans())
def test_scene_check(assets, env, capfd, raw, scenes, json_):
    w = world_for(assets, env)
    place(w / "inputs" / "scene.json", raw)
    check("scene check", assets, w, ["scene", "check", *scenes] + (["--json"] if json_ else []), capfd)
    fz.remove(w)


def damaged_obj():
    v, t = cube()
    good = obj_text(v, t)
    lines = good.splitlines()
    odd = ["f 1 2 100000000000000000000", "f 1 2 1e20", "f 1 2 99", "f 0 1 2", "f -99 1 2", "f 1 2",
           "v nan 0 0", "v inf 0 0", "v 1e308 1e308 1e308", "v 0 0", "v a b c", "f 1/1/1 2//2 3", "f 1 1 1",
           "f " + " ".join(["1"] * 5000), "v " + "1" * 400 + " 0 0", "o x", "mtllib ../../etc/passwd"]
    return st.one_of(
        st.tuples(st.integers(0, len(lines)), st.sampled_from(odd)).map(
            lambda t: ("\n".join(lines[:t[0]] + [t[1]] + lines[t[0]:]) + "\n").encode()),
        st.tuples(st.integers(0, len(lines) - 1), st.sampled_from(odd)).map(
            lambda t: ("\n".join(lines[:t[0]] + [t[1]] + lines[t[0] + 1:]) + "\n").encode()),
        fz.corrupted_bytes(good.encode()))


def damaged_ply():
    v, t = cube(0.0, 0.004)
    good = ply_text(v, t)
    head, body = good.split("end_header\n")
    return st.one_of(
        st.sampled_from([
            good.replace("element vertex 8", "element vertex 100000000000000000000"),
            good.replace("element face 12", "element face 4000000000"),
            good.replace("element vertex 8", "element vertex -1"),
            good.replace("3 0 2 1", "3 0 2 100000000000000000000"),
            good.replace("3 0 2 1", "3 0 2 99"),
            good.replace("3 0 2 1", "3 0 2 -5"),
            good.replace("3 0 2 1", "255 0 2 1"),
            good.replace("0.0 0.0 0.0", "nan 0.0 0.0", 1),
            good.replace("0.0 0.0 0.0", "inf 0.0 0.0", 1),
            good.replace("format ascii 1.0", "format binary_little_endian 1.0"),
            good.replace("format ascii 1.0", "format binary_big_endian 1.0"),
            good.replace("format ascii 1.0", "format ebcdic 1.0"),
            good.replace("property float x", "property quad x"),
            good.replace("property list uchar int", "property list float int"),
            head + "end_header\n", "ply\n", ""]).map(str.encode),
        st.binary(max_size=200).map(lambda b: (head.replace("format ascii 1.0", "format binary_little_endian 1.0")
                                               + "end_header\n").encode() + b),
        fz.corrupted_bytes(good.encode()))


@settings(max_examples=fz.examples(150), **FUZZ)
@example(obj=obj_text(*cube()).replace("f 1 3 2", "f 1 3 100000000000000000000").encode(), ply=None, cmd="check",
         mesh_field="cube.obj")  # OverflowError: exit 70
@example(obj=obj_text(*cube()).replace("v 0.006 0.006 0.006", "v nan 0.006 0.006").encode(), ply=None, cmd="check",
         mesh_field="cube.obj")  # named neither the file nor the value
@example(obj=obj_text(*cube()).replace("f 1 3 2", "f 1 3 99").encode(), ply=None, cmd="check",
         mesh_field="cube.obj")  # "not a closed surface" for an index out of range
@given(obj=st.one_of(st.none(), damaged_obj(), damaged_obj()), ply=st.one_of(st.none(), st.none(), damaged_ply()),
       cmd=st.sampled_from(["check", "check", "bake"]),
       mesh_field=fz.mostly(["cube.obj"], ["cube.ply", "missing.obj", "cube.stl", "", "/proc/self/cmdline", "../loop",
                                          "x" * 301 + ".obj", "../afile", "/dev/null", 3, None, ["cube.obj"]]))
def test_mesh_files(assets, env, capfd, obj, ply, cmd, mesh_field):
    """OBJ and PLY files of mesh fills and colliders (relative to the scene file): face indices of 1e20, NaN
    vertices, indices out of range, header counts that lie, truncated and random bodies."""
    w = world_for(assets, env)
    d = json.loads(json.dumps(MESH_SCENE))
    place(w / "inputs" / "cube.obj", obj if obj is not None else obj_text(*cube()).encode())
    place(w / "inputs" / "cube.ply", ply if ply is not None else ply_text(*cube(0.0, 0.004)).encode())
    d["fills"][0]["file"] = mesh_field
    place(w / "inputs" / "mesh_scene.json", json.dumps(d).encode())
    argv = ["scene", "check", "inputs/mesh_scene.json"] if cmd == "check" else \
        ["bake", "inputs/mesh_scene.json", "--out", "newbake", "--threads", "1"]

    def meaningful(r, before):  # the message of a bad mesh names the file (not only "not a closed surface")
        bad = (b"nan", b"inf ", b"1e20", b"00000000000000000000", b" 99\n", b"f -99")
        if r.rc == 2 and obj is not None and ply is None and mesh_field == "cube.obj" and any(b in obj for b in bad):
            line = r.err.strip().splitlines()[-1] if r.err.strip() else ""
            if "cube.obj" not in line:
                return [f"a bad mesh file's message does not name the file: {line[:200]}"]
        return []

    check("mesh files", assets, w, argv, capfd, writes=("newbake",), extra=meaningful)
    fz.remove(w)


def opt(flag, good=None):
    """--flag VALUE (or the switch --flag), or nothing."""
    if good is None:
        return st.sampled_from([[], [flag]])
    return st.one_of(st.just([]), st.sampled_from(good).map(lambda v: [flag, v]))


def given_flag(flag, values):
    return st.sampled_from(values).map(lambda v: [flag, v] if not flag.endswith("=") else [flag + v])


def odd_frames():
    return fz.frames_text().map(lambda v: ["--frames", v])


# --- bake ---------------------------------------------------------------------------------------------------------

#: bake.json's fields that readers use, and some of their items.
BAKE_KEYS = ["settings", "completed", "frames", "materials", "scene", "status", "files", "checkpoints", "writing",
             "format", "materials[0].label", "materials[0].color", "checkpoints[0].frame"]
WEDGE_KEYS = ["variants", "variants[0].name", "variants[0].bake", "variants[0].status", "variants[0].frames",
              "variants[0].attempts", "variants[0].front", "variants[0].scene", "variants[0].overrides", "engine",
              "comparison", "runs", "status", "frames", "identity", "name", "spec", "base", "runs[0].workers"]


def damaged_bake_folder():
    """What is done to DIR (a copy of a good bake) before a command reads it."""
    return st.one_of(
        st.just(("none", None, None)),
        st.tuples(st.just("bake.json"), st.just("bake.json"), st.just("MANIFEST")),
        st.tuples(st.just("settings"), st.sampled_from(["x", 1, None, [], {"domain": "x"}, {"surfacing": 3},
                                                         {"fps": "fast"}, {"frame_start": 1e308}]), st.none()),
        st.tuples(st.just("file"), st.sampled_from(["surface_0001.vdb", "surface_0002.vdb", "particles_0001.vdb",
                                                    "particles_0002.vdb", "checkpoints/frame_0002.ckpt"]),
                  st.sampled_from(["random", "truncate", "empty", "flip", "remove", "dir"])),
    )


def apply_damage(d: Path, damage, data) -> None:
    kind, what, how = damage
    if kind == "bake.json":
        base = json.loads((d / "bake.json").read_text())
        place(d / "bake.json", data.draw(fz.damaged_json(base, BAKE_KEYS), label="bake.json"))
    elif kind == "settings":
        m = json.loads((d / "bake.json").read_text())
        m["settings"] = what if not isinstance(what, dict) else {**m["settings"], **what}
        (d / "bake.json").write_text(json.dumps(m))
    elif kind == "file":
        p = d / what
        raw = p.read_bytes()
        if how == "random":
            p.write_bytes(data.draw(st.binary(min_size=1, max_size=300), label="bytes"))
        elif how == "truncate":
            p.write_bytes(raw[:data.draw(st.integers(0, max(len(raw) - 1, 0)), label="cut")])
        elif how == "empty":
            p.write_bytes(b"")
        elif how == "flip":
            i = data.draw(st.integers(0, len(raw) - 1), label="at")
            p.write_bytes(raw[:i] + bytes([raw[i] ^ 0xFF]) + raw[i + 1:])
        elif how == "remove":
            p.unlink()
        else:
            p.unlink()
            p.mkdir()


BAKE_SLOTS = {
    "scene": (st.sampled_from(["scene.json"]), st.sampled_from(["inputs/scene.json"] * 6 + ["scene_mesh.json",
                                                                                        *BAD_INPUTS])),
    "out": (st.sampled_from([None, "newbake", "bake", "dbake", "bake_linked", "out"]),
            st.sampled_from(["tovictim/sub", *BAD_OUTPUTS, "wedge", "renders", "."])),
    "frames": (opt("--frames", ["1:2", "1:1", "2:2"]), odd_frames()),
    "threads": (st.just(["--threads", "1"]),
                given_flag("--threads", ["0", "-1", "nan", "1e308", "1025", "99999999999999999999", "", "x"])),
    "switches": (st.lists(st.sampled_from(["--resume", "--overwrite", "--force"]), max_size=2, unique=True),
                 st.sampled_from([["--resume", "--overwrite"], ["extra"], ["--resume=yes"]])),
    "preview": (opt("--preview", ["p.png"]),
                given_flag("--preview", ["missing/p.png", "p.txt", "afile", "UNWRITABLE/p.png", "/proc/self/p.png",
                                         "bake", "", "x" * 301 + ".png"])),
    "progress": (opt("--progress-json", ["ev.jsonl"]),
                 st.sampled_from(["1", "0", "-1", "99999999999999999999", "1023", "missing/ev.jsonl", "afile/x",
                                  "", "loop", "/dev/full", "UNWRITABLE/ev.jsonl", "/proc/self/ev", "3.5", "+1",
                                  " 1"]).flatmap(lambda v: st.sampled_from([["--progress-json", v],
                                                                            [f"--progress-json={v}"]]))),
}


@settings(max_examples=fz.examples(150), **FUZZ)
@example(a={"scene": "scene.json", "out": "newbake", "frames": [], "threads": ["--threads", "1"], "switches": [],
            "preview": [], "progress": ["--progress-json", "1"]}, raw=b"", damage=("none", None, None), data=None)
@example(a={"scene": "scene.json", "out": "newbake", "frames": [], "threads": ["--threads", "1"], "switches": [],
            "preview": [], "progress": ["--progress-json", "99999999999999999999"]}, raw=b"",
         damage=("none", None, None), data=None)
@example(a={"scene": "scene.json", "out": "newbake", "frames": [], "threads": ["--threads", "1"], "switches": [],
            "preview": [], "progress": ["--progress-json=-1"]}, raw=b"", damage=("none", None, None), data=None)
@example(a={"scene": "scene.json", "out": "bake_linked", "frames": [], "threads": ["--threads", "1"],
            "switches": ["--overwrite"], "preview": [], "progress": []}, raw=b"", damage=("none", None, None),
         data=None)
@given(a=fz.slots(BAKE_SLOTS), raw=fz.damaged_json(SCENE), damage=damaged_bake_folder(), data=st.data())
def test_bake(assets, env, capfd, a, raw, damage, data):
    """Tiny bakes (10 x 10 x 10 cells, 2 frames) with odd arguments, damaged scenes, into damaged bake folders
    (--resume and --overwrite over damaged bake.json files, checkpoints and frames), folders holding a user's files
    or symlinks into another bake."""
    w = world_for(assets, env, "bakes")
    place(w / "inputs" / "scene.json", raw)
    apply_damage(w / "dbake", damage, data)
    argv = ["bake", a["scene"], *(["--out", a["out"]] if a["out"] is not None else []), *a["frames"],
            *a["threads"], *a["switches"], *a["preview"], *a["progress"]]

    def no_fd_files(r, before):  # --progress-json=-1 created a file named -1
        made = [n for n in ("-1", "99999999999999999999", "0", "1023", "+1", " 1", "3.5") if (w / n).exists()]
        return [f"--progress-json made a file named {made[0]!r}"] if made else []

    check("bake", assets, w, argv, capfd, writes=("newbake", "bake", "dbake", "bake_linked", "fz.bake", "p.png",
                                                   "ev.jsonl"), extra=no_fd_files)
    fz.remove(w)


# --- preview, measure ---------------------------------------------------------------------------------------------

BAKES = st.sampled_from(["bake", "dbake", "dbake", "dbake", "bake_linked", "wedge/" + VARIANT, *BAD_INPUTS, "wedge",
                         "renders"])


@settings(max_examples=fz.examples(60), **FUZZ)
@given(bake=BAKES, damage=damaged_bake_folder(),
       out=st.sampled_from(["p.png", "p.png", "p.jpg", *BAD_OUTPUTS, "bake/p.png", "out/user.txt"]),
       extra=flags(columns=fz.odd_number(), count=fz.odd_number()), data=st.data())
def test_preview(assets, env, capfd, bake, damage, out, extra, data):
    w = world_for(assets, env, "bakes", "wedges")
    apply_damage(w / "dbake", damage, data)
    check("preview", assets, w, ["preview", bake, "--out", out, *extra], capfd, writes=("p.png", "bake/p.png"))
    fz.remove(w)


@settings(max_examples=fz.examples(150), **FUZZ)
@example(bake="bake", damage=("none", None, None), extra=["--origin", "1e308,0,0"], data=None)  # fronts of -inf
@example(bake="dbake", damage=("settings", "x", None), extra=[], data=None)  # settings a string: exit 70
@given(bake=BAKES, damage=damaged_bake_folder(), extra=flags(direction=fz.vector_text(), origin=fz.vector_text(),
                                                              json=None), data=st.data())
def test_measure_front(assets, env, capfd, bake, damage, extra, data):
    w = world_for(assets, env, "bakes", "wedges")
    apply_damage(w / "dbake", damage, data)

    def finite(r, before):  # --origin 1e308 printed fronts of -inf
        if r.rc == 0 and ("-inf" in r.out or "Infinity" in r.out):
            return ["exit 0 with an infinite or NaN front: " + r.out.strip().splitlines()[-1][:200]]
        return []

    check("measure front", assets, w, ["measure", "front", bake, *extra], capfd, extra=finite)
    fz.remove(w)


@settings(max_examples=fz.examples(100), **FUZZ)
@example(bake="bake", damage=("none", None, None), extra=["--frames", "1:99999999999"], data=None)  # 9 GB, a hang
@given(bake=BAKES, damage=damaged_bake_folder(), extra=flags(frames=fz.frames_text(), json=None), data=st.data())
def test_measure_arrangement(assets, env, capfd, bake, damage, extra, data):
    w = world_for(assets, env, "bakes", "wedges")
    apply_damage(w / "dbake", damage, data)
    check("measure arrangement", assets, w, ["measure", "arrangement", bake, *extra], capfd)
    fz.remove(w)


# --- render, with a fake Blender ----------------------------------------------------------------------------------

def damaged_render_record():
    return fz.damaged_json({"key": "0" * 64, "version": "9.9", "denoiser": "none", "frame_seconds": [0.01]})


NO_DAMAGE = ("none", None, None)


def render_case(out, kind):
    """A render that is valid but for the fake Blender of @a kind, into @a out."""
    return {"bake": "bake", "out": out, "blender": f"FAKE-{kind}", "frames": ["--frames", "2"],
            "samples": ["--samples", "1"], "resolution": ["--resolution", "32x24"], "threads": [], "transparent": []}


RENDER_SLOTS = {
    "bake": (st.just("bake"), st.sampled_from(["dbake", "dbake", "dbake", "bake_linked", *BAD_INPUTS])),
    "out": (st.sampled_from([None, "renders", "newrender", "r.png", "out"]),
            st.sampled_from(["out/frame.png", *BAD_OUTPUTS, "bake", "renders/frame_0002.png"])),
    "blender": (st.sampled_from([f"FAKE-{k}" for k in FAKE_KINDS]),
                st.sampled_from(["missing-blender", "afile", "bake", "/proc/self/cmdline", "loop", "x" * 301])),
    "frames": (opt("--frames", ["2", "1:2", "1"]), odd_frames()),
    "samples": (st.just(["--samples", "1"]),
                given_flag("--samples", ["0", "-1", "nan", "1e308", "", "99999999999999999999", "4097"])),
    "resolution": (st.sampled_from([["--resolution", "32x24"], ["--resolution", "16x16"]]),
                   given_flag("--resolution", ["0x0", "-1x5", "1e308x2", "x", "", "32x", "99999999999999999999x2",
                                               "32X24", "65536x65536"])),
    "threads": (opt("--threads", ["1"]), given_flag("--threads", fz.ODD_NUMBERS)),
    "transparent": (opt("--transparent"), st.just(["--transparent=1"])),
}


@settings(max_examples=fz.examples(150), **FUZZ)
@example(a=render_case("out", "exit1"), damage=NO_DAMAGE, record=None, data=None)  # a user's render.json lost
@example(a=render_case("renders", "exit1"), damage=NO_DAMAGE, record=None, data=None)
@example(a=render_case("renders", "nothing"), damage=NO_DAMAGE, record=None, data=None)
@example(a=render_case(None, "nothing"), damage=NO_DAMAGE, record=None, data=None)
@example(a=render_case("r.png", "nothing"), damage=NO_DAMAGE, record=None, data=None)
@example(a=render_case("renders", "bad-json"), damage=NO_DAMAGE, record=None, data=None)
@given(a=fz.slots(RENDER_SLOTS), damage=damaged_bake_folder(), record=st.one_of(st.none(), damaged_render_record()),
       data=st.data())
def test_render(assets, env, capfd, a, damage, record, data):
    """render with a fake Blender that renders, writes nothing, garbage or other files, exits 1, dies of SIGSEGV
    or prints malformed lines; into a previous render's folder (a valid or damaged render.json), a user's folder
    holding a render.json and a blender.log, or odd paths. A failed render must leave the folder as it was."""
    w = world_for(assets, env, "bakes", "renders")
    apply_damage(w / "dbake", damage, data)
    if record is not None:
        place(w / "renders" / "render.json", record)
    blender = a["blender"]
    argv = ["render", a["bake"], *(["--out", a["out"]] if a["out"] is not None else []), "--blender", blender,
            *a["frames"], *a["samples"], *a["resolution"], *a["threads"], *a["transparent"]]

    def stale(r, before):  # a Blender that wrote nothing must not end in exit 0 (a stale contact sheet)
        if r.rc == 0 and blender != "FAKE-ok":
            return [f"exit 0 with a Blender that did not render ({blender})"]
        return []

    check("render", assets, w, argv, capfd, writes=("renders", "newrender", "r.png", "bake/render", "dbake/render",
                                                    "bake_linked/render"), extra=stale)
    fz.remove(w)


# --- wedge --------------------------------------------------------------------------------------------------------

VARY_PATHS = ["emitters[0].speed", "emitters[0].mixture.Ho", "domain.cell_size", "blending", "solver.cfl",
              "emitters[99].speed", "", "a..b", "x" * 301, "fills[0].mixture.Ho", "time.frame_end", "emitters",
              "emitters[0]", "format", "emitters[-1].speed", "emitters[0].speed[0]"]
MANY = ",".join(f"{0.1 + 0.001 * i:.3f}" for i in range(25))  # 25 values: three of them make 15,625 variants
VARY_VALUES = ["0.1", "0.1,0.2", "", "1e308", "nan", ",", "[1,2]", '{"a":1}', "x" * 301, "0.1,0.1", "linear,nonlinear",
               "[" * 2000 + "]" * 2000, "null", "true", "-1", "99999999999999999999", MANY, "0.1,,0.2", "a\nb"]


@st.composite
def vary(draw):
    return [x for _ in range(draw(st.integers(0, 3)))
            for x in ("--vary", f"{draw(st.sampled_from(VARY_PATHS))}={draw(st.sampled_from(VARY_VALUES))}")]


WEDGE_OUT = st.sampled_from(["newwedge", "newwedge", "out", "out", "wedge", "wedge_linked", "dwedge", "bake", "project",
                             *BAD_OUTPUTS, "tovictim", "victim"])


DUPLICATES = {**SPEC, "vary": None, "variants": [{"name": "a", "set": {"emitters[0].speed": 0.1}},
                                                    {"name": "a", "set": {"emitters[0].speed": 0.2}}]}
DUPLICATES = {k: v for k, v in DUPLICATES.items() if v is not None}
GOOD_VARY = [["--vary", "emitters[0].speed=0.2"], ["--vary", "emitters[0].speed=0.1"],
             ["--vary", "emitters[0].speed=0.1,0.2", "--vary", "emitters[0].mixture.My=1,2", "--zip"]]


def wedge_case(what, out, switches=()):
    """A wedge run that is valid but for @a what, @a out and @a switches."""
    return {"what": what, "vary": ["--vary", "emitters[0].speed=0.2"], "out": out, "frames": ["--frames", "1:2"],
            "scheduler": [], "workers": ["--workers", "1"], "threads": [], "max": [], "switches": list(switches)}


WEDGE_SLOTS = {
    "what": (st.sampled_from(["scene.json", "spec.json", "scene.json"]),
             st.sampled_from(["inputs/spec.json", "inputs/spec.json", "inputs/scene.json", "inputs/scene.json",
                              "inputs/dup.json", *BAD_INPUTS])),
    "vary": (st.sampled_from(GOOD_VARY), vary()),
    "out": (st.sampled_from(["newwedge", "out", "wedge", "wedge_linked", "dwedge"]),
            st.sampled_from(["bake", "project", *BAD_OUTPUTS, "tovictim", "victim", None])),
    "frames": (opt("--frames", ["1:2", "1:1"]), odd_frames()),
    "scheduler": (opt("--scheduler", ["local"]),
                  given_flag("--scheduler", ["tcp://127.0.0.1:1", "tcp://", "x", "", "tls://[::1]:9",
                                             "tcp://host:99999999999999999999", "inproc://x"])),
    "workers": (opt("--workers", ["1", "2"]), given_flag("--workers", fz.ODD_NUMBERS)),
    "threads": (opt("--threads-per-bake", ["1"]), given_flag("--threads-per-bake", fz.ODD_NUMBERS)),
    "max": (opt("--max-variants", ["1000", "20000", "100000"]), given_flag("--max-variants", fz.ODD_NUMBERS)),
    "switches": (st.lists(st.sampled_from(["--resume", "--overwrite", "--overwrite", "--no-compare", "--json",
                                           "--zip"]), max_size=3, unique=True),
                 st.sampled_from([["extra"], ["--direction", "0,0,1"], ["--origin", "nan,0,0"], ["--resume=1"]])),
}


@settings(max_examples=fz.examples(220), **FUZZ)
# --overwrite deleted another bake through a variant folder that is a symlink:
@example(a=wedge_case("scene.json", "wedge_linked", ["--overwrite"]), spec=b"", raw=b"", dwedge=b"")
@example(a=wedge_case("scene.json", "out"), spec=b"", raw=b"", dwedge=b"")  # overwrites a user's variants/ file
@example(a=wedge_case("scene.json", "/proc/saucepan-fuzz"), spec=b"", raw=b"", dwedge=b"")  # exit 70
@example(a=wedge_case("scene.json", "UNWRITABLE"), spec=b"", raw=b"", dwedge=b"")
@example(a=wedge_case("scene.json", "loop"), spec=b"", raw=b"", dwedge=b"")
@example(a=wedge_case("inputs/dup.json", "newwedge"), spec=b"", raw=b"", dwedge=b"")  # duplicate names
@example(a=wedge_case("scene.json", "project"), spec=b"", raw=b"", dwedge=b"")  # among the sources
@given(a=fz.slots(WEDGE_SLOTS),
       spec=fz.damaged_json(SPEC, ["base", "frames", "vary", "variants", "zip", "name", "vary[0].path",
                                   "vary[0].values", "variants[0].set", "variants[0].name"]),
       raw=fz.damaged_json(SCENE),
       dwedge=fz.damaged_json({"format": "saucepan.wedge-result/1", "variants": [{"name": VARIANT, "bake": VARIANT}]},
                              ["variants", "variants[0].bake", "variants[0].scene", "comparison", "identity"]))
def test_wedge_run(assets, env, capfd, no_cluster, a, spec, raw, dwedge):
    """Wedge runs (a scene with --vary, a wedge file, damaged ones of both, one with duplicate variant names) with
    odd options, into folders that hold another wedge, a damaged wedge.json, a user's variants/ and compare/ files,
    a variant folder that is a symlink to another bake, the project's sources, /proc, a loop. Dask is not started:
    where a valid run would start it, the case ends; by then a folder holding a user's files named as the wedge's,
    a source tree, or a spec naming two variants alike must have been refused."""
    w = world_for(assets, env, "bakes", "wedges")
    place(w / "inputs" / "spec.json", spec)
    place(w / "inputs" / "scene.json", raw)
    (w / "inputs" / "dup.json").write_text(json.dumps({**DUPLICATES, "base": "../scene.json"}))
    place(w / "dwedge" / "wedge.json", dwedge)
    what, out = a["what"], a["out"]
    is_scene = what in ("scene.json", "inputs/scene.json")
    argv = ["wedge", what, *(a["vary"] if is_scene else []), *(["--out", out] if out is not None else []),
            *a["frames"], *a["scheduler"], *a["workers"], *a["threads"], *a["max"], *a["switches"]]

    def refused_in_time(r, before):
        if not (isinstance(r.rc, str) and r.rc.startswith("stopped here")):
            return []
        if out == "out":
            return ["a wedge into a folder holding a user's variants/ and compare/ files went ahead"]
        if out == "project":
            return ["a wedge into a source tree (pyproject.toml, .git) went ahead"]
        if what == "inputs/dup.json":
            return ["a wedge file naming two variants alike went ahead"]
        return []

    check("wedge run", assets, w, argv, capfd, writes=("newwedge", "wedge", "dwedge", "wedge_linked"),
          extra=refused_in_time)
    fz.remove(w)


@settings(max_examples=fz.examples(190), **FUZZ)
@example(mode="status", folder="dwedge", what="variants a string", extra=[], data=None)  # exit 70 (AttributeError)
@example(mode="compare", folder="dwedge", what="variants a string", extra=[], data=None)
@example(mode="status", folder="dwedge", what="950 levels deep", extra=[], data=None)  # RecursionError
@example(mode="compare", folder="dwedge", what="950 levels deep", extra=[], data=None)
@example(mode="compare", folder="dwedge", what="user's compare", extra=[], data=None)  # overwrote the user's sheet
@given(mode=st.sampled_from(["status", "status", "compare"]),
       folder=st.sampled_from(["dwedge", "dwedge", "dwedge", "wedge", "wedge_linked", "bake", *BAD_INPUTS, "out"]),
       what=st.sampled_from(["wedge.json", "wedge.json", "variant bake.json", "user's compare"]),
       extra=flags(json=None, frames=fz.frames_text(), direction=fz.vector_text(), origin=fz.vector_text(),
                   out=st.sampled_from(["x"]), workers=st.sampled_from(["2"])),
       data=st.data())
def test_wedge_status_and_compare(assets, env, capfd, mode, folder, what, extra, data):
    """status and compare on a wedge folder whose wedge.json (or a variant's bake.json) is damaged: wrong shapes,
    wrong types at random paths, 10,000 levels deep, truncated."""
    w = world_for(assets, env, "bakes", "wedges")
    if what == "wedge.json":
        base = json.loads((assets / "wedge" / "wedge.json").read_text())
        place(w / "dwedge" / "wedge.json", data.draw(fz.damaged_json(base, WEDGE_KEYS), label="wedge.json"))
    elif what in ("variants a string", "950 levels deep"):
        r = json.loads((w / "dwedge" / "wedge.json").read_text())
        if what == "variants a string":
            r["variants"] = "x"
        else:
            r["variants"][0]["front"] = fz._DEEP + "list950"
        place(w / "dwedge" / "wedge.json", fz.json_bytes(r))
    elif what == "user's compare":  # wedge.json lists no comparison: compare/contact_sheet.png is a user's
        r = json.loads((w / "dwedge" / "wedge.json").read_text())
        r["comparison"] = None
        (w / "dwedge" / "wedge.json").write_text(json.dumps(r))
        (w / "dwedge" / "compare" / "contact_sheet.png").write_bytes(b"\x89PNG the user's sheet")
        (w / "dwedge" / "compare" / "front.png").unlink()
    else:
        base = json.loads((assets / "wedge" / VARIANT / "bake.json").read_text())
        place(w / "dwedge" / VARIANT / "bake.json", data.draw(fz.damaged_json(base), label="bake.json"))
    if mode == "status":  # options of compare are refused by name; keep most cases on the record itself
        extra = [a for a in extra if not a.startswith(("--direction", "--origin", "--frames"))] \
            if data is not None and data.draw(st.booleans(), label="plain") else extra
    writes = ("wedge/compare", "wedge_linked/compare", "wedge/wedge.json", "wedge_linked/wedge.json",
              "dwedge/wedge.json") + (("dwedge/compare",) if what != "user's compare" else ())
    check(f"wedge {mode}", assets, w, ["wedge", mode, folder, *extra], capfd, writes=writes)
    fz.remove(w)


# --- blender extension and install, main --------------------------------------------------------------------------

@settings(max_examples=fz.examples(60), **FUZZ)
@given(out=st.sampled_from(["ext.zip", "new.zip", "missing/x.zip", "afile", "afile/x.zip", "/proc/self/x.zip",
                            "/proc/saucepan.zip", "UNWRITABLE/x.zip", "UNWRITABLE", "loop", "loop/x.zip", "",
                            "x" * 301 + ".zip", ".zip", "bake", "out/user.txt", "tovictim/x.zip", "new.ZIP",
                            "new.zip/"]),
       wheels=st.sampled_from(["WHEELS", "WHEELS", "WHEELS-EMPTY", "missing", "afile", "loop", "", "/proc/self"]))
def test_blender_extension(assets, env, capfd, out, wheels):
    """Only with --wheels (a fake wheel, or odd folders): without it the extension builds wheels for minutes."""
    w = world_for(assets, env, "bakes", "ext")
    check("blender extension", assets, w, ["blender", "extension", "--out", out, "--wheels", wheels], capfd,
          writes=("ext.zip", "new.zip"))
    fz.remove(w)


@settings(max_examples=fz.examples(30), **FUZZ)
@given(blender=st.sampled_from([f"FAKE-{k}" for k in ("nothing", "exit1", "segv", "bad-json", "binary")]
                               + ["missing-blender", "afile", "bake", "/proc/self/cmdline", "loop"]))
def test_blender_install(assets, env, capfd, blender):
    w = world_for(assets, env)
    check("blender install", assets, w, ["blender", "install", "--blender", blender], capfd)
    fz.remove(w)


@settings(max_examples=fz.examples(30), **FUZZ)
@given(extra=flags(out=st.sampled_from(["afile", "afile/x", "/proc/saucepan-fuzz", "UNWRITABLE/x", "loop/x",
                                         "/proc/self/fuzz", "x" * 301]),
                   threads=st.sampled_from(["0", "-1", "nan", "1e308", "1025", "99999999999999999999", "", "x"]),
                   blender=st.sampled_from(["missing-blender", "afile"])),
       junk=st.sampled_from([["--frames", "1:2"], ["extra"], ["--no-such-flag"], []]))
def test_main_refuses_bad_arguments(assets, env, capfd, extra, junk):
    """saucepan main bakes the preview scene for minutes: only its refusals (a bad --out, --threads or a junk
    argument) are fuzzed."""
    w = world_for(assets, env)
    if not junk and not any(a.startswith(("--out", "--threads")) for a in extra):
        junk = ["--no-such-flag"]
    check("main", assets, w, ["main", *extra, *junk], capfd)
    fz.remove(w)


# --- counts that could exhaust memory: in a subprocess of 4 GB and 30 s ---------------------------------------------

BOUNDED = r"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
from saucepan import cli
sys.exit(cli.main(sys.argv[1:]))
"""


@settings(max_examples=fz.examples(12), **{**FUZZ, "deadline": 60_000})
@given(what=st.sampled_from(["emitters", "fills", "colliders"]),
       count=st.sampled_from([10_000, 100_000, 1_000_000]), cmd=st.sampled_from(["check", "bake"]))
def test_huge_counts_are_refused_within_bounds(assets, env, what, count, cmd):
    """10,000 emitters (frame 2 not done in 60 s), 1e6 emitters (scene check accepted them after 55 s), 100,000
    fills (scene check exhausted memory): refused in 30 s within 4 GB, or done."""
    w = world_for(assets, env)
    d = json.loads(json.dumps(SCENE))
    item = {"emitters": SCENE["emitters"][0], "fills": SCENE["fills"][0], "colliders": SCENE["colliders"][0]}[what]
    d[what] = [item] * count
    (w / "inputs" / "huge.json").write_text(json.dumps(d))
    argv = ["scene", "check", "inputs/huge.json"] if cmd == "check" else \
        ["bake", "inputs/huge.json", "--out", "newbake", "--threads", "1"]
    env_ = dict(os.environ)
    env_["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + sys.path)
    import time

    t0 = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-c", BOUNDED.format(limit=fz.MEMORY_LIMIT), *argv], cwd=w,
                           capture_output=True, text=True, timeout=fz.CASE_LIMIT_S, env=env_)
        r = fz.Result(argv, p.returncode, p.stdout, p.stderr, time.monotonic() - t0, w)
        if p.returncode != 0 and "MemoryError" in p.stderr:
            r.rc = f"out of memory (4 GB): {p.stderr.strip().splitlines()[-1][:200]}"
    except subprocess.TimeoutExpired as e:
        r = fz.Result(argv, f"hang: still running after {fz.CASE_LIMIT_S:.0f} s", "", str(e.stderr or "")[-500:],
                      time.monotonic() - t0, w)
    fz.report("huge counts", r, fz.problems(r))
    fz.remove(w)


# --- the totals ---------------------------------------------------------------------------------------------------

def test_zz_totals_and_memory():
    """Run last (file order): at least 2,000 examples across the entry points when every test above ran, the
    process's peak memory under 4 GB, and in a survey (SAUCEPAN_FUZZ_SURVEY=1) the failures found."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # [bytes]; Linux reports KiB
    total = sum(fz.COUNTS.values())
    print(f"\nfuzz examples per entry point: {dict(sorted(fz.COUNTS.items()))}; total {total}; peak RSS "
          f"{peak / 2 ** 20:.0f} MiB")
    if fz.SURVEY:
        fz.print_survey()
    assert peak < fz.MEMORY_LIMIT
    if len(fz.COUNTS) >= 19 and fz.examples(1000) >= 1000:  # every entry point ran, at full size (not -k)
        assert total >= 2000, fz.COUNTS
    assert not fz.FAILURES, "failures found (see the survey above)"
