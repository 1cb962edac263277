"""Issue 11, "Bad input never hurts": every case of the reporter's sweep that was a traceback, a hang, a full memory,
an accepted mistake or an unclear message, as the command line meets it. Each must exit with status 2 and print
exactly one line, ``saucepan: error: ...``, naming the file (where there is one), the field, the value and what is
allowed. Scene cases run through both ``scene check`` and ``bake``: what check accepts, bake runs, and what check
refuses, bake refuses with the same words before it writes anything."""

import copy
import json

import pytest

from tests.helpers import ROOT, run_cli

BASE = {
    "format": "saucepan.scene/1", "units": "SI", "time": {"fps": 50, "frame_start": 1, "frame_end": 2},
    "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002},
    "fills": [{"shape": "box", "min": [0.004, 0.004, 0], "max": [0.016, 0.016, 0.01], "mixture": {"Ho": 1, "My": 1}}],
}
OPEN_BOX = (  # a unit cube without its top: 4 edges with one triangle each
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 3 2\nf 1 4 3\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n")
TETRA = {"vertices": [[0.005, 0.005, 0.002], [0.012, 0.005, 0.002], [0.005, 0.012, 0.002], [0.005, 0.005, 0.009]],
         "triangles": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]}


def edit(f):
    d = copy.deepcopy(BASE)
    f(d)
    return d


def inline(label, **values):
    """A scene whose one fill is inline material @a label with @a values (rheometer space, SI)."""
    m = {"label": label, "h": 1, "eta": 1, "sigma_y": 0, "density": 1000} | values
    return edit(lambda d: d.update(materials=[m], fills=[dict(d["fills"][0], mixture={label: 1})]))


# (id, scene, the words the one line must hold). "{file}" is the scene file's path.
SCENES = [
    # item 2: a hang and a stall
    ("half_width 1e9", edit(lambda d: d.update(surfacing={"half_width": 1e9})),
     ["{file}: surfacing.half_width: must be <= 32 [voxels], got 1000000000"]),
    ("density 1e-9", inline("Air", density=1e-9),
     ["{file}: materials[0].density: must be >= 100 [kg/m^3], got 1e-09"]),
    # item 5: tracebacks
    ("10^12 cells", edit(lambda d: d["domain"].update(max=[10, 10, 10], cell_size=0.001)),
     ["{file}: domain.cell_size: 0.001 m makes 10000 x 10000 x 10000 = 1e+12 cells; at most 1.34e+08"]),
    ("10^9 cells", edit(lambda d: d["domain"].update(max=[1, 1, 1], cell_size=0.001)),
     ["{file}: domain.cell_size:", "= 1e+09 cells; at most 1.34e+08"]),
    # check passed these; the bake then died in OpenVDB ("ArithmeticError: Non-zero scale values required", a
    # RuntimeError) after writing a frame file: surface voxels under about 1e-5 m
    ("a 40 um cell: an OpenVDB RuntimeError at bake time", edit(lambda d: d.update(
        domain={"min": [0, 0, 0], "max": [0.0004] * 3, "cell_size": 0.00004},
        fills=[{"shape": "box", "min": [0.0001] * 3, "max": [0.0003] * 3, "mixture": {"Ho": 1}}])),
     ["{file}: domain.cell_size: must be >= 0.0001 [m], got 4e-05"]),
    ("surface voxels of 10 um: the same RuntimeError", edit(lambda d: d.update(
        domain={"min": [0, 0, 0], "max": [0.002] * 3, "cell_size": 0.0001},
        fills=[{"shape": "box", "min": [0.0005] * 3, "max": [0.0015] * 3, "mixture": {"Ho": 1}}],
        surfacing={"voxel_size": 1e-5, "smoothing_radius": 6e-5})),
     ["{file}: surfacing.voxel_size: must be >= 2e-05 [m], got 1e-05"]),
    ("mesh voxels 1e-7: the same RuntimeError in scene check", edit(lambda d: d.update(
        colliders=[dict(TETRA, shape="mesh", voxel_size=1e-7)])),
     ["{file}: colliders[0].voxel_size: must be >= 2e-05 [m], got 1e-07"]),
    # item 6: accepted, should not be
    ("emitter outside the domain", edit(lambda d: d.update(emitters=[
        {"center": [0.5, 0.5, 0.5], "radius": 0.002, "speed": 0.1, "mixture": {"Ho": 1}}])),
     ["{file}: emitters[0].center: must lie inside the domain, from [0.0, 0.0, 0.0] to [0.02, 0.02, 0.02] [m], got "
      "[0.5, 0.5, 0.5]"]),
    ("open collider mesh", edit(lambda d: d.update(colliders=[{"shape": "mesh", "file": "open.obj",
                                                               "scale": 0.01}])),
     ["{file}: colliders[0].file:", "open.obj is not a closed surface: 4 of its 17 edges do not join exactly two "
      "triangles"]),
    # item 7: unclear
    ("open fill mesh", edit(lambda d: d.update(fills=[{"shape": "mesh", "file": "open.obj", "scale": 0.01,
                                                       "mixture": {"Ho": 1}}])),
     ["{file}: fills[0].file:", "is not a closed surface"]),
    ("infinite cell size", edit(lambda d: d["domain"].update(cell_size="INF")),
     ["{file}: domain.cell_size: must be a finite number [m], got inf"]),
    ("unstable emitter speed", edit(lambda d: d.update(emitters=[
        {"center": [0.01, 0.01, 0.015], "radius": 0.002, "speed": 500, "mixture": {"Ho": 1}}])),
     ["{file}: emitters[0].speed: must be <= solver.max_speed = 100 [m/s]", "got 500"]),
    ("emitter speed 1e6", edit(lambda d: d.update(emitters=[
        {"center": [0.01, 0.01, 0.015], "radius": 0.002, "speed": 1e6, "mixture": {"Ho": 1}}])),
     ["{file}: emitters[0].speed: must be <= 1000 [m/s], got 1000000.0"]),
    # found on the way: numbers without an upper bound that crashed, hung or raised deep inside
    ("seed 1e30: a TypeError", edit(lambda d: d.update(solver={"seed": 10 ** 30})),
     ["{file}: solver.seed: must be a whole number from 0 to 4294967295, got 1000000000000000000000000000000"]),
    ("a million threads: a segfault", edit(lambda d: d.update(solver={"threads": 10 ** 6})),
     ["{file}: solver.threads: must be a whole number from 1 to 1024, got 1000000"]),
    ("surface voxels of cell/64: the machine's memory", edit(lambda d: d.update(surfacing={"voxel_size": 0.002 / 64})),
     ["{file}: surfacing.voxel_size: must be from cell_size / 16 = 0.000125 to cell_size = 0.002 [m], got 3.125e-05"]),
    ("surface voxel 1e200", edit(lambda d: d.update(surfacing={"voxel_size": 1e200})),
     ["{file}: surfacing.voxel_size: must be <= 1 [m], got 1e+200"]),
    ("smoothing over 16 voxels", edit(lambda d: d.update(surfacing={"voxel_size": 0.000125,
                                                                    "smoothing_radius": 0.004})),
     ["{file}: surfacing.smoothing_radius: must be at most 16 voxels (surfacing.voxel_size = 0.000125 m), so <= "
      "0.002 [m], got 0.004"]),
    ("fps 1e300", edit(lambda d: d["time"].update(fps=1e300)), ["{file}: time.fps: must be <= 1000 [1/s], got 1e+300"]),
    ("frame 10^15", edit(lambda d: d["time"].update(frame_start=10 ** 15, frame_end=10 ** 15 + 1)),
     ["{file}: time.frame_start: must be <= 1048574, got 1000000000000000"]),
    ("gravity 1e300", edit(lambda d: d["domain"].update(gravity=[0, 0, -1e300])),
     ["{file}: domain.gravity[2]: must be from -1000 to 1000 [m/s^2], got -1e+300"]),
    ("fill velocity 1e300", edit(lambda d: d["fills"][0].update(velocity=[0, 0, 1e300])),
     ["{file}: fills[0].velocity[2]: must be from -1000 to 1000 [m/s], got 1e+300"]),
    ("sphere radius 1e300", edit(lambda d: d.update(colliders=[{"shape": "sphere", "center": [0.01, 0.01, 0],
                                                                "radius": 1e300}])),
     ["{file}: colliders[0].radius: must be <= 1000 [m], got 1e+300"]),
    ("plane normal 1e-300: the core's own message", edit(lambda d: d.update(colliders=[
        {"shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1e-300]}])),
     ["{file}: colliders[0].normal: must not be zero (a length of at least 1e-09), got [0.0, 0.0, 1e-300]"]),
    ("quaternion 1e-300", edit(lambda d: d.update(colliders=[
        {"shape": "sphere", "center": [0.01, 0.01, 0], "radius": 0.003, "motion": {"times": [0],
                                                                                  "rotations": [[1e-300, 0, 0, 0]]}}])),
     ["{file}: colliders[0].motion.rotations[0]: must not be zero"]),
    ("eta 1e300", inline("X", eta=1e300), ["{file}: materials[0].eta: must be <= 1e+06 [Pa s^h], got 1e+300"]),
    ("kappa 1e300", inline("X", kappa=1e300), ["{file}: materials[0].kappa: must be <= 1e+12 [Pa], got 1e+300"]),
    ("checkpoint_every 1e30", edit(lambda d: d.update(output={"checkpoint_every": 10 ** 30})),
     ["{file}: output.checkpoint_every: must be <= 100000, got"]),
    # issue 31: internal errors, hangs and memory, unclear messages
    ("a material label holding code: crashed after frame 1 (a grid named mix_<label>)",
     inline("x'); __import__('os').system('id') #"),
     ["{file}: materials[0].label: must be a label of letters, digits and _ starting with a letter, at most 64 "
      "characters (e.g. Ho_b), got \"x'); __import__('os').system('id') #\""]),
    ("a material label of 301 characters", inline("A" * 301), ["{file}: materials[0].label: must be a label of"]),
    ("10,000 emitters: frame 2 not done in 60 s", edit(lambda d: d.update(emitters=[
        {"center": [0.01, 0.01, 0.015], "radius": 0.002, "speed": 0.1, "mixture": {"Ho": 1}}] * 10_000)),
     ["{file}: emitters: at most 256 emitters in a scene, got 10,000"]),
    ("100,000 fills: scene check filled the memory", edit(lambda d: d.update(fills=d["fills"] * 100_000)),
     ["{file}: fills: at most 1024 fills in a scene, got 100,000"]),
    ("300 colliders", edit(lambda d: d.update(colliders=[{"shape": "sphere", "center": [0.01, 0.01, 0],
                                                          "radius": 0.003}] * 300)),
     ["{file}: colliders: at most 256 colliders in a scene, got 300"]),
    ("a mesh file's index out of range: said 'not a closed surface'", edit(lambda d: d.update(colliders=[
        {"shape": "mesh", "file": "oor.obj", "scale": 0.001}])),
     ["{file}: colliders[0].file:", "oor.obj:9: face index 9 out of range: the file has 8 vertices, numbered 1 to 8"]),
    ("a mesh file's face index of 1e20: an OverflowError", edit(lambda d: d.update(colliders=[
        {"shape": "mesh", "file": "big.obj", "scale": 0.001}])),
     ["{file}: colliders[0].file:", "big.obj:9: face index 100000000000000000000 out of range: the file has 8 "
      "vertices"]),
    ("a NaN vertex in a mesh file: named neither the file nor the value", edit(lambda d: d.update(fills=[
        {"shape": "mesh", "file": "nan.obj", "scale": 0.001, "mixture": {"Ho": 1}}])),
     ["{file}: fills[0].file:", "nan.obj:7: a vertex must be 'v x y z' with 3 finite numbers, got 'v nan 1 1'"]),
]


def one_error_line(r):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("saucepan: error: "), lines[0]
    return lines[0]


def words_in(line, words, **names):
    for w in words:
        assert w.format(**names) in line, (w, line)


CUBE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
CUBE_FACES = ("f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\n"
              "f 4 1 5\nf 4 5 8\n")


@pytest.fixture()
def here(tmp_path, monkeypatch):
    (tmp_path / "open.obj").write_text(OPEN_BOX)
    (tmp_path / "oor.obj").write_text(CUBE + CUBE_FACES.replace("f 1 3 2", "f 9 3 2"))
    (tmp_path / "big.obj").write_text(CUBE + CUBE_FACES.replace("f 1 3 2", "f 100000000000000000000 3 2"))
    (tmp_path / "nan.obj").write_text(CUBE.replace("v 1 1 1", "v nan 1 1") + CUBE_FACES)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # a crash log, if any, stays here
    return tmp_path


@pytest.mark.parametrize("case", SCENES, ids=[c[0] for c in SCENES])
@pytest.mark.parametrize("command", ["scene check", "bake"])
def test_a_bad_scene_is_one_line_from_check_and_bake(here, case, command):
    _, d, words = case
    p = here / "scene.json"
    p.write_text(json.dumps(d).replace('"INF"', "1e400"))  # 1e400 parses as inf
    out = here / "out"
    args = ["scene", "check", p] if command == "scene check" else ["bake", p, "--out", out]
    words_in(one_error_line(run_cli(*args, env={"XDG_CACHE_HOME": str(here / "cache")})), words, file=p)
    assert not out.exists()  # refused before anything is written
    assert not (here / "cache").exists()  # no crash log: not a bug of ours


def test_the_base_scene_is_valid(here):
    p = here / "scene.json"
    p.write_text(json.dumps(BASE))
    assert run_cli("scene", "check", p).returncode == 0


# (id, arguments, the words the one line must hold); the files they name are made by `files`
COMMANDS = [
    # item 1: memory
    ("bake --frames 1:99999999999", ["bake", "ok.json", "--out", "out", "--frames", "1:99999999999"],
     ["--frames: a bake spans at most 100000 frames from the scene's first frame (1)", "got 99999999999"]),
    ("bake --threads 1000000", ["bake", "ok.json", "--out", "out", "--threads", "1000000"],
     ["--threads: must be a whole number from 1 to 1024, got 1000000"]),
    # item 3: deleted user files (the folder: refused, nothing touched; test_bake checks the files)
    ("bake --overwrite into a folder of user files", ["bake", "ok.json", "--out", "users", "--overwrite"],
     ["--out users: holds 2 file(s) named like a bake's", "checkpoints/frame_0007.ckpt", "surface_9999.vdb",
      "no bake.json lists"]),
    # item 4: a user preset labelled like a built-in
    ("fit --save-preset Ho", ["--presets", "mine", "fit", "curve.csv", "--save-preset", "Ho"],
     ["--save-preset Ho: 'Ho' is the built-in preset 'Ho' (honey,", "pass --replace"]),
    ("fit --save-preset honey", ["--presets", "mine", "fit", "curve.csv", "--save-preset", "honey"],
     ["--save-preset honey: 'honey' is the built-in preset 'Ho'"]),
    # item 5: tracebacks
    ("fit a binary file", ["fit", "binary.csv"], ["binary.csv: not a flow-curve table: it holds binary data"]),
    ("presets: a binary preset file", ["--presets", "binpresets", "presets", "list"],
     ["binpresets/bin.json: not a preset file: not UTF-8 text"]),
    ("blend with a binary preset file", ["--presets", "binpresets", "blend", "Ho=1"],
     ["binpresets/bin.json: not a preset file: not UTF-8 text"]),
    ("scene check 10,000 levels deep", ["scene", "check", "deep.json"],
     ["deep.json: not a scene file: its JSON is nested too deeply"]),
    ("bake 10,000 levels deep", ["bake", "deep.json", "--out", "out"],
     ["deep.json: not a scene file: its JSON is nested too deeply"]),
    # item 6: accepted, should not be
    ("blend Ho=1 honey=1", ["blend", "Ho=1", "honey=1"], ["blend: Ho and honey are the same preset 'Ho' (honey)"]),
    ("blend 9 constituents", ["blend"] + [f"{m}=1" for m in ("Ho", "My", "To", "Oy", "Ms", "Bb", "Wo", "Ke", "Ho_b")],
     ["blend: at most 8 constituents (as in a scene), got 9"]),
    ("models: general:q=-5,p=1e300", ["blend", "Ho=1", "My=1", "--model", "general:q=-5,p=1e300,f=0.116-3.2h+2.7h^2"],
     ["--model general:q=-5,p=1e300,f=0.116-3.2h+2.7h^2: gives sigma_y = inf for this mixture"]),
    ("models: an unknown model", ["blend", "Ho=1", "--model", "magic"], ["--model magic: unknown model; allowed:"]),
    ("fit a constant stress", ["fit", "constant.csv"],
     ["constant.csv: the stress hardly grows with the shear rate (5 to 5 Pa over 1 to 8 1/s)"]),
    ("blender extension --out a missing folder", ["blender", "extension", "--out", "no/such/x.zip"],
     ["--out no/such/x.zip: the folder no/such does not exist"]),
    ("preview --out a folder", ["preview", "baked", "--out", "sheets"],
     ["--out sheets: is a folder; give a file path ending in .png"]),
    # item 7: unclear
    ("bake --preview a missing folder", ["bake", "ok.json", "--out", "out", "--preview", "no/such/x.png"],
     ["--preview no/such/x.png: the folder no/such does not exist"]),
    ("bake --preview not a png", ["bake", "ok.json", "--out", "out", "--preview", "x.jpg"],
     ["--preview x.jpg: must be a .png file"]),
    ("bake names the scene file", ["bake", "bad.json", "--out", "out"],
     ["bad.json: surfacing.half_width: must be <= 32 [voxels]"]),
    # issue 31: internal errors (exit 70) and accepted nonsense
    ("bake --progress-json=-1: created a file named -1", ["bake", "ok.json", "--out", "out", "--progress-json=-1"],
     ["--progress-json -1: a file descriptor is a whole number >= 0 (give ./-1 for a file of that name)"]),
    ("bake --progress-json of 20 digits: an OverflowError",
     ["bake", "ok.json", "--out", "out", "--progress-json", "12345678901234567890"],
     ["--progress-json 12345678901234567890: not an open file descriptor of this process"]),
    ("bake --progress-json a descriptor not open", ["bake", "ok.json", "--out", "out", "--progress-json", "97"],
     ["--progress-json 97: not an open file descriptor of this process (Bad file descriptor)"]),
    ("scene check 100 levels deep", ["scene", "check", "deep100.json"],
     ["deep100.json: not a scene file: its JSON is nested too deeply (100 levels of lists and objects; at most 64)"]),
    ("bake 100 levels deep", ["bake", "deep100.json", "--out", "out"],
     ["deep100.json: not a scene file: its JSON is nested too deeply (100 levels"]),
    ("presets: a preset file 100 levels deep", ["--presets", "deeppresets", "presets", "list"],
     ["deeppresets/deep.json: not a preset file: its JSON is nested too deeply (100 levels"]),
    ("measure front: bake.json 900 levels deep", ["measure", "front", "deepbake"],
     ["deepbake/bake.json: not a readable bake manifest (its JSON is nested too deeply: 900 levels of lists and "
      "objects, at most 64)"]),
    ("bake into a folder whose bake.json is 900 levels deep", ["bake", "ok.json", "--out", "deepbake", "--overwrite"],
     ["deepbake/bake.json: not a readable bake manifest (its JSON is nested too deeply: 900 levels"]),
    ("measure front: a bake.json whose settings is a string (a TypeError)",
     ["measure", "front", "settingsbake", "--direction", "1,0,0", "--origin", "0,0,0"],
     ["settingsbake/bake.json: settings: must be an object, got 'x'"]),
    ("measure arrangement: a bake.json whose completed holds text",
     ["measure", "arrangement", "completedbake"],
     ["completedbake/bake.json: completed: must be a list of whole numbers, got ['1']"]),
    ("fit --save-preset of 301 characters: a file name too long",
     ["--presets", "mine", "fit", "curve.csv", "--save-preset", "A" * 301],
     ["label: must be a label of letters, digits and _ starting with a letter, at most 64 characters"]),
    ("presets: a user preset labelled with 301 characters", ["--presets", "longpresets", "presets", "list"],
     ["longpresets/long.json: label: must be a label of letters, digits and _ starting with a letter, at most 64"]),
]


@pytest.fixture()
def files(here):
    (here / "ok.json").write_text(json.dumps(BASE))
    (here / "bad.json").write_text(json.dumps(edit(lambda d: d.update(surfacing={"half_width": 1e9}))))
    (here / "deep.json").write_text('{"a":' * 10000 + "1" + "}" * 10000)
    (here / "binary.csv").write_bytes(bytes(range(256)) * 8)
    (here / "constant.csv").write_text("shear rate [1/s],shear stress [Pa]\n1,5\n2,5\n4,5\n8,5\n")
    (here / "curve.csv").write_text("shear rate [1/s],shear stress [Pa]\n1,3\n2,4\n4,6\n8,9\n16,14\n")
    (here / "binpresets").mkdir()
    (here / "binpresets" / "bin.json").write_bytes(bytes(range(256)) * 4)
    (here / "sheets").mkdir()
    (here / "baked").mkdir()
    (here / "deep100.json").write_text('{"format": "saucepan.scene/1", "x": ' + "[" * 99 + "]" * 99 + "}")
    (here / "deeppresets").mkdir()
    (here / "deeppresets" / "deep.json").write_text('{"schema": ' + "[" * 99 + "]" * 99 + "}")
    for name, m in (("deepbake", '{"format": "saucepan.bake/1", "frames": ' + "[" * 899 + "]" * 899 + "}"),
                    ("settingsbake", json.dumps({"format": "saucepan.bake/1", "settings": "x", "completed": [1]})),
                    ("completedbake", json.dumps({"format": "saucepan.bake/1", "completed": ["1"]}))):
        (here / name).mkdir()
        (here / name / "bake.json").write_text(m)
    (here / "longpresets").mkdir()
    long = json.loads((ROOT / "presets" / "sauces" / "Ho.json").read_text())
    (here / "longpresets" / "long.json").write_text(json.dumps(long | {"label": "A" * 301, "aliases": []}))
    for name in ("checkpoints/mine.txt", "checkpoints/frame_0007.ckpt", "surface_9999.vdb", "notes.txt"):
        (here / "users" / name).parent.mkdir(parents=True, exist_ok=True)
        (here / "users" / name).write_text(f"the user's own {name}")
    return here


@pytest.mark.parametrize("case", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_bad_command_line_input_is_one_line(files, case):
    _, args, words = case
    r = run_cli(*args, cwd=files, env={"XDG_CACHE_HOME": str(files / "cache"),
                                       "XDG_CONFIG_HOME": str(files / "config")})
    words_in(one_error_line(r), words)
    assert not (files / "out").exists() and not (files / "mine").exists() and not (files / "x.zip").exists()
    assert not (files / "-1").exists()
    assert not (files / "cache").exists()
    users = sorted(str(q.relative_to(files / "users")) for q in (files / "users").rglob("*") if q.is_file())
    assert users == ["checkpoints/frame_0007.ckpt", "checkpoints/mine.txt", "notes.txt", "surface_9999.vdb"]


def test_progress_json_on_stdout_leaves_stdout_to_the_summary(files):
    """--progress-json 1 closed the process's stdout at the end of the bake, and printing the summary then failed
    (EBADF, exit 70): stdout carries the events and then the summary."""
    r = run_cli("bake", "ok.json", "--out", "out", "--progress-json", "1", cwd=files,
                env={"XDG_CACHE_HOME": str(files / "cache")})
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    events = [json.loads(line)["event"] for line in lines if line.startswith("{")]
    assert events[0] == "start" and events[-1] == "finished" and events.count("frame") == 2
    assert any(line.startswith("baked 2 frame(s) into out") for line in lines), r.stdout
