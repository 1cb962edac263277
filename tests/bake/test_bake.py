"""saucepan bake: the files (read by Debian's pyopenvdb and OpenVDB's tools), bake.json, resume after kill -9 and
Ctrl-C giving the frames an uninterrupted bake gives, refusals, unwritable folders and full disks, the preview."""

import json
import os
import resource
import signal
import subprocess
import time

import numpy as np
import pytest

from saucepan import _core
from saucepan.bake import Baker, BakeError, clear_bake, listed_files, read_manifest
from saucepan.scene import load_scene, parse_scene

from tests.helpers import CENTRE, DX, R, ROOT, SAUCEPAN, bake_scene as scene, run_cli, write_scene



def pyopenvdb(script):
    """Run a script under Debian's system Python, where Debian's pyopenvdb lives (python3-openvdb
    installs it for /usr/bin/python3 only)."""
    r = subprocess.run(["/usr/bin/python3", "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def surface_digest(path):
    """Grid names, classes, transforms, active voxel counts and a hash of every active (coord, value)."""
    return pyopenvdb(f"""
import hashlib, json, pyopenvdb as vdb
out = {{}}
for g in vdb.readAll({str(path)!r})[0]:
    h = hashlib.sha256()
    for item in g.citerOnValues():
        h.update(repr((item["min"], item["value"])).encode())
    out[g.name] = dict(cls=str(g.gridClass), type=g.valueTypeName, voxel=list(g.transform.voxelSize()),
                       active=g.activeVoxelCount(), sha=h.hexdigest())
print(json.dumps(out))
""")


def states(out):
    m = read_manifest(out)
    return {int(k): v["state_sha256"] for k, v in m["frames"].items()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted bake of the test scene, the yardstick of the resume tests."""
    tmp = tmp_path_factory.mktemp("reference")
    p = write_scene(tmp, scene())
    r = run_cli("bake", p, "--out", tmp / "out")
    assert r.returncode == 0, r.stderr
    return tmp / "out"


def test_bake_writes_every_frame_with_the_documented_grids(reference):
    out = reference
    for f in range(1, 13):
        assert (out / f"surface_{f:04d}.vdb").is_file() and (out / f"particles_{f:04d}.vdb").is_file()
    assert not list(out.glob("*.tmp*"))
    d = surface_digest(out / "surface_0012.vdb")
    assert set(d) == {"surface", "velocity", "mix_Ho", "mix_My"}
    assert d["surface"]["cls"] == "level set" and d["surface"]["type"] == "float"
    assert d["velocity"]["type"] == "vec3s"
    voxel = DX / 4  # the default: a quarter cell, half the particle spacing
    for g in d.values():
        assert g["voxel"] == pytest.approx([voxel] * 3)  # one transform for all grids, world units
    m = read_manifest(out)
    assert m["format"] == "saucepan.bake/1" and m["saucepan_version"] and len(m["scene"]["sha256"]) == 64
    assert m["status"] == "done" and m["completed"] == list(range(1, 13))
    assert m["settings"]["fps"] == 50 and m["settings"]["surfacing"]["voxel_size"] == voxel
    assert [x["label"] for x in m["materials"]] == ["Ho", "My"] and m["materials"][0]["color"].startswith("#")
    recs = [m["frames"][str(f)] for f in range(1, 13)]
    assert recs[0]["substeps"] == 0 and all(r["substeps"] > 10 for r in recs[1:])
    assert all(r["wall_s"] >= r["sim_s"] + r["surfacing_s"] for r in recs)
    assert [r["time"] for r in recs] == pytest.approx([(f - 1) / 50 for f in range(1, 13)], abs=1e-12)
    counts = [r["particles"] for r in recs]
    assert counts == sorted(counts) and counts[-1] > counts[0]  # the emitter adds particles


def test_first_frame_surface_of_a_sphere_fill_crosses_zero_at_its_radius(reference):
    # Frame 1 is the initial state: the sphere of particles the fill seeded. Probe phi along rays.
    rays = [[1, 0, 0], [0, -1, 0], [0, 0, 1], [1, 1, 0], [-1, 1, 1]]
    voxel = DX / 4
    radii = np.arange(R - 4 * voxel, R + 4 * voxel, voxel / 4).tolist()
    d = pyopenvdb(f"""
import json, math, pyopenvdb as vdb
g = vdb.read({str(reference / 'surface_0001.vdb')!r}, "surface")
acc = g.getConstAccessor()
c = {CENTRE!r}
def phi(p):  # trilinear from voxel values
    x = [p[i] / {voxel!r} for i in range(3)]
    i0 = [math.floor(v) for v in x]
    t = [x[i] - i0[i] for i in range(3)]
    s = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (t[0] if dx else 1 - t[0]) * (t[1] if dy else 1 - t[1]) * (t[2] if dz else 1 - t[2])
                s += w * acc.getValue((i0[0] + dx, i0[1] + dy, i0[2] + dz))
    return s
out = {{"centre": phi(c), "rays": []}}
for d in {rays!r}:
    n = math.sqrt(sum(a * a for a in d))
    out["rays"].append([phi([c[i] + d[i] / n * r for i in range(3)]) for r in {radii!r}])
print(json.dumps(out))
""")
    assert d["centre"] < 0  # negative inside
    for row in d["rays"]:
        row = np.array(row)
        i = np.nonzero(np.diff(np.sign(row)))[0]
        assert len(i) >= 1
        r0 = radii[i[0]] - row[i[0]] * (radii[i[0] + 1] - radii[i[0]]) / (row[i[0] + 1] - row[i[0]])
        assert abs(r0 - R) < voxel, (r0, R)  # within one voxel of the sphere


def test_points_file_holds_every_particle(reference, tmp_path):
    m = read_manifest(reference)
    n = m["frames"]["12"]["particles"]
    path = reference / "particles_0012.vdb"
    r = subprocess.run(["vdb_print", "-l", str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "particles" in r.stdout and "ptdataidx" in r.stdout, r.stdout + r.stderr
    ply = tmp_path / "p.ply"
    r = subprocess.run(["vdb_tool", "-read", str(path), "-vdb2points", "-write", str(ply)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"element vertex {n}".encode() in ply.read_bytes().partition(b"end_header")[0]  # OpenVDB's count
    d = _core.read_points(str(path))
    assert len(d.ids) == n and sorted(d.ids) == list(range(n))  # every particle once
    assert d.labels == ["Ho", "My"] and np.allclose(d.mixture.sum(1), 1, atol=1e-5)


def _bake_proc(p, out, *extra, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.Popen([str(SAUCEPAN), "bake", str(p), "--out", str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=e)


def _wait_for_frames(out, n, proc, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        try:
            m = read_manifest(out)
            if m and len(m.get("completed", [])) >= n:
                return m
        except Exception:
            pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    raise AssertionError("the bake did not get there in time")


def test_kill_9_then_resume_gives_the_frames_of_an_uninterrupted_bake(reference, tmp_path):
    p = write_scene(tmp_path, scene())
    out = tmp_path / "out"
    proc = _bake_proc(p, out)
    _wait_for_frames(out, 6, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    m = read_manifest(out)
    done = m["completed"]
    assert 6 <= len(done) < 12 and m["status"] == "baking"  # really killed mid-bake
    before = {f: (out / f"surface_{f:04d}.vdb").stat().st_mtime_ns for f in done}
    r = run_cli("bake", p, "--out", out)  # without --resume: refused, nothing touched
    assert r.returncode == 2 and "--resume" in r.stderr
    r = run_cli("bake", p, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "resuming from the checkpoint of frame" in r.stderr
    assert {f: (out / f"surface_{f:04d}.vdb").stat().st_mtime_ns for f in done} == before  # kept as they were
    assert states(out) == states(reference)
    for f in (done[-1] + 1, 12):
        assert surface_digest(out / f"surface_{f:04d}.vdb") == surface_digest(reference / f"surface_{f:04d}.vdb")
        a, b = (_core.read_points(str(d / f"particles_{f:04d}.vdb")) for d in (out, reference))
        ia, ib = np.argsort(a.ids), np.argsort(b.ids)
        assert np.array_equal(a.positions[ia], b.positions[ib])
        assert np.array_equal(a.mixture[ia], b.mixture[ib])


def test_ctrl_c_checkpoints_the_last_frame_and_resume_matches(reference, tmp_path):
    p = write_scene(tmp_path, scene(checkpoint_every=100))  # no periodic checkpoint: only the one Ctrl-C writes
    out = tmp_path / "out"
    proc = _bake_proc(p, out)
    _wait_for_frames(out, 4, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "cancelled" in err and "are intact" in err and "--resume" in err and "Traceback" not in err
    m = read_manifest(out)
    assert m["status"] == "cancelled" and m["checkpoints"] == [m["completed"][-1]]
    r = run_cli("bake", p, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert f"resuming from the checkpoint of frame {m['completed'][-1]}" in r.stderr
    assert states(out) == states(reference)


def test_sigint_stops_a_bake_started_with_sigint_ignored(tmp_path):
    """A shell without job control starts background jobs with SIGINT ignored (``saucepan bake ... &`` in a
    script or CI); a parent's explicit SIGINT must still stop the bake, as Ctrl-C does."""
    p = write_scene(tmp_path, scene(frames=200))
    out = tmp_path / "out"
    proc = subprocess.Popen([str(SAUCEPAN), "bake", str(p), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    _wait_for_frames(out, 2, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "cancelled" in err, err
    assert read_manifest(out)["status"] == "cancelled"


def test_sigterm_stops_like_ctrl_c(tmp_path):
    p = write_scene(tmp_path, scene())
    out = tmp_path / "out"
    proc = _bake_proc(p, out)
    _wait_for_frames(out, 2, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "cancelled" in err, err


def test_full_disk_stops_with_a_message_and_keeps_finished_frames(reference, tmp_path):
    # A file-size limit makes writes fail as a full disk does (EFBIG instead of ENOSPC), from a chosen size on.
    size = {f: max((reference / f"{k}_{f:04d}.vdb").stat().st_size for k in ("surface", "particles"))
            for f in range(1, 13)}
    limit = max(size[f] for f in range(1, 7)) + 1  # frames 1-6 fit
    g = next(f for f in range(7, 13) if size[f] > limit)  # the first frame that does not

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    p = write_scene(tmp_path, scene())
    out = tmp_path / "out"
    r = subprocess.run([str(SAUCEPAN), "bake", str(p), "--out", str(out)], capture_output=True, text=True,
                       preexec_fn=limited, timeout=300)
    assert r.returncode == 2, r.stderr
    errors = [x for x in r.stderr.splitlines() if not x.startswith("frame ")]  # the rest is the progress log
    assert len(errors) == 1 and errors[0].startswith("saucepan: error: ") and "Traceback" not in r.stderr
    assert f"frame {g}: cannot write" in r.stderr and f"_{g:04d}.vdb" in r.stderr and "too large" in r.stderr
    assert f"finished frames 1-{g - 1} are intact" in r.stderr
    assert not list(out.glob("*.tmp*"))
    m = read_manifest(out)
    assert m["status"] == "failed" and m["completed"] == list(range(1, g))
    ref = states(reference)
    assert states(out) == {f: ref[f] for f in range(1, g)}
    r = run_cli("bake", p, "--out", out, "--resume")  # space again: it carries on
    assert r.returncode == 0, r.stderr
    assert states(out) == ref


def test_unwritable_folder_is_a_clear_error(tmp_path):
    p = write_scene(tmp_path, scene(frames=2))
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    for out, message in ((blocker, "is a file, not a folder"), (blocker / "sub", "the folder is not writable")):
        r = run_cli("bake", p, "--out", out)
        assert r.returncode == 2 and message in r.stderr and str(out) in r.stderr, r.stderr
        assert "Traceback" not in r.stderr


LONG = "x" * 300  # a name no file system holds (ENAMETOOLONG)


def odd_places(tmp_path):
    """A file where a folder should be, a loop of symlinks, a folder: the places the refusals below name."""
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "loop").symlink_to("loop")
    (tmp_path / "folder").mkdir()


@pytest.mark.parametrize("preview, said", [
    ("/proc/self/p.png", "--preview /proc/self/p.png: the folder /proc/self is not writable"),
    ("/proc/p.png", "--preview /proc/p.png: the folder /proc is not writable"),
    ("afile/p.png", "--preview afile/p.png: afile is not a folder"),
    ("missing/p.png", "--preview missing/p.png: the folder missing does not exist"),
    ("folder", "--preview folder: is a folder"),
    ("loop/p.png", "--preview loop/p.png: Too many levels of symbolic links"),
    (LONG + ".png", f"--preview {LONG[:100]}"),
    ("", "--preview: is empty")])
def test_a_preview_that_cannot_be_written_is_refused_before_the_bake(tmp_path, preview, said):
    """Issue 31: --preview into a place no file can be written was refused only after the bake, which had written
    its folder by then."""
    p = write_scene(tmp_path, scene(frames=2))
    odd_places(tmp_path)
    r = run_cli("bake", p, "--out", "out", "--preview", preview, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("saucepan: error: ") and said in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("out, said", [(LONG, f"--out {LONG[:100]}"), (f"folder/{LONG}/x", "--out folder/xxx"),
                                       ("loop/x", "--out loop/x: Too many levels of symbolic links")])
def test_an_out_no_file_system_holds_is_one_line(tmp_path, out, said):
    """A name too long for the file system, a loop of symlinks: the bake's own refusal naming --out, not the
    command line's net for what nothing checked."""
    p = write_scene(tmp_path, scene(frames=2))
    odd_places(tmp_path)
    r = run_cli("bake", p, "--out", out, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("saucepan: error: ") and said in lines[0], r.stderr
    assert "give a path the file system can hold" in lines[0]
    assert sorted(q.name for q in tmp_path.iterdir()) == ["afile", "folder", "loop", "scene.json"]


@pytest.mark.parametrize("command", [["measure", "front"], ["measure", "arrangement"], ["preview"], ["render"]])
@pytest.mark.parametrize("where", [LONG, f"folder/{LONG}", "loop", "loop/x"])
def test_a_bake_folder_no_file_system_holds_is_one_line(tmp_path, command, where):
    """open_bake, every reader's way in, names the folder and says why (it was the command line's net)."""
    odd_places(tmp_path)
    extra = ["--out", "p.png"] if command == ["preview"] else ["--blender", "/bin/true"] if command == ["render"] \
        else []
    r = run_cli(*command, where, *extra, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"saucepan: error: {where[:100]}"), r.stderr
    assert "not a bake folder" in lines[0] and "give a path the file system can hold" in lines[0]


def test_another_scenes_folder_is_refused_without_overwrite(tmp_path):
    a = write_scene(tmp_path, scene(frames=2), "a.json")
    b = write_scene(tmp_path, scene(frames=2, blending="linear"), "b.json")
    out = tmp_path / "out"
    assert run_cli("bake", a, "--out", out).returncode == 0
    ha = read_manifest(out)["scene"]["sha256"]
    r = run_cli("bake", b, "--out", out)
    assert r.returncode == 2 and "holds the bake of another scene" in r.stderr and "--overwrite" in r.stderr
    assert read_manifest(out)["scene"]["sha256"] == ha  # untouched
    (out / "notes.txt").write_text("mine")
    r = run_cli("bake", b, "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert read_manifest(out)["scene"]["sha256"] != ha
    assert (out / "notes.txt").read_text() == "mine"  # --overwrite deletes only the bake's own files
    # frame files without a manifest are somebody's too
    other = tmp_path / "other"
    other.mkdir()
    (other / "surface_0001.vdb").write_text("x")
    r = run_cli("bake", a, "--out", other)
    assert r.returncode == 2 and "no bake.json" in r.stderr


def test_frames_are_numbered_as_the_scene_says_and_ranges_are_inclusive(tmp_path):
    d = scene(frames=0)
    d["time"] = {"fps": 25, "frame_start": 10, "frame_end": 20}
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    r = run_cli("bake", p, "--out", out, "--frames", "12:14")
    assert r.returncode == 0, r.stderr
    assert sorted(x.name for x in out.glob("surface_*.vdb")) == [f"surface_{f:04d}.vdb" for f in (12, 13, 14)]
    m = read_manifest(out)
    assert m["status"] == "partial" and m["frames"]["12"]["time"] == pytest.approx(2 / 25)
    # extend the same bake: frame_end moves, the hash does not
    d["time"]["frame_end"] = 30
    write_scene(tmp_path, d)
    r = run_cli("bake", p, "--out", out, "--frames", "12:16", "--resume")
    assert r.returncode == 0, r.stderr
    assert read_manifest(out)["completed"] == [12, 13, 14, 15, 16]
    for bad, msg in (("9:12", "the scene starts at frame 10"), ("14:12", "the last frame must be >="),
                     ("a:b", "--frames: must be A:B")):
        r = run_cli("bake", p, "--out", tmp_path / "x", "--frames", bad)
        assert r.returncode == 2 and msg in r.stderr, r.stderr


def test_log_lines_when_not_a_terminal(tmp_path):
    p = write_scene(tmp_path, scene(frames=3))
    r = run_cli("bake", p, "--out", tmp_path / "out", "--threads", "1")
    assert r.returncode == 0
    lines = [x for x in r.stderr.splitlines() if x.startswith("frame ")]
    assert len(lines) == 3 and "substeps" in lines[-1] and "surfacing" in lines[-1] and "\r" not in r.stderr
    assert "per frame: simulation" in r.stdout


def test_one_thread_bakes_the_same_frames_as_two(tmp_path):
    p = write_scene(tmp_path, scene(frames=4))
    for n in (1, 2):
        assert run_cli("bake", p, "--out", tmp_path / f"t{n}", "--threads", n).returncode == 0
    assert states(tmp_path / "t1") == states(tmp_path / "t2")


def test_cancel_from_another_thread_keeps_finished_frames(tmp_path):
    import threading

    s = parse_scene(scene(frames=40), tmp_path, str(tmp_path / "s.json"))
    out = tmp_path / "out"
    done = []

    def progress(p):
        done.append(p.frame)
        if len(done) == 3:
            threading.Timer(0.05, baker.cancel).start()

    baker = Baker(s, out, progress=progress)
    from saucepan.bake import BakeCancelled

    with pytest.raises(BakeCancelled, match="finished frames 1-"):
        baker.run()
    m = read_manifest(out)
    assert m["status"] == "cancelled" and 3 <= len(m["completed"]) < 40
    for f in m["completed"]:
        assert "surface" in _core.vdb_grid_names(str(out / f"surface_{f:04d}.vdb"))


def test_preview_draws_the_mixture_colours(tmp_path):
    import matplotlib.image as mpimg

    d = scene(frames=3)
    d["fills"] = [{"shape": "box", "min": [0.002, 0.004, 0], "max": [0.008, 0.016, 0.008], "mixture": {"My": 1}},
                  {"shape": "box", "min": [0.012, 0.004, 0], "max": [0.018, 0.016, 0.008], "mixture": {"Ho": 1}}]
    d["emitters"] = []
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    assert run_cli("bake", p, "--out", out).returncode == 0
    r = run_cli("preview", out, "--out", tmp_path / "sheet.png")
    assert r.returncode == 0, r.stderr
    img = mpimg.imread(tmp_path / "sheet.png")[..., :3]
    px = img.reshape(-1, 3)

    def share(hex_color):
        c = np.array([int(hex_color[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        return np.mean(np.abs(px - c).max(1) < 0.06)

    m = read_manifest(out)
    colors = {x["label"]: x["color"] for x in m["materials"]}
    assert share(colors["Ho"]) > 0.002 and share(colors["My"]) > 0.002  # both sauces drawn in their colours
    r = run_cli("preview", tmp_path, "--out", tmp_path / "x.png")
    assert r.returncode == 2 and "not a bake folder" in r.stderr


def test_bake_error_of_an_unstable_scene_keeps_frames(tmp_path):
    d = scene(frames=6, emitters=[])  # (an emitter faster than max_speed is refused by validation)
    d["solver"] = {"moduli_scale": 0.1, "max_speed": 0.05}  # a fall faster than this counts as blowing up
    s = parse_scene(d, tmp_path, "s.json")
    with pytest.raises(BakeError, match="unstable.*are intact"):
        Baker(s, tmp_path / "out").run()
    assert read_manifest(tmp_path / "out")["status"] == "failed"


@pytest.mark.slow
@pytest.mark.parametrize("path", sorted((ROOT / "presets" / "scenes").glob("*.preview.json")), ids=lambda p: p.name)
def test_every_example_bakes_its_first_preview_frames(path, tmp_path):
    out = tmp_path / "out"
    r = run_cli("bake", path, "--out", out, "--frames", "1:2")
    assert r.returncode == 0, r.stderr
    m = read_manifest(out)
    assert m["completed"] == [1, 2] and m["frames"]["2"]["substeps"] > 0
    assert m["frames"]["2"]["particles"] > 0
    assert {"surface", "velocity"} <= set(_core.vdb_grid_names(str(out / "surface_0002.vdb")))


@pytest.mark.parametrize("threads", [1, 2])
def test_threads_reach_the_solver(tmp_path, threads):
    """--threads sets the team that runs the solver, although the bake advances it in a worker thread (OpenMP's
    thread count is a per-thread setting, so setting it on the main thread alone did nothing). Each frame's record
    says how many threads ran its last substep."""
    path = write_scene(tmp_path, scene(frames=3))
    r = run_cli("bake", str(path), "--out", str(tmp_path / "out"), "--threads", str(threads),
                env={"OMP_NUM_THREADS": "3"})
    assert r.returncode == 0, r.stderr
    m = read_manifest(tmp_path / "out")
    assert [m["frames"][k]["threads"] for k in ("2", "3")] == [threads, threads], m["frames"]
    assert m["frames"]["1"]["threads"] == 0  # frame 1 is the initial state: no substep


def test_threads_default_is_openmp_s(tmp_path):
    """Without --threads the solver runs OpenMP's default team (OMP_NUM_THREADS here)."""
    path = write_scene(tmp_path, scene(frames=2))
    r = run_cli("bake", str(path), "--out", str(tmp_path / "out"), env={"OMP_NUM_THREADS": "3"})
    assert r.returncode == 0, r.stderr
    assert read_manifest(tmp_path / "out")["frames"]["2"]["threads"] == 3


def test_a_bake_that_fails_in_its_first_frame_leaves_a_bake_json_listing_it(tmp_path, monkeypatch):
    """bake.json is written before any frame file and names the frame being written, so the files of a bake that
    dies half-way through a frame are still listed as its own (and --overwrite can replace them)."""
    p = write_scene(tmp_path, scene(frames=3))
    out = tmp_path / "out"
    real = Baker._write_frame

    def dies_after_the_surface(self, f, *args):
        real(self, f, *args)
        (out / "particles_0001.vdb").unlink()  # as if it died between the two files
        raise RuntimeError("died")

    monkeypatch.setattr(Baker, "_write_frame", dies_after_the_surface)
    with pytest.raises(RuntimeError):
        Baker(load_scene(p), out).run()
    m = read_manifest(out)
    assert m["writing"] == 1 and m["completed"] == []
    assert out / "surface_0001.vdb" in listed_files(out, m)
    monkeypatch.undo()
    r = run_cli("bake", p, "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert read_manifest(out)["completed"] == [1, 2, 3]


def test_a_huge_frame_range_is_refused_before_anything_is_held(tmp_path):
    """--frames 1:99999999999 grew to the machine's 24 GB in 72 s; the range is bounded first."""
    p = write_scene(tmp_path, scene(frames=3))
    r = run_cli("bake", p, "--out", tmp_path / "out", "--frames", "1:99999999999")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--frames: a bake spans at most 100000 frames from the scene's first frame (1)" in r.stderr
    assert "got 99999999999" in r.stderr and not (tmp_path / "out").exists()
    d = scene(frames=3)
    d["time"]["frame_end"] = 200_000  # a valid frame number, but 200,000 frames
    r = run_cli("scene", "check", write_scene(tmp_path, d))
    assert r.returncode == 2 and "time.frame_end: at most 100000 frames from frame_start = 1" in r.stderr
    d["time"]["frame_end"] = 10 ** 9  # beyond any frame number (Blender's)
    r = run_cli("scene", "check", write_scene(tmp_path, d))
    assert r.returncode == 2 and "time.frame_end: must be <= 1048574, got 1000000000" in r.stderr


def test_a_collapsed_time_step_is_an_error_naming_its_cause(tmp_path):
    """A material a million times stiffer than a sauce needs about 700,000 substeps a frame: refused with the
    cause, not baked at a crawl. The first frame (the initial state) is kept. With the projection (the default) the
    shear modulus sets the step: mu = 1e12 Pa, given as is (elastic_strain 0); with explicit kappa does too."""
    d = scene(frames=3, emitters=[])
    d["fills"][0]["mixture"] = {"Stiff": 1}
    for solver, mu, names in (({"moduli_scale": 1, "elastic_strain": 0}, 1e12, ("shear wave speed", "mu")),
                              ({"moduli_scale": 1, "integrator": "explicit"}, 1e9, ("kappa and mu",))):
        d["materials"] = [{"label": "Stiff", "h": 1, "eta": 1, "sigma_y": 0, "density": 1000, "kappa": 1e12,
                           "mu": mu}]
        d["solver"] = solver
        p = write_scene(tmp_path, d)
        r = run_cli("bake", p, "--out", tmp_path / "out", "--overwrite")
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert "frame 2: the stable time step is" in r.stderr and "(at most 100,000)" in r.stderr
        assert "solver.moduli_scale" in r.stderr and "finished frames 1-1 are intact" in r.stderr
        assert all(n in r.stderr for n in names), r.stderr
        m = read_manifest(tmp_path / "out")
        assert m["status"] == "failed" and m["completed"] == [1]
        r = run_cli("scene", "check", p)  # what check accepts, bake runs
        assert r.returncode == 2 and "the stable time step is" in r.stderr and str(p) in r.stderr, r.stderr


# --- output.mesh: mesh_####.ply beside the surface files ----------------------------------------------------------

def mesh_volume(v, t):
    """Enclosed volume by the divergence theorem: the sum of det[a, b, c] / 6 over the triangles [m^3]."""
    p = v[t] - v.mean(0)
    return np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6


def test_mesh_output_writes_a_ply_per_frame_listed_and_kept_on_resume(tmp_path):
    """A 50:50 drop with output.mesh: a closed, outward mesh per frame whose vertices carry mix 0.5 of each
    material; the files are listed in bake.json, kept by --resume and deleted by clear_bake (and only they)."""
    from saucepan.meshio import open_edges, read_ply_with_properties

    d = scene(frames=4, emitters=[], output={"mesh": True, "checkpoint_every": 1})
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    r = run_cli("bake", p, "--out", out, "--frames", "1:2")
    assert r.returncode == 0, r.stderr
    first = {f: (out / f"mesh_{f:04d}.ply").read_bytes() for f in (1, 2)}
    r = run_cli("bake", p, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    m = read_manifest(out)
    assert m["completed"] == [1, 2, 3, 4] and m["settings"]["outputs"] == ["surface", "particles", "mesh"]
    assert m["settings"]["mesh"] == {"isovalue": 0.0, "adaptivity": _core.MESH_ADAPTIVITY}
    assert m["files"]["mesh"] == "mesh_{frame:04d}.ply"
    assert m["files"]["mesh_vertex_properties"] == ["x", "y", "z", "vx", "vy", "vz", "mix_Ho", "mix_My"]
    assert {out / f"mesh_{f:04d}.ply" for f in range(1, 5)} <= set(listed_files(out, m))
    for f in (1, 2):
        assert (out / f"mesh_{f:04d}.ply").read_bytes() == first[f]  # resume kept them
    for f in range(1, 5):
        assert m["frames"][str(f)]["mesh_s"] > 0
        v, t, props = read_ply_with_properties(out / f"mesh_{f:04d}.ply")
        assert list(props) == m["files"]["mesh_vertex_properties"] and len(t) > 100
        assert open_edges(t)[0] == 0 and mesh_volume(v, t) > 0  # closed, faces outward
        assert np.allclose(props["mix_Ho"], 0.5, atol=1e-3) and np.allclose(props["mix_My"], 0.5, atol=1e-3)
    v, t, props = read_ply_with_properties(out / "mesh_0001.ply")  # frame 1: the fill's sphere, at rest
    assert mesh_volume(v, t) == pytest.approx(4 / 3 * np.pi * R ** 3, rel=0.1)
    assert np.abs(np.stack([props["vx"], props["vy"], props["vz"]], 1)).max() < 1e-6
    # frame 2 (0.02 s): falling (g t = 0.196 m/s; the floor has begun to stop the bottom): the vertices move with
    # the particles
    _, _, props2 = read_ply_with_properties(out / "mesh_0002.ply")
    fall = _core.read_points(str(out / "particles_0002.vdb")).velocities[:, 2].mean()
    assert fall < -0.1 and np.median(props2["vz"]) == pytest.approx(fall, rel=0.1)
    assert (out / "mesh_0004.ply").unlink() is None
    r = run_cli("bake", p, "--out", out, "--resume")  # a frame missing one of its files is baked again
    assert r.returncode == 0, r.stderr
    assert (out / "mesh_0004.ply").is_file()
    (out / "notes.ply").write_text("the user's own")
    clear_bake(out)
    assert sorted(x.name for x in out.iterdir()) == ["notes.ply"]


def test_mesh_output_needs_the_surface(tmp_path):
    p = write_scene(tmp_path, scene(frames=2, output={"mesh": True, "surface": False}))
    r = run_cli("bake", p, "--out", tmp_path / "out")
    assert r.returncode == 2 and "output.mesh: true needs output.surface true" in r.stderr, r.stderr
    p = write_scene(tmp_path, scene(frames=2))
    assert run_cli("bake", p, "--out", tmp_path / "out").returncode == 0
    assert not list((tmp_path / "out").glob("mesh_*"))  # off by default
    assert read_manifest(tmp_path / "out")["settings"]["outputs"] == ["surface", "particles"]
