"""The Blender add-on in real Blenders, headless: Debian's blender 3.4 (installed by 'saucepan blender install') and
Blender 4.5 LTS as the PyPI bpy module (.venv-bpy, set up by ./run test). The script tests/addon/blender/addon_scene.py
builds a domain, a sauce volume with a 50:50 honey-mayo mixture and a collider, bakes 3 frames, imports the cache,
renders frame 3 with Cycles and cancels a second bake mid-way."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from saucepan import _core
from saucepan.bake import read_manifest

from tests.helpers import ROOT, run_cli

SCRIPT = ROOT / "tests" / "addon" / "blender" / "addon_scene.py"
BPY_PYTHON = ROOT / ".venv-bpy" / "bin" / "python"
BLENDER = shutil.which("blender") or "/usr/bin/blender"


def blender_env(tmp):
    e = dict(os.environ)
    e.update(BLENDER_USER_SCRIPTS=str(tmp / "scripts"), BLENDER_USER_CONFIG=str(tmp / "config"))
    return e


def run(args, env, timeout=600):
    r = subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, timeout=timeout)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    return r


def blend_json():
    r = run_cli("blend", "Ho=0.5", "My=0.5", "--json")
    assert r.returncode == 0
    return json.loads(r.stdout)


def check_panel_words(check, want):
    """The mixture editor speaks in the artist's words, and every line fits (the recording-layout test)."""
    panels = check["panels"]
    labels = [x[1] for x in panels["Sauce"] if x[0] == "label"]
    # the list names the presets ("honey", not Table 1's "Ho"), with their shares of the mass
    assert labels[:5] == ["Mixture (by mass)", "honey", "50 %", "mayonnaise", "50 %"], labels[:5]
    # the active constituent (the first, honey): its name, and its label and temperature as a hint
    assert labels[5:7] == ["honey", "Ho · 19.3 °C · cone"], labels[5:7]
    # the read-out: labelled rows with units, the values saucepan blend prints, and the effective viscosity at
    # 10 /s of the rheometer's flow curve, sigma_Y / rate + eta rate^(h - 1) [Pa s]
    rows = labels[labels.index("Blend: nonlinear (paper)") + 1:]
    mu10 = want["sigma_y"] / 10 + want["eta"] * 10 ** (want["h"] - 1)
    assert rows[:12] == ["h [-]", f"{want['h']:.4g}", "η [Pa·s^h]", f"{want['eta']:.4g}", "σY [Pa]",
                         f"{want['sigma_y']:.4g}", "ρ [kg/m³]", f"{want['density']:.4g}",
                         "γ [N/m]", f"{want['surface_tension']:.4g}",
                         "Viscosity at 10/s [Pa·s]", f"{mu10:.4g}"], rows[:12]
    assert 3 < mu10 < 15.5  # thinner than honey (17.3 Pa s) or mayonnaise (15.5 Pa s) at 10 /s: it flows more easily
    # the flow-curve plot, and its legend: the constituents in their colours beside the mixture
    assert rows[12] == "Flow curves, 1-200 /s, log-log" and rows[13:16] == ["honey", "mayonnaise", "the mixture"]
    assert "Baked" not in " ".join(labels)
    # an unknown preset: the read-out says so, wrapped to the panel's width
    bad = " ".join(x[1] for x in panels["bad preset"] if x[0] == "label")
    assert "preset 'NoSuchSauce': no such label or name" in bad and "see Add Constituent's list" in bad
    # every line of every state fits a default-width Properties editor: 303 px region, 272 px panel layout, a
    # label of n characters 7 n + 8 px (tests/addon/blender/addon_scene.py, the width rule)
    too_long = [(state, *ln) for state, ls in check["widths"].items() for ln in ls if ln[3] > ln[2]]
    assert not too_long, too_long
    assert len(check["widths"]["every preset"]) > 21 * 15  # each preset's name, hint and read-out were measured
    texts = {ln[1] for ln in check["widths"]["every preset"]}
    assert {"sweetened condensed milk", "Worcestershire sauce", "Cm · 19.0 °C · parallel"} <= texts
    # the picker: grouped (sweet, savoury, condiments), each preset with its colour, and a search of them all
    menu = check["menu"]
    heads = [i for i, x in enumerate(menu) if x[0] == "label" and x[1] in ("Sweet", "Savoury", "Condiments")]
    assert [menu[i][1] for i in heads] == ["Sweet", "Savoury", "Condiments"]
    picks = [(x[2], x[4].get("preset"), x[3]) for x in menu if x[0] == "operator" and x[4].get("preset")]
    group_of = {}
    for i, x in enumerate(menu):
        if x[0] == "operator" and x[4].get("preset"):
            group_of[x[2]] = menu[max(h for h in heads if h < i)][1] if any(h < i for h in heads) else None
    assert group_of["honey"] == "Sweet" and group_of["oyster sauce"] == "Savoury"
    assert group_of["mayonnaise"] == "Condiments" and group_of["ketchup"] == "Condiments"
    assert len([p for p in picks if p[1] != "__custom__"]) == 21
    assert any(x[0] == "operator" and x[4].get("search") for x in menu)  # "Search Presets…"
    items = {i[0]: i for i in check["search_items"]}
    assert items["Ho"][1] == "Sweet: honey" and items["My"][1] == "Condiments: mayonnaise"
    assert items["Ho"][2].startswith("Ho · 19.3 °C · cone")
    # (the colour swatches are icons, which headless Blender does not make: docs/tools/addon_screenshots.sh shows
    # them in a window)


def check_preview_and_look(out):
    """Item 4: the latest frame's particles in the viewport while baking, replaced by the import; item 5: the
    surface's look (transmission, roughness, subsurface) blended by mixture."""
    check = json.loads((out / "check.json").read_text())
    cache = out / "cache"
    pts = _core.read_points(str(cache / "particles_0003.vdb"))
    n = len(pts.positions)
    assert n == read_manifest(cache)["frames"]["3"]["particles"] > 100
    pv = check["preview"]
    assert pv["particles"] == pv["prop"] == n and pv["vertices"] == 6 * n and pv["faces"] == 8 * n
    assert pv["hide_render"] and pv["after_import"] is False  # the import replaced it
    # the first octahedron is centred on the first particle [m], and the colours are the particles' mixtures
    assert np.allclose(pv["first_centre"], pts.positions[0], atol=1e-6)
    colors = {m["label"]: m["color"] for m in read_manifest(cache)["materials"]}
    lin = np.array([[(c / 12.92) if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
                     for c in (int(colors[k][i:i + 2], 16) / 255 for i in (1, 3, 5))] for k in pts.labels])
    mix = pts.mixture
    want = ((mix @ lin) / mix.sum(1, keepdims=True)).mean(0)
    assert np.allclose(pv["mean_color"], want, atol=2e-3), (pv["mean_color"], want)
    # the look: honey is clear (transmission 1, roughness 0.05), mayonnaise creamy (opaque, roughness 0.3, no
    # subsurface), and mayo clouds honey: the 50:50 fill is opaque, only the nozzle's pure honey lets light through
    # (measured: mean transmission 0.033 over the surface points, roughness 0.171)
    assert check["look_is_colour"] is False  # a vector: Solid > Attribute shading shows sauce_color, not it
    t, r, s = check["look_frame3"]
    assert 0 < t < 0.3 and s == pytest.approx(0.0, abs=1e-6), (t, r, s)
    assert 0.12 < r < 0.3, (t, r, s)  # about the 50:50 mixture's 0.175, a little less where pure honey is


def check_results(out, env_cli=None):
    build = json.loads((out / "build.json").read_text())
    check = json.loads((out / "check.json").read_text())
    # the UI's blended read-out is saucepan blend's
    want = blend_json()
    for k in ("h", "eta", "sigma_y", "density", "surface_tension"):
        assert build["readout"][k] == pytest.approx(want[k], rel=1e-12), k
    assert build["readout"]["model"] == "nonlinear"
    assert "no sauce: give a mesh the type Sauce or Emitter" in build["no_sauce_error"]
    # the core's own errors reach the UI as reports, in the panel's words
    assert "preset 'NoSuchSauce': no such label" in build["bad_preset_error"]
    assert "see Add Constituent's list" in build["bad_preset_error"] and "saucepan presets" not in \
        build["bad_preset_error"]
    assert build["plot_white_px"] > 100 and build["plot_follows_sliders"]  # the blend's curve, redrawn on change
    # the panel: each type shows its settings; with a bake in the cache they are locked, and the read-out is there
    panels = check["panels"]
    dom = {x[1]: x[2] for x in panels["Domain"] if x[0] == "prop"}
    assert {"type", "cell_size", "blending", "moduli_scale", "integrator", "cache_dir", "smoothing_radius"} <= set(dom)
    assert dom["integrator"] is False  # locked with the other solver settings
    # the Domain's integrator and moduli scale reach the scene file (the defaults, the projection with the paper's
    # moduli, here)
    solver = json.loads((out / "cache" / "scene.json").read_text())["solver"]
    assert solver["integrator"] == "projection" and solver["moduli_scale"] == 1.0, solver
    assert solver["surface_tension"] == "off" and dom["surface_tension"] is False  # off by default, and locked
    assert dom["cell_size"] is False and dom["blending"] is False  # locked while a bake exists
    assert any(x[0] == "operator" and x[1] == "saucepan.bake" for x in panels["Domain"])
    check_panel_words(check, want)
    assert ["list", "constituents"] in [list(x) for x in panels["Sauce"]]
    assert not any(x[2] for x in panels["Sauce"] if x[0] == "prop")  # the mixture is locked too
    assert {"speed", "emit_start", "emit_end"} <= {x[1] for x in panels["Nozzle"] if x[0] == "prop"}
    plate = {x[1] for x in panels["Plate"] if x[0] == "prop"}
    assert {"boundary", "friction", "wetting", "use_contact_angle", "contact_angle"} <= plate
    # the cache, the Volume sequence and the surface mesh
    assert check["files"] == [f"{k}_{f:04d}.vdb" for k in ("particles", "surface") for f in (1, 2, 3)]
    assert check["volume_is_sequence"] and check["volume_frame_duration"] == 3
    assert check["modifier"] == "VOLUME_TO_MESH" and check["threshold"] == 0.0 and check["smooth_shade"]
    assert check["verts_frame3"] > 100
    # the colour follows the mixture: the mean of honey's and mayo's display colours (linear RGB), not grey
    lin = lambda h: [(int(h[i:i + 2], 16) / 255 / 12.92) if int(h[i:i + 2], 16) / 255 <= 0.04045 else
                     ((int(h[i:i + 2], 16) / 255 + 0.055) / 1.055) ** 2.4 for i in (1, 3, 5)]
    cache = out / "cache"
    colors = {m["label"]: m["color"] for m in read_manifest(cache)["materials"]}
    expect = (np.array(lin(colors["Ho"])) + np.array(lin(colors["My"]))) / 2
    assert np.allclose(check["color_frame3"], expect, atol=0.03), (check["color_frame3"], expect)
    # ... taken from the surface file's smoothed mix grids at the band voxels within a voxel of the zero crossing,
    # not from the particles (whose nearest one would paint blotches where the mixture varies)
    band = _core.read_level_set(str(cache / "surface_0003.vdb"))
    near = np.abs(band.values) <= band.voxel_size
    weight = sum(_core.read_level_set(str(cache / "surface_0003.vdb"), f"mix_{k}").values for k in ("Ho", "My"))
    assert check["colour_points_frame3"] == int((near & (weight > 1e-3)).sum()) > 0.9 * int(near.sum())
    assert check["colour_points_frame3"] != len(_core.read_points(str(cache / "particles_0003.vdb")).positions)
    # the render: the sauce in the middle, not the background
    import matplotlib.image as mpimg

    img = mpimg.imread(check["render"])[..., :3]
    h, w = img.shape[:2]
    centre, corner = img[h // 2 - 3:h // 2 + 3, w // 2 - 3:w // 2 + 3].mean((0, 1)), img[:6, :6].mean((0, 1))
    assert np.abs(centre - corner).max() > 0.1, (centre, corner)
    assert centre[0] > centre[2] + 0.05  # warm: honey and mayo, not the grey world
    # cancelling mid-bake: status 130, the finished frames valid, and the bake says so
    assert check["cancel_rc"] == 130 and check["cancel_status"] == "cancelled"
    assert len(check["cancel_completed"]) >= 3 and check["cancel_frames_valid"]
    # the job followed the bake's JSON events, and says what to do in the panel's words, not the command line's
    assert "Resume continues" in check["cancel_error"] and "--" not in check["cancel_error"]
    events = check["cancel_events"]
    assert events[0] == "start" and events[-1] == "error" and events.count("frame") == check["cancel_done"] >= 3
    assert check["cancel_total"] == 200
    rebake = check["rebake_error"]
    assert "already holds frames 1-3" in rebake and "press Resume to continue it, or Free Bake" in rebake
    assert "--" not in rebake
    # what the add-on exported: the emitter (a disk of radius 3 mm pointing down) and the animated collider
    sc = json.loads((cache / "scene.json").read_text())
    assert sc["format"] == "saucepan.scene/1" and sc["time"] == {"fps": 50.0, "frame_start": 1, "frame_end": 3}
    (e,) = sc["emitters"]
    assert e["radius"] == pytest.approx(0.003, rel=1e-3) and e["direction"] == pytest.approx([0, 0, -1])
    assert e["mixture"] == {"Ho": 1.0} and e["speed"] == pytest.approx(0.2) and e["stop"] == pytest.approx(0.04)
    (f,) = sc["fills"]
    assert f["mixture"] == {"Ho": 0.5, "My": 0.5} and (cache / f["file"]).is_file()
    from saucepan.meshio import read_obj

    v, t = read_obj(cache / f["file"])  # the sauce cube in world space [m]: 2 cm wide, centred at z = 1.8 cm
    assert len(t) == 12 and np.allclose(v.min(0), [-0.01, -0.01, 0.008]) and np.allclose(v.max(0), [0.01, 0.01, 0.028])
    (c,) = sc["colliders"]
    v, t = read_obj(cache / c["file"])  # the plate in its local frame, its scale applied
    assert np.allclose(v.min(0), [-0.015, -0.015, -0.002]) and np.allclose(v.max(0), [0.015, 0.015, 0.002])
    assert c["motion"]["frames"] == [1, 2, 3] and c["boundary"] == "sticky" and c["wetting"] == "neutral"
    assert c["contact_angle"] == pytest.approx(70.0)  # [degree], the Plate's Contact Angle
    xs = [p[0] for p in c["motion"]["positions"]]
    assert xs[0] == pytest.approx(0.0, abs=1e-9) and xs[2] == pytest.approx(0.002) and 0 < xs[1] < 0.002
    m = read_manifest(cache)
    assert m["frames"]["3"]["particles"] > m["frames"]["1"]["particles"]  # the nozzle poured
    # the scene file the add-on wrote re-bakes with saucepan bake, to the same frames
    r = run_cli("bake", cache / "scene.json", "--out", out / "rebake")
    assert r.returncode == 0, r.stderr
    a, b = read_manifest(cache), read_manifest(out / "rebake")
    assert {k: v["state_sha256"] for k, v in a["frames"].items()} == \
        {k: v["state_sha256"] for k, v in b["frames"].items()}


@pytest.mark.slow
def test_debian_blender_34_bakes_imports_renders_and_cancels(tmp_path):
    env = blender_env(tmp_path)
    r = run([sys.executable, "-m", "saucepan", "blender", "install", "--blender", BLENDER], env)
    assert "enabled" in r.stdout
    assert (tmp_path / "scripts" / "addons" / "saucepan_blender" / "saucepan_paths.json").is_file()
    out = tmp_path / "work"
    out.mkdir()
    run([BLENDER, "-b", "--python-exit-code", "1", "--python", SCRIPT, "--", "build", out], env)
    # the headless command of the README: what the UI's Bake button does
    r = run([BLENDER, "-b", out / "scene.blend", "--python-exit-code", "1", "--python-expr",
             "import bpy; bpy.ops.saucepan.bake()"], env)
    assert "Saucepan: baked into" in r.stdout
    run([BLENDER, "-b", out / "scene.blend", "--python-exit-code", "1", "--python", SCRIPT, "--", "check", out], env)
    assert json.loads((out / "build.json").read_text())["blender"].startswith("3.4")
    check_results(out)
    check_preview_and_look(out)


@pytest.fixture(scope="module")
def extension(tmp_path_factory):
    """The extension zip an artist downloads, built as ./run builds it into dist/."""
    from saucepan.blender import extension_name

    out = tmp_path_factory.mktemp("dist") / extension_name()
    r = run_cli("blender", "extension", "--out", out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow
def test_extension_installs_bakes_imports_renders_and_cancels_in_blender_45_with_no_saucepan(tmp_path, extension):
    """Blender 4.5 (the bpy module in .venv-bpy, which has no saucepan and no build tools): the zip installs with
    Blender's own installer, and the whole add-on scene runs from what it carries, bakes included (a subprocess of
    Blender's Python, with the wheels Blender installed)."""
    assert BPY_PYTHON.is_file(), "./run test sets up .venv-bpy with the bpy module"
    env = dict(blender_env(tmp_path), BLENDER_USER_RESOURCES=str(tmp_path / "resources"))
    env.pop("SAUCEPAN_PYTHON", None)
    r = subprocess.run([str(BPY_PYTHON), "-c", "import saucepan"], capture_output=True, text=True, env=env)
    assert r.returncode != 0 and "No module named 'saucepan'" in r.stderr  # nothing of ours before the zip
    code = f"""
import bpy, sys
assert bpy.ops.extensions.package_install_files(filepath={str(extension)!r}, repo="user_default",
                                               enable_on_install=True) == {{"FINISHED"}}
import saucepan, saucepan._core, matplotlib
print("SAUCEPAN=" + saucepan.__file__)
print("CORE=" + saucepan._core.__file__)
"""
    r = run([BPY_PYTHON, "-c", code], env)
    where = {k: v for k, v in (ln.split("=", 1) for ln in r.stdout.splitlines() if ln.startswith(("SAUCEPAN=", "CORE=")))}
    ext_site = tmp_path / "resources" / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"
    assert Path(where["SAUCEPAN"]).is_relative_to(ext_site) and Path(where["CORE"]).is_relative_to(ext_site)
    # _core finds OpenVDB and the rest in the wheel's own saucepan.libs, not on the machine
    libs = subprocess.run(["ldd", where["CORE"]], capture_output=True, text=True).stdout
    assert "libopenvdb" in libs and all("saucepan.libs" in ln for ln in libs.splitlines() if "openvdb" in ln
                                        or "libtbb" in ln or "blosc" in ln or "boost" in ln)
    out = tmp_path / "work"
    out.mkdir()
    run([BPY_PYTHON, SCRIPT, "--", "all", out], dict(env, SAUCEPAN_ADDON="bl_ext.user_default.saucepan_blender"))
    assert json.loads((out / "build.json").read_text())["blender"].startswith("4.5")
    check_results(out)
    check_preview_and_look(out)
    # the Bake operator itself showed each written frame as it finished, the last one last, and the import at the
    # end replaced the preview
    bake = json.loads((out / "bake.json").read_text())
    shows = [s for s in bake["previews"] if s["particles"] is not None]
    assert [s["frame"] for s in shows][-1] == 3 and len(shows) >= 2
    assert [s["frame"] for s in shows] == sorted({s["frame"] for s in shows})
    counts = {k: v["particles"] for k, v in read_manifest(out / "cache")["frames"].items()}
    for s in shows:
        assert s["particles"] == s["prop"] == counts[str(s["frame"])] and s["vertices"] == 6 * s["particles"]
        assert "Domain sauce preview" in s["objects"]
    assert "Domain sauce preview" not in bake["objects_after"] and "Domain sauce" in bake["objects_after"]


def test_extension_carries_its_wheels_and_declares_them(extension, tmp_path):
    with zipfile.ZipFile(extension) as z:
        names = set(z.namelist())
        manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert {"__init__.py", "blender_manifest.toml", "ops.py", "ui.py", "export.py", "importer.py", "job.py"} <= names
    assert "saucepan_paths.json" not in names  # nothing points at the machine it was built on
    assert manifest["id"] == "saucepan_blender" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0" and manifest["schema_version"] == "1.0.0"
    assert manifest["platforms"] == ["linux-x64"]
    wheels = {w.removeprefix("./") for w in manifest["wheels"]}
    assert wheels == {n for n in names if n.startswith("wheels/")}  # every wheel declared is there, and no other
    dists = {Path(w).name.split("-")[0].lower() for w in wheels}
    assert {"saucepan", "matplotlib", "contourpy", "kiwisolver", "pillow", "fonttools"} <= dists
    assert "numpy" not in dists  # Blender's own numpy is used
    (ours,) = [w for w in wheels if Path(w).name.startswith("saucepan-")]
    assert "cp311-cp311-manylinux_" in ours  # Blender 4.2-4.5's CPython, repaired by auditwheel
    with zipfile.ZipFile(extension) as z:
        z.extract(ours, tmp_path)
    with zipfile.ZipFile(tmp_path / ours) as w:
        inner = w.namelist()
    assert any(n.startswith("saucepan.libs/libopenvdb") for n in inner)
    assert any(n.startswith("saucepan/_core.") for n in inner) and "saucepan/data/addon/ops.py" in inner
    r = run_cli("blender", "extension", "--out", tmp_path / "x.tar")
    assert r.returncode == 2 and "must be a .zip" in r.stderr
    r = run_cli("blender", "extension", "--out", tmp_path / "y.zip", "--wheels", tmp_path / "nowhere")
    assert r.returncode == 2 and "--wheels" in r.stderr and "no such folder" in r.stderr
    (tmp_path / "empty").mkdir()
    r = run_cli("blender", "extension", "--out", tmp_path / "y.zip", "--wheels", tmp_path / "empty")
    assert r.returncode == 2 and "exactly one repaired saucepan wheel" in r.stderr and not (tmp_path / "y.zip").exists()


def test_addon_is_relative_and_thin():
    addon = ROOT / "addon"
    init = (addon / "__init__.py").read_text()
    assert "bl_info" in init and '"blender": (3, 4, 0)' in init
    for p in addon.glob("*.py"):
        text = p.read_text()
        assert "import saucepan_blender" not in text and "from saucepan_blender" not in text, p.name  # relative
        for forbidden in ("_core.Simulation", "advance(", "write_surface("):
            assert forbidden not in text, (p.name, forbidden)  # the bake runs in saucepan, in its own process
    assert "bl_idname = __package__" in (addon / "props.py").read_text()


def test_install_reports_a_missing_blender(tmp_path):
    r = run_cli("blender", "install", "--blender", tmp_path / "no-blender")
    assert r.returncode == 2 and "no such program" in r.stderr


LOOK_SCRIPT = ROOT / "tests" / "addon" / "blender" / "look_scene.py"


@pytest.mark.slow
@pytest.mark.parametrize("blender", ["3.4", "4.5"])
def test_cycles_backlight_passes_through_honey_and_not_through_mayonnaise(tmp_path, blender):
    """Item 5: the add-on's sauce material (addon/shading.py), in Cycles. Two 1 cm slabs, honey and mayonnaise,
    before a glowing panel and lit by nothing else: honey (clear) lets the light through, tinted warm; mayonnaise
    (creamy: opaque, subsurface) does not. Lit from the front instead, mayonnaise is near white, so it is opaque, not
    black."""
    env = blender_env(tmp_path)
    out = tmp_path / "look"
    out.mkdir()
    if blender == "3.4":
        run([sys.executable, "-m", "saucepan", "blender", "install", "--blender", BLENDER], env)
        run([BLENDER, "-b", "--python-exit-code", "1", "--python", LOOK_SCRIPT, "--", out], env)
    else:
        assert BPY_PYTHON.is_file(), "./run test sets up .venv-bpy with the bpy module"
        from saucepan.blender import copy_addon

        copy_addon(tmp_path / "scripts" / "addons" / "saucepan_blender")  # the legacy path, with this checkout
        run([BPY_PYTHON, LOOK_SCRIPT, "--", out], env)
    info = json.loads((out / "look.json").read_text())
    assert info["blender"].startswith(blender)
    assert [(s["label"], s["look"]) for s in info["slabs"]] == [("Ho", "clear"), ("My", "creamy")]
    assert info["slabs"][0]["look_values"] == pytest.approx([1.0, 0.05, 0.0])  # transmission, roughness, subsurface
    assert info["slabs"][1]["look_values"] == pytest.approx([0.0, 0.3, 0.0])
    import matplotlib.image as mpimg

    def at(png, x):  # mean colour of a 6 x 6 px patch at x [m] (the camera spans width_m), mid-height
        img = mpimg.imread(png)[..., :3]
        h, w = img.shape[:2]
        c = int(round((x / info["width_m"] + 0.5) * w))
        return img[h // 2 - 3:h // 2 + 3, c - 3:c + 3].mean((0, 1))

    honey, mayo, panel = at(info["backlit"], -0.015), at(info["backlit"], 0.015), at(info["backlit"], 0.027)
    assert panel.mean() > 0.5  # the backlight, seen beside the slabs
    assert honey.mean() > 0.4 * panel.mean(), (honey, panel)  # through 1 cm of honey
    assert honey[0] > honey[2] + 0.2  # warm: honey's colour
    assert mayo.max() < 0.02 * panel.mean(), (mayo, panel)  # none through 1 cm of mayonnaise
    front = at(info["front"], 0.015)
    assert front.min() > 0.5 and front[0] >= front[2], front  # mayonnaise lit from the front: pale cream
