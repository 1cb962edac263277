"""saucepan render: a bake's surface in Blender's Cycles, through the add-on's import and mixture material.

On a tiny bake (a 50:50 honey-mayo sphere dropped on the floor, 8 frames, about 4 s to bake) one frame is rendered
at 160x120 px, 16 samples, with a transparent film so that the alpha is the sauce's mask. The sauce's colour must be
the mixture's, and its picture must be smooth: the fine-scale energy of its luminance below a bound that the same
particles surfaced roughly (as the old spheres-and-erosion surfacing looked) exceed.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from saucepan import _core
from saucepan.bake import read_manifest
from saucepan.materials import hex_rgb
from saucepan.cli.args import parse_frame_list, parse_resolution
from saucepan.render import clip_plane_to_box, default_frames, frame_camera, render_bake

from tests.helpers import ROOT, run_cli, write_scene

BLENDER = shutil.which("blender") or "/usr/bin/blender"
BPY_PYTHON = ROOT / ".venv-bpy" / "bin" / "python"
FRAME = 8
SMALL = ["--resolution", "160x120", "--samples", "16"]

# Measured with Debian's Blender 3.4 (160x120 px, 16 samples, no denoiser) on frame 8 of the drop below: the mean
# linear chromaticity r/(r+g+b) over the sauce's eroded mask is (0.484, 0.353, 0.163) against the mixture's (0.495,
# 0.354, 0.151); pure honey's is (0.653, 0.330, 0.017), pure mayo's (0.411, 0.367, 0.222). The grey world and ground
# light it a little bluer than its albedo. Blender 4.5 (bpy, OpenImageDenoise): (0.483, 0.354, 0.163).
CHROMA_TOL = 0.03
# The fine-scale energy: the mean squared high-pass luminance (the luminance minus its Gaussian blur of 1.5 px) over
# the sauce's mask eroded by 4 px. Measured on the same frame: default surfacing 4.6e-5 (3.2e-5 at 128 samples: the
# rest is sampling noise), the union of spheres (rough_copy) 4.8e-4 (4.4e-4 at 128 samples); Blender 4.5, denoised:
# 3.7e-5 and 5.0e-4. Their surfaces' normals are 1.7 / 3.5 and 16.2 / 38.0 degrees off their 1 mm neighbourhood
# at the median / 90th percentile (the old surfacing: 12-18 / 26-53 on the default scene, docs/surfacing.md). The
# bound sits between them: 3.3 times the default's energy, a third of the rough one's.
ENERGY_BOUND = 1.5e-4
SIGMA_PX, ERODE_PX = 1.5, 4


def drop_scene(frames=FRAME):
    return {"format": "saucepan.scene/1", "name": "render test drop", "units": "SI",
            "time": {"fps": 50, "frame_start": 1, "frame_end": frames},
            "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002, "walls": {"z-": "sticky"}},
            "solver": {"moduli_scale": 0.1},
            "fills": [{"shape": "sphere", "center": [0.01, 0.01, 0.008], "radius": 0.006,
                       "mixture": {"Ho": 1, "My": 1}}],
            "output": {"checkpoint_every": 100}}


@pytest.fixture(scope="module")
def bake(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("render")
    r = run_cli("bake", write_scene(tmp, drop_scene()), "--out", tmp / "bake")
    assert r.returncode == 0, r.stderr
    return tmp / "bake"


def spheres_level_set(x, radius, voxel, half_width=3.0):
    """The union of spheres of ``radius`` [m] round the particles ``x`` [m] as a narrow-band level set on voxels
    ``ijk * voxel``: min_i |p - x_i| - radius, clipped to the band. Returns the values, the first voxel's index and
    the band's half width [m]."""
    band = half_width * voxel
    reach = radius + band
    lo = np.floor((x.min(0) - reach) / voxel).astype(int) - 1
    hi = np.ceil((x.max(0) + reach) / voxel).astype(int) + 1
    phi = np.full(tuple(hi - lo + 1), np.inf)
    n = int(np.ceil(reach / voxel)) + 1
    for p in x:
        c = np.round(p / voxel).astype(int) - lo
        box = tuple(slice(max(ci - n, 0), ci + n + 1) for ci in c)
        ijk = np.stack(np.meshgrid(*[np.arange(b.start, b.stop) for b in box], indexing="ij"), -1)
        phi[box] = np.minimum(phi[box], np.linalg.norm((ijk + lo) * voxel - p, axis=-1) - radius)
    return np.clip(phi, -band, band).astype(np.float32), lo, band


def rough_copy(bake, dest, frame=FRAME):
    """The bake's frame surfaced the old way, roughly: the union of spheres of one particle spacing round the
    particles, on the bake's own voxels (the old surfacing then eroded it by half a spacing and smoothed it once;
    without that it is about as rough: docs/surfacing.md measured 12-18 degrees at the median for the old one, this
    is 16). Written with Debian's pyopenvdb, as the level set `surface` alone: the add-on then colours it from the
    particles."""
    dest.mkdir()
    shutil.copy(bake / "bake.json", dest)
    shutil.copy(bake / f"particles_{frame:04d}.vdb", dest)
    s = read_manifest(bake)["settings"]["surfacing"]
    x = _core.read_points(str(bake / f"particles_{frame:04d}.vdb")).positions
    phi, lo, band = spheres_level_set(x, s["particle_spacing"], s["voxel_size"], s["half_width"])
    np.save(dest / "phi.npy", phi)
    script = ("import sys, numpy as np, pyopenvdb as vdb\n"
              "g = vdb.FloatGrid(float(sys.argv[4]))\n"
              "g.copyFromArray(np.load(sys.argv[1]), ijk=tuple(int(v) for v in sys.argv[3].split(',')))\n"
              "g.transform = vdb.createLinearTransform(voxelSize=float(sys.argv[5]))\n"
              "g.gridClass = vdb.GridClass.LEVEL_SET\n"
              "g.name = 'surface'\n"
              "vdb.write(sys.argv[2], grids=[g])\n")
    path = dest / f"surface_{frame:04d}.vdb"
    r = subprocess.run(["/usr/bin/python3", "-c", script, str(dest / "phi.npy"), str(path), ",".join(map(str, lo)),
                        repr(band), repr(s["voxel_size"])], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    (dest / "phi.npy").unlink()
    return path


def srgb_to_linear(c):
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def gaussian_blur(a, sigma):
    r = int(3 * sigma + 0.5)
    x = np.arange(-r, r + 1)
    k = np.exp(-x ** 2 / (2 * sigma ** 2))
    k /= k.sum()
    a = np.apply_along_axis(lambda v: np.convolve(v, k, mode="same"), 0, a)
    return np.apply_along_axis(lambda v: np.convolve(v, k, mode="same"), 1, a)


def erode(mask, n):
    m = mask.copy()
    for _ in range(n):
        e = m.copy()
        e[1:] &= m[:-1]
        e[:-1] &= m[1:]
        e[:, 1:] &= m[:, :-1]
        e[:, :-1] &= m[:, 1:]
        m = e
    return m


def sauce_metrics(path):
    """The sauce's pixels (alpha = 1), its eroded core's mean linear chromaticity and fine-scale energy."""
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    assert img.shape[2] == 4, "a transparent render has an alpha channel"
    rgb, alpha = img[..., :3], img[..., 3]
    mask = alpha > 0.99
    core = erode(mask, ERODE_PX)
    lin = srgb_to_linear(rgb[core])
    lum = rgb @ np.array([0.2126, 0.7152, 0.0722])
    high = lum - gaussian_blur(lum, SIGMA_PX)
    return {"pixels": int(mask.sum()), "core": int(core.sum()), "size": mask.size,
            "chroma": (lin / lin.sum(1, keepdims=True)).mean(0), "energy": float((high[core] ** 2).mean())}


def chroma(hex_colour):
    c = srgb_to_linear(hex_rgb(hex_colour))
    return c / c.sum()


def mixture_chroma(bake):
    """The importer's colour of a 50:50 mixture: the mean of the display colours in linear RGB, and the pure ones."""
    colors = {m["label"]: m["color"] for m in read_manifest(bake)["materials"]}
    lin = {k: srgb_to_linear(hex_rgb(v)) for k, v in colors.items()}
    mix = (lin["Ho"] + lin["My"]) / 2
    return mix / mix.sum(), chroma(colors["Ho"]), chroma(colors["My"])


def render_one(bake, out, *extra):
    r = run_cli("render", bake, "--frames", FRAME, "--out", out, "--transparent", *SMALL, *extra)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert out.is_file()
    return r


def measure_default_and_rough(bake, tmp_path, blender=None):
    """Render frame 8 of the bake and of its rough copy (transparent, small); their sauce metrics."""
    rough = rough_copy(bake, tmp_path / "rough")
    nd = _core.normal_deviation(str(rough), "surface", 0.001), \
        _core.normal_deviation(str(bake / f"surface_{FRAME:04d}.vdb"), "surface", 0.001)
    assert nd[0].median > 10 > 5 > nd[1].median, nd  # the rough one is as rough as the old surfacing
    out = {}
    for name, folder in (("default", bake), ("rough", rough.parent)):
        res = render_bake(folder, frames=[FRAME], out=tmp_path / f"{name}.png", blender=blender, samples=16,
                          resolution=(160, 120), transparent=True)
        out[name] = sauce_metrics(res.images[0])
        out[name]["blender"] = res.version
    print(json.dumps({k: {n: (v.tolist() if hasattr(v, "tolist") else v) for n, v in m.items()}
                      for k, m in out.items()}))
    return out["default"], out["rough"]


def check_colour_and_smoothness(bake, smooth, bumpy):
    for m in (smooth, bumpy):  # framed: the sauce is in the picture, a good part of it, not all of it
        assert 0.05 < m["pixels"] / m["size"] < 0.6 and m["core"] > 500, m
    want, honey, mayo = mixture_chroma(bake)
    got = smooth["chroma"]
    assert np.abs(got - want).max() < CHROMA_TOL, (got, want)
    for pure in (honey, mayo):  # clearly neither constituent's colour
        assert np.abs(got - pure).max() > 2 * CHROMA_TOL, (got, pure)
    assert np.abs(bumpy["chroma"] - want).max() < CHROMA_TOL  # the rough surface has the same colour...
    assert smooth["energy"] < ENERGY_BOUND < bumpy["energy"], (smooth["energy"], bumpy["energy"])  # ...not its bumps


def test_render_shows_the_mixture_colour_and_a_smooth_surface(bake, tmp_path):
    r = render_one(bake, tmp_path / "cli.png")  # the command line, as a user runs it
    assert "rendered 1 frame(s) with Blender 3.4" in r.stdout and f"wrote {tmp_path / 'cli.png'}" in r.stdout
    smooth, bumpy = measure_default_and_rough(bake, tmp_path, BLENDER)
    assert smooth["blender"].startswith("3.4")
    check_colour_and_smoothness(bake, smooth, bumpy)


def test_render_of_a_folder_writes_frames_and_a_contact_sheet(bake, tmp_path):
    r = run_cli("render", bake, "--frames", "1,8", *SMALL)  # default --out: BAKE/render
    assert r.returncode == 0, r.stderr
    out = bake / "render"
    assert (out / "frame_0001.png").is_file() and (out / "frame_0008.png").is_file()
    assert f"contact sheet: {(out / 'contact_sheet.png').resolve()}" in r.stdout
    import matplotlib.image as mpimg

    img = mpimg.imread(str(out / "frame_0008.png"))
    assert img.shape == (120, 160, 3)  # opaque: the backdrop, not alpha
    assert np.abs(img[60, 80] - img[5, 5]).max() > 0.1  # the sauce in the middle differs from the ground far off
    sheet = mpimg.imread(str(out / "contact_sheet.png"))
    assert sheet.shape[1] >= 2 * 160 and sheet.shape[0] > 120
    assert "rendered frame 8 (2/2)" in r.stderr


@pytest.mark.slow
def test_render_in_blender_45_as_the_bpy_module(bake, tmp_path):
    assert BPY_PYTHON.is_file(), "./run test sets up .venv-bpy with the bpy module"
    smooth, bumpy = measure_default_and_rough(bake, tmp_path, str(BPY_PYTHON))
    assert smooth["blender"].startswith("4.5")
    check_colour_and_smoothness(bake, smooth, bumpy)


# ------------------------------------------------------------------------------------------- bad input, one line each

def one_line_error(r, *parts):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("saucepan: error: "), r.stderr
    for p in parts:
        assert p in lines[0], (p, lines[0])
    return lines[0]


def test_render_refuses_what_is_not_a_bake(tmp_path):
    one_line_error(run_cli("render", tmp_path / "nothing"), "nothing: no such bake folder")
    one_line_error(run_cli("render", tmp_path), "not a bake folder (no bake.json)")


def test_render_refuses_bad_flags(bake, tmp_path):
    one_line_error(run_cli("render", bake, "--frames", "99"), "--frames: frame 99 is not in the bake",
                   "holds surface frames 1-8")
    one_line_error(run_cli("render", bake, "--frames", "0,2:3,40:41"), "frames 0, 40-41 are not in the bake")
    one_line_error(run_cli("render", bake, "--frames", "5:2"), "--frames: '5:2'", "A <= B")
    one_line_error(run_cli("render", bake, "--frames", "1,,2"), "--frames:", "separated by commas", "'1,,2'")
    one_line_error(run_cli("render", bake, "--samples", "0"), "--samples:", "from 1 to 65536", "'0'")
    one_line_error(run_cli("render", bake, "--samples", "many"), "--samples:", "'many'")
    one_line_error(run_cli("render", bake, "--resolution", "640"), "--resolution:", "WIDTHxHEIGHT", "'640'")
    one_line_error(run_cli("render", bake, "--resolution", "8x8"), "--resolution:", "16 to 8192", "'8x8'")
    one_line_error(run_cli("render", bake, "--threads", "0"), "--threads:", "'0'")
    one_line_error(run_cli("render", bake, "--frames", "1:2", "--out", tmp_path / "x.png", "--blender", BLENDER),
                   "--out", "x.png: a .png holds one frame, but there are 2 to render (1-2)")
    one_line_error(run_cli("render", bake, "--out", tmp_path / "no" / "such", "--blender", BLENDER),
                   "--out", "its parent", "does not exist")


def test_render_says_when_there_is_no_blender(bake, tmp_path):
    one_line_error(run_cli("render", bake, "--blender", tmp_path / "no-blender"), "--blender: no such program")
    empty = tmp_path / "bin"
    empty.mkdir()
    r = run_cli("render", bake, env={"PATH": str(empty), "BLENDER": ""})
    one_line_error(r, "--blender: no Blender found on PATH")


def fake_blender(tmp_path, body):
    p = tmp_path / "fake-blender"
    p.write_text("#!/bin/sh\n" + body + "\n")
    p.chmod(0o755)
    return p


def test_render_reports_a_blender_that_fails(bake, tmp_path):
    exe = fake_blender(tmp_path, "echo 'Blender 9.9 (fake)'; echo 'Segmentation fault' >&2; exit 139")
    line = one_line_error(run_cli("render", bake, "--frames", "8", "--out", tmp_path / "a.png", "--blender", exe),
                          f"--blender {exe}: the render failed: ", "Segmentation fault", "Blender's output: ")
    log = Path(line.rsplit("Blender's output: ", 1)[1].rstrip(")"))  # kept for the user, outside their folder
    assert log.is_file() and "Segmentation fault" in log.read_text()
    log.unlink()
    assert not (tmp_path / "blender.log").exists() and not (tmp_path / "a.png").exists()
    exe = fake_blender(tmp_path, "echo 'SAUCEPAN_ERROR Blender 3.0.0 is too old'; exit 1")
    one_line_error(run_cli("render", bake, "--frames", "8", "--out", tmp_path / "b.png", "--blender", exe),
                   "the render failed: Blender 3.0.0 is too old")
    assert "Traceback" not in line


@pytest.mark.slow
def test_a_render_is_reused_while_the_bake_and_its_settings_are_unchanged(bake, tmp_path):
    """saucepan main renders with reuse: its second run renders nothing while the surfaces and the settings are
    those of the last render (render.json beside the images records them), and renders again when either moves."""
    out = tmp_path / "r"
    kw = dict(frames=[FRAME], out=out, blender=BLENDER, samples=1, resolution=(32, 24), reuse=True)
    png = out / f"frame_{FRAME:04d}.png"
    first = render_bake(bake, **kw)
    assert not first.reused and (out / "render.json").is_file() and png.is_file()
    assert [q.name for q in out.iterdir() if "render.json" in q.name] == ["render.json"]  # renamed, no leftover
    t0 = png.stat().st_mtime_ns
    again = render_bake(bake, **kw)
    assert again.reused and png.stat().st_mtime_ns == t0 and again.sheet == out / "contact_sheet.png"
    other = render_bake(bake, **dict(kw, samples=2))  # another setting
    assert not other.reused and png.stat().st_mtime_ns > t0
    t1 = png.stat().st_mtime_ns
    surface = bake / f"surface_{FRAME:04d}.vdb"  # a re-bake rewrites it
    st = surface.stat()
    os.utime(surface, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    rebaked = render_bake(bake, **dict(kw, samples=2))
    assert not rebaked.reused and png.stat().st_mtime_ns > t1
    assert render_bake(bake, **dict(kw, samples=2)).reused


def test_main_without_blender_says_why_and_succeeds(tmp_path, monkeypatch, capsys):
    from saucepan.cli.bake import ProgressPrinter as _ProgressPrinter
    from saucepan.cli.main_job import main_render as _main_render

    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("BLENDER", raising=False)
    assert _main_render(tmp_path / "bake", None, _ProgressPrinter()) == 0
    out = capsys.readouterr().out
    assert "render: not rendered, the bake above is complete: --blender: no Blender found on PATH" in out
    assert "apt-get install blender" in out and f"saucepan render {tmp_path / 'bake'}" in out


# ----------------------------------------------------------------------------------------------- the pieces, in Python

def test_frame_lists():
    assert parse_frame_list("8") == [8]
    assert parse_frame_list("1, 5:7,3,6") == [1, 5, 6, 7, 3]
    assert parse_resolution("160x120") == (160, 120) and parse_resolution(" 64 X 48 ") == (64, 48)
    assert default_frames(range(1, 172)) == [1, 35, 69, 103, 137, 171]
    assert default_frames([3, 4]) == [3, 4] and default_frames(range(1, 10), 1) == [9]
    fs = default_frames(range(2, 9), 6)
    assert fs[-1] == 8 and fs[0] == 2 and len(fs) == 6


def test_the_camera_frames_the_box_and_the_plate_fits_the_domain():
    lo, hi = np.array([0.0, 0.01, 0.0]), np.array([0.04, 0.02, 0.01])
    d = np.array([0.4, -0.8, 0.45])
    cam = frame_camera(lo, hi, d, 4 / 3)
    c, t = np.array(cam["location"]), np.array(cam["target"])
    fwd = (t - c) / np.linalg.norm(t - c)
    right = np.cross(fwd, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    corners = np.array([[(lo, hi)[(i >> k) & 1][k] for k in range(3)] for i in range(8)]) - c
    depth = corners @ fwd
    x, y = corners @ right / depth, corners @ up / depth
    tx = cam["sensor"] / 2 / cam["lens"]
    assert depth.min() > cam["clip"][0] and np.abs(x).max() <= tx * 0.851 and np.abs(y).max() <= tx * 0.75 * 0.851
    assert max(np.abs(x).max() / tx, np.abs(y).max() / (0.75 * tx)) > 0.84  # as close as it may be
    # the default scene's 45 degree plate in its domain: a quadrilateral on the plane, inside the box
    p0, n = [0.008485281, 0.018, 0.031764719], [0.707106781, 0.0, 0.707106781]
    poly = np.array(clip_plane_to_box(p0, n, [0, 0, 0], [0.041, 0.036, 0.047]))
    assert len(poly) == 4
    assert np.abs((poly - p0) @ np.array(n)).max() < 1e-9
    assert (poly >= -1e-12).all() and (poly <= np.array([0.041, 0.036, 0.047]) + 1e-12).all()
    assert clip_plane_to_box([0, 0, 1.0], [0, 0, 1.0], [0, 0, 0], [1, 1, 0.5]) == []  # above the box


# ------------------------------------------------------------------------------------------- the colliders drawn

def moving_colliders_scene(frames=6):
    """A drop beside three moving, turning solids: each render pose must be where the solver has the collider."""
    half = 0.5 ** 0.5
    turn = {"times": [0.0, 0.1], "positions": [[0.0, 0.0, 0.0], [0.004, -0.002, 0.001]],
            "rotations": [[1, 0, 0, 0], [half, 0.0, 0.0, half]]}  # 90 degrees about z in 0.1 s
    return {"format": "saucepan.scene/1", "name": "render test colliders", "units": "SI",
            "time": {"fps": 50, "frame_start": 1, "frame_end": frames},
            "domain": {"min": [0, 0, 0], "max": [0.04, 0.04, 0.03], "cell_size": 0.002},
            "solver": {"moduli_scale": 0.1},
            "fills": [{"shape": "sphere", "center": [0.03, 0.03, 0.01], "radius": 0.004, "mixture": {"Ho": 1}}],
            "colliders": [
                {"shape": "box", "min": [0.006, 0.006, 0.0], "max": [0.016, 0.012, 0.008], "motion": turn},
                {"shape": "sphere", "center": [0.01, 0.028, 0.008], "radius": 0.004, "motion": turn},
                {"shape": "cylinder", "a": [0.028, 0.01, 0.0], "b": [0.028, 0.01, 0.012], "radius": 0.003,
                 "motion": turn},
                {"shape": "plane", "point": [0, 0, 0.001], "normal": [0, 0, 1]}]}


def test_the_render_poses_each_solid_collider_where_the_solver_has_it(tmp_path):
    from saucepan.render import scene_solids, solid_mesh
    from saucepan.scene import load_scene

    sc = load_scene(write_scene(tmp_path, moving_colliders_scene()))
    frames = [1, 3, 4, 6]  # t = 0, 0.04, 0.06 and 0.1 s: at rest, turning, turning, at the end
    solids = scene_solids(sc, frames)
    assert [s["name"] for s in solids] == ["Saucepan collider 1 (box)", "Saucepan collider 2 (sphere)",
                                           "Saucepan collider 3 (cylinder)"]  # the plane is a plate, not a solid
    sim = sc.simulation()
    for i, f in enumerate(frames):
        sim.core.advance(sc.time_of(f) - sim.core.time)
        for k, s in enumerate(solids):
            p, (w, x, y, z) = s["poses"][i]
            R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
            v = np.asarray(s["vertices"]) @ R.T + np.asarray(p)
            phi = sim.core.collider_distances(v)[:, k]
            # every drawn vertex lies on the solver's surface (the sphere's and cylinder's facets are chords)
            assert np.abs(phi).max() < 1e-9, (f, s["name"], np.abs(phi).max())
            centre = v.mean(0)
            assert sim.core.collider_distances(centre[None])[0, k] < -0.002  # and its middle is inside
    # the box is 12 triangles wound outwards: its signed volume is its volume
    v, t = solid_mesh({"shape": "box", "min": [0, 0, 0], "max": [1, 2, 3]})
    vol = np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]], v[t[:, 2]])).sum() / 6
    assert len(t) == 12 and vol == pytest.approx(6.0)
    for c in ({"shape": "sphere", "center": [0, 0, 0], "radius": 1.0},
              {"shape": "cylinder", "a": [0, 0, 0], "b": [0, 0, 2.0], "radius": 1.0}):
        v, t = solid_mesh(c)
        vol = np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]], v[t[:, 2]])).sum() / 6
        exact = 4 / 3 * np.pi if c["shape"] == "sphere" else 2 * np.pi
        assert 0.95 * exact < vol < exact  # closed, wound outwards, inscribed


def pixel_of(cam, resolution, x):
    """Where the point @a x [m] lands in the image of the camera @a cam (saucepan.render.frame_camera): (row,
    column) [px]."""
    c, t = np.asarray(cam["location"]), np.asarray(cam["target"])
    fwd = (t - c) / np.linalg.norm(t - c)
    right = np.cross(fwd, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    w, h = resolution
    tx = cam["sensor"] / 2 / cam["lens"]
    ty = tx * h / w
    d = np.asarray(x) - c
    depth = d @ fwd
    return int(round(h / 2 * (1 - d @ up / depth / ty))), int(round(w / 2 * (1 + d @ right / depth / tx)))


def test_a_render_draws_the_solid_colliders_and_looks_into_a_cup(tmp_path):
    from saucepan.render import plan

    sc = moving_colliders_scene(frames=2)
    sc["colliders"] = sc["colliders"][:3]  # no plate: the solids stand on the dark ground (albedo 0.3)
    r = run_cli("bake", write_scene(tmp_path, sc), "--out", tmp_path / "b")
    assert r.returncode == 0, r.stderr
    r = run_cli("render", tmp_path / "b", "--frames", "2", "--out", tmp_path / "f.png", *SMALL)
    assert r.returncode == 0, r.stderr
    import matplotlib.image as mpimg

    img = mpimg.imread(str(tmp_path / "f.png"))[..., :3]
    job = plan(tmp_path / "b", read_manifest(tmp_path / "b"), [2], (160, 120), False)
    # each light grey solid (albedo 0.8) is drawn at its pose: at the pixel of its centre, a neutral grey brighter
    # than the ground (albedo 0.3). Measured (Blender 3.4, 16 samples): box, sphere, cylinder 0.76, 0.78, 0.80
    # (sRGB), the ground's corner 0.60; without the solids their pixels would be the ground's, or the honey's
    ground = img[-8:, :8].reshape(-1, 3).mean(0)
    for s in job["colliders"]["solids"]:
        (p, (w, x, y, z)), = s["poses"]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        centre = (np.asarray(s["vertices"]) @ R.T + p).mean(0)
        i, j = pixel_of(job["camera"], (160, 120), centre)
        px = img[i - 1:i + 2, j - 1:j + 2].reshape(-1, 3).mean(0)
        assert np.ptp(px) < 0.04 and px.mean() > ground.mean() + 0.1, (s["name"], (i, j), px, ground)
    # a cup round the sauce: the camera looks down 60 degrees over its rim, not 25
    cup = {"format": "saucepan.scene/1", "name": "cup", "units": "SI",
           "time": {"fps": 50, "frame_start": 1, "frame_end": 1},
           "domain": {"min": [0, 0, 0], "max": [0.07, 0.07, 0.06], "cell_size": 0.002},
           "fills": [{"shape": "box", "min": [0.027, 0.027, 0.006], "max": [0.043, 0.043, 0.012],
                      "mixture": {"My": 1}}],
           "colliders": [{"shape": "mesh", "file": str(ROOT / "presets" / "scenes" / "meshes" / "cup.obj"),
                          "motion": {"times": [0.0], "positions": [[0.035, 0.035, 0.0]]}}]}
    r = run_cli("bake", write_scene(tmp_path, cup, "cup.json"), "--out", tmp_path / "cup")
    assert r.returncode == 0, r.stderr
    job = plan(tmp_path / "cup", read_manifest(tmp_path / "cup"), [1], (160, 120), False)
    cam = job["camera"]
    view = np.subtract(cam["location"], cam["target"])
    assert np.degrees(np.arcsin(view[2] / np.linalg.norm(view))) == pytest.approx(60, abs=0.01)
    (solid,) = job["colliders"]["solids"]
    assert len(solid["triangles"]) == 512 and solid["poses"] == [[[0.035, 0.035, 0.0], [1.0, 0.0, 0.0, 0.0]]]
    job = plan(tmp_path / "b", read_manifest(tmp_path / "b"), [2], (160, 120), False)
    view = np.subtract(job["camera"]["location"], job["camera"]["target"])
    assert np.degrees(np.arcsin(view[2] / np.linalg.norm(view))) == pytest.approx(25, abs=0.01)
