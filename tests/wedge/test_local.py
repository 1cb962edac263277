"""Wedges on the embedded LocalCluster: the variants bake exactly what ``saucepan bake`` of each variant file bakes,
one bake per worker at a time; wedge.json records it; --resume skips finished variants and resumes the others;
a folder holding another wedge is refused; a bake that crashes fails its variant, not its worker."""

import json
import signal
import subprocess
import time

import psutil
import pytest

from saucepan.bake import read_manifest
from saucepan.scene import load_scene

from tests.helpers import SAUCEPAN, run_cli, tiny_nozzle_scene, write_scene

VARY = ["--vary", "emitters[0].mixture.Ho=0,50,100"]


def hashes(bake_dir):
    """Per frame, the sha256 of the particle state (ids, positions, velocities) bake.json records."""
    m = read_manifest(bake_dir)
    return {int(f): r["state_sha256"] for f, r in m["frames"].items()}


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """Three variants, frames 1-3, on a LocalCluster of 2 workers (the command line, as a user runs it)."""
    tmp = tmp_path_factory.mktemp("wedge")
    scene = write_scene(tmp, tiny_nozzle_scene(frame_end=40), "tiny.json")
    out = tmp / "w"
    t0 = time.time()
    r = run_cli("wedge", scene, *VARY, "--out", out, "--frames", "1:3", "--workers", "2", "--threads-per-bake", "1")
    assert r.returncode == 0, r.stderr
    return scene, out, r, time.time() - t0


def test_variants_bake_what_saucepan_bake_bakes(baked, tmp_path):
    scene, out, r, _ = baked
    result = json.loads((out / "wedge.json").read_text())
    assert [v["name"] for v in result["variants"]] == ["000_Ho0", "001_Ho50", "002_Ho100"]
    seen = set()
    for v in result["variants"]:
        variant_file = out / v["scene"]
        assert load_scene(variant_file).digest() == v["scene_sha256"]
        ref = tmp_path / v["name"]
        b = run_cli("bake", variant_file, "--out", ref, "--frames", "1:3", "--threads", "1")
        assert b.returncode == 0, b.stderr
        mine, theirs = hashes(out / v["bake"]), hashes(ref)
        assert sorted(mine) == [1, 2, 3] and mine == theirs, v["name"]
        seen.add(mine[3])
    assert len(seen) == 3  # the mixtures really differ


def test_wedge_json_records_the_spec_the_engine_and_each_variant(baked):
    scene, out, r, _ = baked
    result = json.loads((out / "wedge.json").read_text())
    assert result["format"] == "saucepan.wedge-result/1" and result["status"] == "done"
    assert result["base"]["sha256"] == load_scene(scene).digest()
    assert result["dask_version"] and result["distributed_version"]
    assert result["engine"]["scheduler"] == "local" and len(result["engine"]["workers"]) == 2
    for v, ho in zip(result["variants"], (0, 50, 100)):
        assert v["overrides"] == {"emitters[0].mixture.Ho": ho}
        assert v["status"] == "done" and v["frames"] == [1, 3] and v["frames_done"] == 3 and v["retries"] == 0
        (a,) = v["attempts"]
        assert a["outcome"] == "done" and a["frames_written"] == [1, 2, 3] and a["threads"] == 1
        assert a["finished"] > a["started"] and v["wall_s"] > 0
        m = read_manifest(out / v["bake"])
        assert m["settings"]["threads"] == 1  # the bake ran with the thread count the wedge set
        assert json.loads((out / v["scene"]).read_text())["emitters"][0]["mixture"]["Ho"] == ho
    # one bake per worker: on each worker the attempts never overlap, and both workers baked
    by_worker = {}
    for v in result["variants"]:
        for a in v["attempts"]:
            by_worker.setdefault(a["worker"], []).append((a["started"], a["finished"]))
    assert len(by_worker) == 2
    for spans in by_worker.values():
        spans.sort()
        assert all(b[0] >= a[1] for a, b in zip(spans, spans[1:])), spans
    # progress: one line per finished frame, naming the variant; and the dashboard
    for v in ("000_Ho0", "001_Ho50", "002_Ho100"):
        assert sum(1 for ln in r.stderr.splitlines() if ln.startswith(f"{v}: frame ")) == 3
    assert "dask dashboard: http" in r.stderr


def test_compare_draws_one_row_per_variant_and_status_reads_the_bakes(baked):
    scene, out, r, _ = baked
    result = json.loads((out / "wedge.json").read_text())
    comp = result["comparison"]
    assert comp["frames"] == [1, 2, 3] and comp["variants"] == ["000_Ho0", "001_Ho50", "002_Ho100"]
    from PIL import Image

    with Image.open(out / comp["sheet"]) as im:
        w, h = im.size
    assert h > w * 0.5  # three rows of three panels
    for v in result["variants"]:
        f = v["front"]
        assert f["source"] == "surface" and [p["frame"] for p in f["frames"]] == [1, 2, 3]
        assert f["axis"]["why"].startswith("downhill on colliders[0]")
    s = run_cli("wedge", "status", out, "--json")
    assert s.returncode == 0, s.stderr
    st = json.loads(s.stdout)
    assert [v["frames_baked"] for v in st["variants"]] == [[1, 3]] * 3
    assert [v["bake_status"] for v in st["variants"]] == ["partial"] * 3  # frames 1-3 of the scene's 1-40


def test_another_wedge_or_a_second_run_is_refused(baked):
    scene, out, r, _ = baked
    before = (out / "wedge.json").read_bytes()
    again = run_cli("wedge", scene, *VARY, "--out", out, "--frames", "1:3")
    assert again.returncode == 2 and "pass --resume to continue it or --overwrite" in again.stderr
    other = run_cli("wedge", scene, "--vary", "blending=linear,labels", "--out", out, "--frames", "1:3")
    assert other.returncode == 2 and "holds another wedge" in other.stderr and "--overwrite" in other.stderr
    assert (out / "wedge.json").read_bytes() == before


def find_bake(parent_pid, name):
    """The saucepan bake process of variant @a name under the process @a parent_pid, or None."""
    try:
        kids = psutil.Process(parent_pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return None
    for k in kids:
        try:
            cmd = " ".join(k.cmdline())
        except psutil.NoSuchProcess:
            continue
        if "saucepan.wedge.child" in cmd and f"/{name}.json" in cmd:
            return k
    return None


@pytest.mark.slow  # about 25 s on 2 free cores (three bakes of 14 frames, one of them resumed)
def test_a_crashed_bake_fails_its_variant_not_the_worker_and_resume_finishes_it(tmp_path):
    scene = write_scene(tmp_path, tiny_nozzle_scene(frame_end=40, checkpoint_every=3), "tiny.json")
    out = tmp_path / "w"
    args = ["wedge", scene, "--vary", "emitters[0].mixture.Ho=30,60", "--out", out, "--workers", "1",
            "--threads-per-bake", "1", "--frames", "1:14", "--no-compare"]  # one thread: a loaded machine's
    # descheduled OpenMP threads slowed a 2-thread bake of this tiny scene 50-fold
    p = subprocess.Popen([str(SAUCEPAN), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        bake, deadline = None, time.time() + 60
        while time.time() < deadline:
            m = read_manifest(out / "000_Ho30") if (out / "000_Ho30" / "bake.json").exists() else None
            bake = find_bake(p.pid, "000_Ho30")
            if m and len(m["completed"]) >= 5 and bake is not None:
                break
            time.sleep(0.05)
        assert bake is not None, "the first variant's bake never got going"
        bake.send_signal(signal.SIGKILL)  # as a segfault would end it
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 2, stderr
    assert "1 of 2 variants did not finish" in stderr.strip().splitlines()[-1]
    result = json.loads((out / "wedge.json").read_text())
    v0, v1 = result["variants"]
    assert v0["status"] == "failed" and "killed by SIGKILL" in v0["error"]
    assert v1["status"] == "done" and v1["frames_done"] == 14
    assert v0["attempts"][0]["worker"] == v1["attempts"][0]["worker"]  # the same worker went on to the next bake
    kept = {f: r for f, r in read_manifest(out / "000_Ho30")["frames"].items()}
    assert len(kept) >= 5

    r = run_cli("wedge", scene, "--vary", "emitters[0].mixture.Ho=30,60", "--out", out, "--workers", "1",
                "--threads-per-bake", "1", "--frames", "1:14", "--resume", "--no-compare")
    assert r.returncode == 0, r.stderr
    assert "001_Ho60: frames 1-14 are baked already" in r.stderr
    result = json.loads((out / "wedge.json").read_text())
    v0, v1 = result["variants"]
    assert v0["status"] == "done" and len(v0["attempts"]) == 2 and len(v1["attempts"]) == 1  # 001 was skipped
    second = v0["attempts"][1]
    assert second["resumed_from"] is not None and second["resumed_from"] >= 4
    assert min(second["frames_written"]) == max(int(f) for f in kept) + 1  # finished frames were kept
    m = read_manifest(out / "000_Ho30")
    assert all(m["frames"][f] == rec for f, rec in kept.items())
    ref = tmp_path / "ref"
    b = run_cli("bake", out / "variants" / "000_Ho30.json", "--out", ref, "--frames", "1:14", "--threads", "1")
    assert b.returncode == 0, b.stderr
    assert hashes(out / "000_Ho30") == hashes(ref)
