"""Wedges on a real Dask cluster on 127.0.0.1: a ``dask scheduler`` and plain ``dask worker ADDRESS --nthreads 1``
processes from .venv/bin. A worker killed with SIGKILL mid-bake (the whole worker, or its worker process alone, as
an OOM killer does, after it finished another variant): the wedge still completes, its variant retried from its
checkpoint, every frame identical to an uninterrupted bake, the retry in wedge.json. A worker that cannot see the
wedge folder: refused before anything is baked."""

import json
import os
import shutil
import signal
import subprocess
import time

import numpy as np
import psutil
import pytest

from saucepan import _core
from saucepan.bake import frame_path, read_manifest

from tests.helpers import SAUCEPAN, VENV_BIN, run_cli, tiny_nozzle_scene, write_scene

DASK = VENV_BIN / "dask"


class Cluster:
    """A dask scheduler and workers this test started (and only those are stopped)."""

    def __init__(self, folder):
        self.folder = folder
        self.procs = []
        self.env = dict(os.environ, TMPDIR=str(folder))
        info = folder / "scheduler.json"
        self.scheduler = self._start([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                      "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(info)], "scheduler")
        deadline = time.time() + 60
        while not info.exists() and time.time() < deadline:
            time.sleep(0.1)
        assert info.exists(), (folder / "scheduler.log").read_text()
        time.sleep(0.2)
        self.address = json.loads(info.read_text())["address"]

    def _start(self, cmd, name, prefix=()):
        with open(self.folder / f"{name}.log", "wb") as log:  # the process keeps its own copy
            p = subprocess.Popen([*prefix, *cmd], stdout=log, stderr=subprocess.STDOUT, cwd=self.folder,
                                 env=self.env, stdin=subprocess.DEVNULL)
        self.procs.append(p)
        return p

    def worker(self, name, prefix=()):
        """A plain ``dask worker ADDRESS --nthreads 1``, started (@a prefix runs it inside, e.g. unshare)."""
        p = self._start([str(DASK), "worker", self.address, "--nthreads", "1"], name, prefix)
        log = self.folder / f"{name}.log"
        deadline = time.time() + 60
        while time.time() < deadline and b"Registered to" not in log.read_bytes():
            assert p.poll() is None, log.read_text()
            time.sleep(0.1)
        assert b"Registered to" in log.read_bytes(), log.read_text()
        return p

    def stop(self):
        """SIGKILL each started process and everything under it (workers first, then the scheduler)."""
        for p in reversed(self.procs):
            try:
                tree = [psutil.Process(p.pid), *psutil.Process(p.pid).children(recursive=True)]
            except psutil.NoSuchProcess:
                tree = []
            for q in tree:
                try:
                    q.kill()
                except psutil.NoSuchProcess:
                    pass
            p.wait()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.stop()


def bake_of(worker_pid, name):
    """The saucepan bake process of variant @a name under the dask worker @a worker_pid, and the worker's other
    processes (the nanny's worker process)."""
    try:
        tree = psutil.Process(worker_pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return None, []
    bake, rest = None, []
    for k in tree:
        try:
            cmd = " ".join(k.cmdline())
        except psutil.NoSuchProcess:
            continue
        if "saucepan.wedge.child" in cmd:
            if f"/{name}.json" in cmd:
                bake = k
        else:
            rest.append(k)
    return bake, rest


def gone(proc, seconds):
    try:
        proc.wait(timeout=seconds)
        return True
    except psutil.TimeoutExpired:
        return proc.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


@pytest.mark.slow  # about 40 s on 2 free cores (two bakes of 24 frames, a retry, two reference bakes)
def test_a_worker_killed_mid_bake_loses_nothing(cluster, tmp_path):
    workers = [cluster.worker("worker1"), cluster.worker("worker2")]
    scene = write_scene(tmp_path, tiny_nozzle_scene(frame_end=24, checkpoint_every=4), "tiny.json")
    out = tmp_path / "w"
    args = ["wedge", scene, "--vary", "emitters[0].mixture.Ho=20,80", "--out", out, "--scheduler", cluster.address,
            "--no-compare"]
    p = subprocess.Popen([str(SAUCEPAN), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        victim = bake = None
        deadline = time.time() + 90
        while time.time() < deadline and bake is None:
            m = read_manifest(out / "000_Ho20") if (out / "000_Ho20" / "bake.json").exists() else None
            if m and len(m["completed"]) >= 6:
                for w in workers:
                    b, rest = bake_of(w.pid, "000_Ho20")
                    if b is not None:
                        victim, bake, others = w, b, rest
            time.sleep(0.05)
        assert bake is not None, "000_Ho20 never got going on a worker"
        done = read_manifest(out / "000_Ho20")["completed"]
        stamps = {f: frame_path(out / "000_Ho20", "surface", f).stat().st_mtime_ns for f in done}
        for q in [psutil.Process(victim.pid), *others]:  # the whole dask worker: nanny and worker process
            q.send_signal(signal.SIGKILL)
        victim.wait(timeout=10)
        assert gone(bake, 30), "the bake outlived its worker"  # it dies with it (and checkpoints first)
        stdout, stderr = p.communicate(timeout=180)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, stderr
    result = json.loads((out / "wedge.json").read_text())
    assert result["status"] == "done"
    v0 = result["variants"][0]
    assert v0["status"] == "done" and v0["retries"] == 1 and len(v0["attempts"]) == 2
    lost, retry = v0["attempts"]
    assert lost["outcome"] == "lost" and retry["outcome"] == "done" and retry["worker"] != lost["worker"]
    assert retry["resumed_from"] is not None and retry["resumed_from"] >= 4
    assert min(retry["frames_written"]) > max(done)  # the finished frames were kept, not baked again
    assert all(frame_path(out / "000_Ho20", "surface", f).stat().st_mtime_ns == t for f, t in stamps.items())
    assert "000_Ho20: resumed from the checkpoint of frame" in stderr
    # every frame is the one an uninterrupted bake writes
    for v in result["variants"]:
        ref = tmp_path / f"ref_{v['name']}"
        b = run_cli("bake", out / v["scene"], "--out", ref, "--threads", "1")
        assert b.returncode == 0, b.stderr
        mine, theirs = read_manifest(out / v["bake"]), read_manifest(ref)
        assert mine["completed"] == theirs["completed"] == list(range(1, 25))
        for f in range(1, 25):
            assert mine["frames"][str(f)]["state_sha256"] == theirs["frames"][str(f)]["state_sha256"], (v["name"], f)
            a = _core.read_points(str(frame_path(out / v["bake"], "particles", f)))
            c = _core.read_points(str(frame_path(ref, "particles", f)))
            order_a, order_c = np.argsort(a.ids), np.argsort(c.ids)
            assert np.array_equal(a.positions[order_a], c.positions[order_c])


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs unshare (util-linux) for a worker's own mounts")
def test_a_worker_that_cannot_see_the_folder_is_refused_and_nothing_is_baked(cluster, tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"unshare --mount is not allowed here: {probe.stderr.decode().strip()}")
    cluster.worker("worker1")
    # the second worker sees an empty filesystem where the wedge folder is, as a machine without the share would
    cluster.worker("blind", prefix=["unshare", "--mount", "--propagation", "private", "sh", "-c",
                                    f"mount -t tmpfs none {shared} && exec \"$0\" \"$@\""])
    scene = write_scene(shared, tiny_nozzle_scene(frame_end=5), "tiny.json")
    out = shared / "w"
    r = run_cli("wedge", scene, "--vary", "emitters[0].mixture.Ho=20,80", "--out", out, "--scheduler",
                cluster.address)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot see this folder" in lines[0] and "shared filesystem" in lines[0], r.stderr
    assert str(out) in lines[0]
    assert not out.exists()  # nothing written, nothing baked


@pytest.mark.slow  # about 50 s on 2 free cores (three bakes of 16 frames, a retry, three reference bakes)
def test_a_worker_process_killed_alone_after_it_finished_a_variant_loses_nothing(cluster, tmp_path):
    """The worker process alone (not its nanny, which starts another), killed while it bakes the third variant:
    the first variant it finished stays done (its result was on that worker: Dask would run its task again, and
    the wedge used to end with "1 of 3 variants did not finish (000_Ho0: baking)"), the third is retried."""
    workers = [cluster.worker("worker1"), cluster.worker("worker2")]
    scene = write_scene(tmp_path, tiny_nozzle_scene(frame_end=16, checkpoint_every=4), "tiny.json")
    out = tmp_path / "w"
    args = ["wedge", scene, "--vary", "emitters[0].mixture.Ho=0,50,100", "--out", out, "--scheduler",
            cluster.address, "--no-compare"]
    p = subprocess.Popen([str(SAUCEPAN), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        bake = None
        deadline = time.time() + 120
        while time.time() < deadline and bake is None:
            m = read_manifest(out / "002_Ho100") if (out / "002_Ho100" / "bake.json").exists() else None
            if m and len(m["completed"]) >= 5:
                for w in workers:
                    b, _ = bake_of(w.pid, "002_Ho100")
                    if b is not None:
                        bake = b
            time.sleep(0.05)
        assert bake is not None, "002_Ho100 never got going on a worker"
        worker_process = bake.parent()  # the nanny's worker process, which ran the task (one bake per worker,
        assert worker_process.pid not in [w.pid for w in workers]  # so it finished 000 or 001 before)
        worker_process.send_signal(signal.SIGKILL)  # that process only: its nanny lives on and starts another
        assert gone(bake, 30), "the bake outlived its worker process"
        stdout, stderr = p.communicate(timeout=240)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, stderr
    result = json.loads((out / "wedge.json").read_text())
    assert result["status"] == "done" and [v["status"] for v in result["variants"]] == ["done"] * 3, stderr
    v2 = result["variants"][2]
    assert v2["retries"] == 1 and [a["outcome"] for a in v2["attempts"]] == ["lost", "done"]
    assert v2["attempts"][1]["resumed_from"] is not None
    assert all(len(v["attempts"]) == 1 for v in result["variants"][:2])  # nothing ran again
    for v in result["variants"]:  # every frame is the one an uninterrupted bake writes
        ref = tmp_path / f"ref_{v['name']}"
        b = run_cli("bake", out / v["scene"], "--out", ref, "--threads", "1")
        assert b.returncode == 0, b.stderr
        mine, theirs = read_manifest(out / v["bake"]), read_manifest(ref)
        assert mine["completed"] == theirs["completed"] == list(range(1, 17))
        for f in range(1, 17):
            assert mine["frames"][str(f)]["state_sha256"] == theirs["frames"][str(f)]["state_sha256"], (v["name"], f)
