"""A wedge's task, on a Dask worker: :func:`bake_variant` runs ``saucepan bake`` in a subprocess (:mod:`.child`), so a
crash kills the task, not the worker. The subprocess dies with its worker (PR_SET_PDEATHSIG: SIGTERM, which
checkpoints the last finished frame), and a lock file in the bake folder keeps a retry from baking beside a bake still
stopping. When a worker dies, Dask runs the task again on another one, and ``--resume`` continues from the
checkpoint.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

from ..errors import SaucepanError
from .record import LOCK, LOG

#: A task waits at most this long [s] for a bake folder's lock (a bake of a dead worker still checkpointing).
LOCK_WAIT_S = 120.0
#: A cancelled bake gets this long [s] to checkpoint and stop after SIGTERM before it is killed.
STOP_WAIT_S = 60.0
#: The module a task runs as its bake subprocess: ``python -m saucepan.wedge.child PPID bake ...``.
CHILD = "saucepan.wedge.child"
#: How often [s] a task looks for the wedge's stop request (DIR/.wedge-cancel) while its bake runs.
POLL_S = 0.2

#: The bake subprocesses of the tasks running in this process, by pid: (the process, the wedge's stop request
#: file). On the embedded LocalCluster the workers are threads of the command's own process, so its stop ends
#: them itself (stop_local_bakes), within its 2 s, rather than waiting for each task to notice.
_BAKES: dict[int, tuple[subprocess.Popen, str | None]] = {}
_BAKES_LOCK = threading.Lock()


class WedgeError(SaucepanError):
    """A wedge could not run as asked (a worker that cannot see the folder, a bake folder still locked)."""


class _StoppedBeforeStart(Exception):
    """The wedge's stop request came before this task started its bake: it starts none."""


def stop_local_bakes(cancel: str | Path, wait_s: float) -> int:
    """End the bakes of this process's tasks for the wedge whose stop request is @a cancel (a file that exists
    already, so no task starts another): SIGTERM (each checkpoints its last finished frame and exits 130), wait up
    to @a wait_s [s] for them, then SIGKILL those still going (their finished frames and checkpoints stand, as after
    any kill). Returns how many were killed."""
    with _BAKES_LOCK:
        procs = [p for p, c in _BAKES.values() if c == str(cancel)]
    for p in procs:
        try:
            p.terminate()
        except OSError:
            pass
    deadline = time.monotonic() + wait_s
    killed = 0
    for p in procs:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            killed += 1
    for p in procs:
        try:
            p.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            pass
    return killed


def _not_started(attempt: dict) -> dict:
    attempt.update(finished=time.time(), seconds=0.0, outcome="cancelled", returncode=None, resumed_from=None,
                   frames_written=[], error="the wedge was stopped before this variant began")
    return attempt


def _take_lock(path: Path, timeout: float, cancel: Path | None = None) -> int | None:
    """An exclusive flock on @a path (its descriptor); waits up to @a timeout [s] for a bake still stopping (one of
    a worker that died, still checkpointing); None if the wedge's stop request @a cancel appears meanwhile."""
    import fcntl

    fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
    t0 = time.monotonic()
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if cancel is not None and cancel.exists():
                os.close(fd)
                return None
            if time.monotonic() - t0 > timeout:
                os.close(fd)
                raise WedgeError(f"{path.parent}: another process still bakes into this folder ({path.name} is "
                                 f"locked after {timeout:g} s); stop it or wait, then --resume") from None
            time.sleep(0.2)


def _task_state() -> str | None:
    """The worker's state of the task running in this thread ("executing", or "cancelled" once the client let it
    go), or None outside a worker."""
    try:
        from distributed import get_worker
        from distributed.worker import thread_state

        ts = get_worker().state.tasks.get(getattr(thread_state, "key", None))
        return ts.state if ts is not None else None
    except (ImportError, ValueError, AttributeError):
        return None


def bake_variant(job: dict) -> dict:
    """Bake one variant (a Dask task): ``saucepan bake VARIANT --out DIR/NNN --frames A:B --resume --threads M`` in a
    subprocess, with the bake's progress sent to the client as Dask events (topic ``job["topic"]``). Returns the
    attempt's record. A worker that cannot see the folder raises WedgeError; a bake stopped by a signal that was
    not a cancel (the worker is shutting down) asks Dask to run the task elsewhere (Reschedule)."""
    from distributed import Reschedule, get_worker

    worker = get_worker()
    scene, out = Path(job["scene"]), Path(job["out"])
    attempt = {"id": uuid.uuid4().hex[:12], "worker": worker.address, "host": socket.gethostname(),
               "threads": int(job.get("threads") or worker.state.nthreads or 1), "started": time.time()}

    def emit(kind: str, **fields) -> None:
        worker.log_event(job["topic"], {"kind": kind, "variant": job["index"], "attempt": attempt["id"], **fields})

    if not scene.is_file():
        raise WedgeError(f"worker {worker.address} on {attempt['host']} cannot see {scene}: every worker needs the "
                         "wedge folder at the same path, on a shared filesystem (docs/wedge.md)")
    cancel_file = Path(job["cancel"]) if job.get("cancel") else None
    if cancel_file is not None and cancel_file.exists():  # the wedge was stopped before this bake began
        return _not_started(attempt)
    emit("start", worker=attempt["worker"], host=attempt["host"], threads=attempt["threads"],
         time=attempt["started"])
    out.mkdir(exist_ok=True)
    lock = _take_lock(out / LOCK, float(job.get("lock_wait_s", LOCK_WAIT_S)), cancel_file)
    if lock is None:
        return _not_started(attempt)
    read_fd, write_fd = os.pipe()
    bake = ["bake", str(scene), "--out", str(out), "--resume", "--threads", str(attempt["threads"]),
            "--progress-json", str(write_fd)]
    if job.get("frames"):
        bake += ["--frames", f"{job['frames'][0]}:{job['frames'][1]}"]
    cmd = [sys.executable, "-m", CHILD, str(os.getpid()), *bake]
    env = dict(os.environ, SAUCEPAN_PROGRESS="lines")
    cancelled = False
    events: list[dict] = []
    proc = None
    try:
        # never through a link (a wedge writes only in its own folder; the run refused one already)
        with open(os.open(out / LOG, os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644),
                  "ab") as log:
            log.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} attempt {attempt['id']} on {worker.address} "
                      f"({attempt['host']}): {' '.join(bake)}\n".encode())
            log.flush()
            with _BAKES_LOCK:  # a stop request written before this is seen here, one written after ends it
                if cancel_file is not None and cancel_file.exists():
                    raise _StoppedBeforeStart()
                proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log, env=env,
                                        pass_fds=(write_fd, lock))
                _BAKES[proc.pid] = (proc, job.get("cancel"))
        os.close(write_fd)
        write_fd = -1
        attempt["pid"] = proc.pid

        def read_progress():
            with os.fdopen(read_fd, encoding="utf-8", errors="replace") as f:
                for line in f:
                    try:
                        e = json.loads(line)
                    except ValueError:
                        continue
                    events.append(e)
                    if e.get("event") == "start":
                        emit("bake", resumed_from=e.get("resumed_from"), total=e.get("total"),
                             first=e.get("first"), last=e.get("last"), pid=proc.pid)
                    elif e.get("event") == "frame" and e.get("written"):
                        emit("frame", frame=e.get("frame"), index=e.get("index"), total=e.get("total"),
                             seconds=e.get("seconds"), particles=e.get("particles"), time=time.time())

        reader = threading.Thread(target=read_progress, name="saucepan-wedge-progress", daemon=True)
        reader.start()
        while True:
            try:
                rc = proc.wait(timeout=POLL_S)
                break
            except subprocess.TimeoutExpired:
                pass
            if not cancelled and ((cancel_file is not None and cancel_file.exists()) or _task_state() == "cancelled"):
                cancelled = True
                proc.terminate()  # the bake checkpoints its last finished frame and exits 130
                try:
                    rc = proc.wait(timeout=STOP_WAIT_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    rc = proc.wait()
                break
        # ended by the wedge's own stop (stop_local_bakes) before this loop saw the request: cancelled, not lost
        cancelled = cancelled or (cancel_file is not None and cancel_file.exists())
        reader.join(timeout=10)
    except _StoppedBeforeStart:
        os.close(read_fd)
        return _not_started(attempt)
    finally:
        if proc is not None:
            with _BAKES_LOCK:
                _BAKES.pop(proc.pid, None)
        if write_fd >= 0:
            os.close(write_fd)
        os.close(lock)
    start = next((e for e in events if e.get("event") == "start"), {})
    end = next((e for e in reversed(events) if e.get("event") in ("finished", "error")), {})
    attempt.update(finished=time.time(), returncode=rc, resumed_from=start.get("resumed_from"),
                   frames_written=[e["frame"] for e in events if e.get("event") == "frame" and e.get("written")],
                   error=end.get("message") if end.get("event") == "error" else None)
    attempt["seconds"] = attempt["finished"] - attempt["started"]
    if rc == 0:
        attempt["outcome"] = "done"
    elif cancelled:
        attempt["outcome"] = "cancelled"
    elif rc == 130:  # stopped by a signal we did not send: the worker is going away; run it elsewhere
        emit("rescheduled", returncode=rc)
        raise Reschedule()
    else:
        attempt["outcome"] = "failed"
        if rc < 0:
            try:
                name = signal.Signals(-rc).name
            except ValueError:
                name = f"signal {-rc}"
            attempt["error"] = (f"the bake process was killed by {name}"
                                + (f" after: {attempt['error']}" if attempt["error"] else "")
                                + f"; its output is in {out / LOG}")
        elif not attempt["error"]:
            attempt["error"] = f"saucepan bake exited with status {rc}; its output is in {out / LOG}"
    return attempt
