"""A wedge stops as every long command does: SIGTERM or SIGINT ends it within 2 s with exit status 130 and one line
(what stopped, what is intact, --resume continues), its bakes told to stop (or killed after 1 s), no bake process
left behind, wedge.json and each unfinished variant marked "cancelled"; --resume then bakes every frame an
uninterrupted bake writes."""

import json
import signal
import subprocess
import time

import psutil
import pytest

from saucepan.bake import read_manifest

from tests.helpers import SAUCEPAN, run_cli, tiny_nozzle_scene, write_scene

ARGS = ["--vary", "emitters[0].mixture.Ho=0,50,100", "--workers", "2", "--threads-per-bake", "1", "--frames", "1:12",
        "--no-compare"]


def hashes(bake_dir):
    return {int(f): r["state_sha256"] for f, r in read_manifest(bake_dir)["frames"].items()}


def bakes_of(out):
    """The processes still alive that bake into @a out (a wedge's bake subprocess, or a saucepan bake)."""
    found = []
    for p in psutil.process_iter(["cmdline", "status"]):
        cmd = " ".join(p.info["cmdline"] or [])
        if str(out) in cmd and ("saucepan.wedge.child" in cmd or " bake " in cmd) \
                and p.info["status"] != psutil.STATUS_ZOMBIE:
            found.append((p.pid, cmd))
    return found


@pytest.mark.slow  # about 30 s on 2 free cores (a stopped wedge of three 12-frame bakes, its resume, three references)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_ends_the_wedge_within_2_s_and_resume_bakes_the_same_frames(tmp_path, sig):
    scene = write_scene(tmp_path, tiny_nozzle_scene(frame_end=40, checkpoint_every=3), "tiny.json")
    out = tmp_path / "w"
    p = subprocess.Popen([str(SAUCEPAN), "wedge", str(scene), *ARGS, "--out", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            m = out / "000_Ho0" / "bake.json"
            if m.exists() and len(read_manifest(out / "000_Ho0")["completed"]) >= 4 and len(bakes_of(out)) == 2:
                break
            time.sleep(0.05)
        assert len(bakes_of(out)) == 2, "the bakes never got going"
        t0 = time.monotonic()
        p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=30)
        stop_s = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, stderr
    assert stop_s < 2.0, f"the wedge took {stop_s:.2f} s to stop"
    assert bakes_of(out) == []  # no bake outlives the command
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("saucepan: wedge ") and "stopped" in last and "--resume continues" in last, stderr
    assert "Traceback" not in stderr and "ERROR" not in stderr, stderr
    assert sum(1 for ln in stderr.splitlines() if ln.startswith("saucepan:")) == 1
    result = json.loads((out / "wedge.json").read_text())
    assert result["status"] == "cancelled"
    assert all(v["status"] in ("done", "cancelled") for v in result["variants"])
    assert "cancelled" in [v["status"] for v in result["variants"]]
    assert all(a["outcome"] != "running" for v in result["variants"] for a in v["attempts"])
    kept = read_manifest(out / "000_Ho0")["frames"]
    assert len(kept) >= 4

    r = run_cli("wedge", scene, *ARGS, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    result = json.loads((out / "wedge.json").read_text())
    assert result["status"] == "done" and all(v["status"] == "done" for v in result["variants"])
    assert all(read_manifest(out / "000_Ho0")["frames"][f] == rec for f, rec in kept.items())  # kept, not redone
    for v in result["variants"]:
        ref = tmp_path / f"ref_{v['name']}"
        b = run_cli("bake", out / v["scene"], "--out", ref, "--frames", "1:12", "--threads", "1")
        assert b.returncode == 0, b.stderr
        assert hashes(out / v["bake"]) == hashes(ref) and sorted(hashes(ref)) == list(range(1, 13)), v["name"]


def test_a_stop_before_dask_started_leaves_nothing(capsys, tmp_path, monkeypatch):
    """Stopped while the LocalCluster starts (a KeyboardInterrupt there): one line, 130, no folder left."""
    from saucepan.cli import main
    from saucepan.wedge import engine

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(engine.Engine, "open", interrupted)
    scene = write_scene(tmp_path, tiny_nozzle_scene(frame_end=3), "tiny.json")
    out = tmp_path / "w"
    capsys.readouterr()
    assert main(["wedge", str(scene), "--vary", "emitters[0].mixture.Ho=0,50", "--out", str(out)]) == 130
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "stopped before any bake began; nothing was written" in lines[0], lines
    assert not out.exists()


def test_a_finished_variant_stays_finished_whatever_events_come_later(tmp_path):
    """A task's events travel apart from its result, and Dask may run a finished task again (its result was on a
    worker that died): once wedge.json has a variant's result, its later events change nothing."""
    from saucepan.wedge.engine import Recorder

    result = {"runs": [{}], "variants": [{"name": "000_a", "bake": "000_a", "status": "pending", "attempts": [],
                                          "retries": 0, "started": None, "finished": None, "error": None}]}
    said = []
    rec = Recorder(tmp_path, result, said.append)
    rec.event((0, {"kind": "start", "variant": 0, "attempt": "a1", "worker": "w1", "time": 1.0}))
    assert result["variants"][0]["status"] == "baking"
    rec.finish(0, {"id": "a1", "outcome": "done", "error": None}, None)
    rec.event((0, {"kind": "start", "variant": 0, "attempt": "a2", "worker": "w2", "time": 2.0}))  # run again
    rec.event((0, {"kind": "frame", "variant": 0, "attempt": "a1", "frame": 3}))  # late
    v = result["variants"][0]
    assert v["status"] == "done" and [a["id"] for a in v["attempts"]] == ["a1"] and v["retries"] == 0
    assert json.loads((tmp_path / "wedge.json").read_text())["variants"][0]["status"] == "done"
