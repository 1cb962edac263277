"""The engine is Dask distributed, not a scheduler of ours: ``--scheduler local`` starts an embedded LocalCluster;
``tcp://HOST:PORT`` connects to a running ``dask scheduler`` and its ``dask worker`` processes. Each bake needs one
unit of the worker resource ``saucepan`` (RESOURCE), and every worker has one (a plugin gives it to the workers that
do not declare it), so two bakes never share a worker's cores; each bake's thread count is set (``--threads-per-bake``,
else the worker's own thread count).

:class:`Engine` is the client (and the LocalCluster it started); :class:`Recorder` writes the tasks' events and
results into wedge.json, the client alone. :mod:`.run` is a run. Workers need DIR at the same path (a shared
filesystem).
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Callable

from .. import __version__
from ..errors import InputError
from .record import PROBE, dask_versions, frames_done, save_result
from .task import WedgeError

#: The worker resource one bake takes; every worker has one unit, so it runs one bake at a time.
RESOURCE = "saucepan"


def _one_bake_per_worker_plugin():
    from distributed.diagnostics.plugin import WorkerPlugin

    class OneBakePerWorker(WorkerPlugin):
        """Gives every worker that does not declare the resource one unit of it (a plain ``dask worker ADDRESS``
        does not), so that it runs one bake at a time. Also applies to workers that join later."""

        name = "saucepan-one-bake-per-worker"
        idempotent = True

        async def setup(self, worker):
            if RESOURCE not in worker.state.total_resources:
                await worker.set_resources(**{RESOURCE: 1})

    return OneBakePerWorker()


def _probe_folder(path: str, token: str, dask_worker=None) -> dict:
    """Run on each worker: can it see the probe file @a path holding @a token, and which saucepan does it run."""
    import saucepan

    try:
        seen = Path(path).read_text(encoding="utf-8") == token
        why = "" if seen else "the probe file there holds something else"
    except OSError as e:
        seen, why = False, f"{e.strerror or e}"
    return {"sees": seen, "why": why, "host": socket.gethostname(), "saucepan": saucepan.__version__,
            "python": sys.executable, "nthreads": dask_worker.state.nthreads if dask_worker is not None else None,
            "resources": dict(dask_worker.state.total_resources) if dask_worker is not None else {}}


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


#: The local cluster's workers per core, at most: each worker bakes on at least one OpenMP thread, so more would
#: only wait for a core (and each costs memory and a Dask worker's threads).
MAX_WORKERS_PER_CORE = 4


def local_workers(workers: int | None, variants: int) -> int:
    """The workers of the embedded LocalCluster for a wedge of @a variants variants: @a workers (--workers; default
    one per core), no more than the variants (a worker without a variant would idle). InputError over
    MAX_WORKERS_PER_CORE per core."""
    cores = default_workers()
    if workers is not None and workers > MAX_WORKERS_PER_CORE * cores:
        raise InputError(f"--workers: at most {MAX_WORKERS_PER_CORE} per core, {MAX_WORKERS_PER_CORE * cores} on "
                         f"the {cores} core{'s' if cores != 1 else ''} of this machine, got {workers} (each worker "
                         "bakes on at least one thread; more would only wait for a core)")
    return max(1, min(workers or cores, variants))


class Engine:
    """A Dask client: on an embedded LocalCluster (``"local"``) or on the scheduler at ``tcp://HOST:PORT``."""

    def __init__(self, scheduler: str = "local", workers: int | None = None, threads_per_bake: int | None = None):
        self.scheduler = scheduler
        self.workers = workers
        self.threads_per_bake = threads_per_bake
        self.cluster = None
        self.client = None

    def __enter__(self) -> Engine:
        return self.open()

    def open(self) -> Engine:
        """Start the LocalCluster (``"local"``) or connect to the scheduler; the client."""
        import logging

        from distributed import Client, LocalCluster

        logging.getLogger("distributed").setLevel(logging.ERROR)
        if self.scheduler == "local":
            n = self.workers or default_workers()
            if self.threads_per_bake is None:
                self.threads_per_bake = max(1, default_workers() // n)
            # in-process workers (their tasks only wait for a bake subprocess), one task slot each
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=False,
                                        resources={RESOURCE: 1}, dashboard_address="127.0.0.1:0",
                                        memory_limit=0, silence_logs=logging.ERROR)
            self.client = Client(self.cluster, set_as_default=False)
        else:
            try:
                self.client = Client(self.scheduler, timeout="15s", set_as_default=False)
            except (OSError, TimeoutError) as e:
                raise InputError(f"--scheduler {self.scheduler}: cannot connect to a Dask scheduler there ({e}); "
                                 "start one with 'dask scheduler' and workers with 'dask worker ADDRESS'") from None
        self.client.register_plugin(_one_bake_per_worker_plugin())
        return self

    def __exit__(self, kind, *exc) -> None:
        self.close(fast=kind is not None and issubclass(kind, KeyboardInterrupt))

    def close(self, fast: bool = False) -> None:
        """Close the client, then the LocalCluster it started (once; best effort, the wedge's results are saved
        already). @a fast: a stop, which has 2 s in all, gives each a fraction of a second (the bakes have ended
        already; the in-process workers' threads end with the process)."""
        client, cluster, self.client, self.cluster = self.client, self.cluster, None, None
        for what in (client, cluster):
            if what is None:
                continue
            try:
                what.close(timeout=0.5 if fast else 10)
            except Exception:  # noqa: BLE001 - a close that fails or times out leaves nothing of ours behind
                pass

    @property
    def dashboard(self) -> str | None:
        try:
            link = self.client.dashboard_link
        except (AttributeError, KeyError):
            return None
        return link or None

    def describe(self) -> dict:
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        return {"scheduler": self.scheduler, "address": info.get("address"), "dashboard": self.dashboard,
                "workers": [{"address": a, "name": str(w.get("name")), "nthreads": w.get("nthreads"),
                             "host": w.get("host")} for a, w in workers.items()],
                "threads_per_bake": self.threads_per_bake, "resource": RESOURCE, **dask_versions()}

    def check_folder(self, out: Path) -> dict:
        """Every worker present must see @a out at the same path (a probe file with a random token) and run this
        saucepan; otherwise WedgeError naming the worker. Returns each worker's answer."""
        token = uuid.uuid4().hex
        probe = out / f"{PROBE}{token[:12]}"
        try:
            probe.write_text(token, encoding="utf-8")
        except OSError as e:
            raise InputError(f"--out {out}: cannot write in this folder ({e.strerror or e})") from None
        try:
            answers = self.client.run(_probe_folder, str(probe), token, on_error="return")
        finally:
            probe.unlink(missing_ok=True)
        for addr, a in answers.items():
            if isinstance(a, BaseException):
                raise WedgeError(f"worker {addr} cannot run saucepan's wedge task ({type(a).__name__}: {a}); install "
                                 f"saucepan {__version__} in the workers' Python (docs/wedge.md)")
            if not a["sees"]:
                raise WedgeError(f"--out {out}: worker {addr} (host {a['host']}) cannot see this folder ({a['why']}): "
                                 "every worker needs the wedge folder at the same path, on a shared filesystem "
                                 "(docs/wedge.md, 'Shared folder'); nothing was baked")
            if a["saucepan"] != __version__:
                raise WedgeError(f"worker {addr} (host {a['host']}) runs saucepan {a['saucepan']} ({a['python']}), "
                                 f"this is {__version__}: the variants must bake with the same saucepan")
        return answers


class Recorder:
    """The client's side of a run: Dask events and task results into wedge.json (one writer, under a lock) and
    progress lines."""

    #: Frame events rewrite wedge.json at most this often [s] (a wedge of 1000 variants has a large record);
    #: every other event, and every result, rewrites it at once.
    SAVE_EVERY_S = 2.0

    def __init__(self, out: Path, result: dict, log: Callable[[str], None]):
        self.out, self.result, self.log = out, result, log
        self.lock = threading.Lock()
        self.saved = 0.0
        self.run = len(result.get("runs") or []) - 1  # this run's index in wedge.json's runs
        #: The variants whose task's result this run has recorded: later events of theirs (which travel apart from
        #: the results, or come from a task Dask ran again) change nothing, so a finished variant stays finished.
        self.closed: set[int] = set()
        #: A stop prints its one line only: no line per variant then.
        self.quiet = False

    def _retries(self, rec: dict) -> int:
        """The attempts of this run beyond the first (those of earlier runs, continued by --resume, are not
        retries)."""
        return max(0, sum(1 for a in rec["attempts"] if a.get("run") == self.run) - 1)

    def _attempt(self, rec: dict, aid: str) -> dict:
        for a in rec["attempts"]:
            if a.get("id") == aid:
                return a
        a = {"id": aid, "outcome": "running"}
        rec["attempts"].append(a)
        return a

    def save(self) -> None:
        with self.lock:
            save_result(self.out, self.result)

    def event(self, ev) -> None:
        _, msg = ev
        try:
            self._event(msg)
        except Exception as e:  # a handler must not raise into Dask's event loop; the record stays as it was
            self.log(f"wedge: could not record an event ({type(e).__name__}: {e})")

    def _event(self, msg: dict) -> None:
        with self.lock:
            if int(msg["variant"]) in self.closed:
                return
            rec = self.result["variants"][int(msg["variant"])]
            kind = msg.get("kind")
            if kind == "start":
                for a in rec["attempts"]:
                    if a.get("outcome") == "running":
                        a["outcome"] = "lost"  # its worker died or left while it baked
                        a["error"] = f"worker {a.get('worker')} went away while it baked; retried"
                a = self._attempt(rec, msg["attempt"])
                a.update(worker=msg.get("worker"), host=msg.get("host"), threads=msg.get("threads"),
                         started=msg.get("time"), run=self.run)
                rec["retries"] = self._retries(rec)
                rec["status"] = "baking"
                rec["started"] = rec["started"] or msg.get("time")
                line = f"{rec['name']}: baking on {msg.get('worker')} ({msg.get('threads')} threads)"
                if rec["retries"]:
                    line += f", attempt {rec['retries'] + 1}"
            elif kind == "bake":
                a = self._attempt(rec, msg["attempt"])
                a["resumed_from"] = msg.get("resumed_from")
                rec["frames"] = [msg.get("first"), msg.get("last")]
                line = None if msg.get("resumed_from") is None else \
                    f"{rec['name']}: resumed from the checkpoint of frame {msg['resumed_from']}"
            elif kind == "frame":
                rec["frames_done"] = rec.get("frames_done", 0) + 1
                a = self._attempt(rec, msg["attempt"])
                a["frames_seen"] = a.get("frames_seen", 0) + 1
                sec = msg.get("seconds")
                line = (f"{rec['name']}: frame {msg.get('frame')} ({msg.get('index')}/{msg.get('total')}), "
                        f"{msg.get('particles'):,} particles, {sec:.2f} s" if sec is not None else
                        f"{rec['name']}: frame {msg.get('frame')}")
            elif kind == "rescheduled":
                a = self._attempt(rec, msg["attempt"])
                a["outcome"] = "lost"
                a["error"] = "the bake was stopped by a signal on its worker (shutting down); retried elsewhere"
                line = f"{rec['name']}: stopped on its worker, retried elsewhere"
            else:
                line = None
            if kind != "frame" or time.monotonic() - self.saved > self.SAVE_EVERY_S:
                save_result(self.out, self.result)
                self.saved = time.monotonic()
        if line and not self.quiet:
            self.log(line)

    def finish(self, index: int, attempt: dict | None, error: str | None, save: bool = True) -> None:
        """Record the result of variant @a index's task: its attempt, or the @a error that ended it; wedge.json
        saved unless @a save is False (a stop records many, then saves once)."""
        with self.lock:
            self.closed.add(index)
            rec = self.result["variants"][index]
            if attempt is not None:
                a = self._attempt(rec, attempt["id"])
                a.update(attempt, run=self.run)
                for other in rec["attempts"]:
                    if other is not a and other.get("outcome") == "running":
                        other["outcome"] = "lost"
                        other["error"] = f"worker {other.get('worker')} went away while it baked; retried"
                rec["status"] = {"done": "done", "cancelled": "cancelled"}.get(attempt["outcome"], "failed")
                rec["error"] = attempt.get("error")
            else:
                for other in rec["attempts"]:
                    if other.get("outcome") == "running":
                        other["outcome"] = "lost"
                rec["status"] = "failed"
                rec["error"] = error
            rec["retries"] = self._retries(rec)
            rec["finished"] = time.time()
            if rec.get("started"):
                rec["wall_s"] = rec["finished"] - rec["started"]
            rec["frames_done"] = len(frames_done(self.out / rec["bake"]))
            if save:
                save_result(self.out, self.result)
            status, err = rec["status"], rec["error"]
            name, retries = rec["name"], rec["retries"]
        if self.quiet:
            return
        extra = f" after {retries} retr{'y' if retries == 1 else 'ies'}" if retries else ""
        if status == "cancelled" and err and err.startswith("cancelled"):
            self.log(f"{name}: {err}")  # the bake's own words: which frames are intact
        else:
            self.log(f"{name}: {status}{extra}" + (f": {err}" if err and status != "done" else ""))

    def cancel(self, index: int) -> None:
        """Variant @a index did not finish before a stop: cancelled, its attempt still running too (its bake was
        told to stop and checkpoints its last finished frame; its frames stand)."""
        with self.lock:
            self.closed.add(index)
            rec = self.result["variants"][index]
            for a in rec["attempts"]:
                if a.get("outcome") == "running":
                    a.update(outcome="cancelled", finished=time.time(),
                             error="the wedge was stopped; the bake's finished frames and checkpoints are intact")
            rec["status"] = "cancelled"
            rec["error"] = "the wedge was stopped before this variant finished; --resume continues it"
            rec["finished"] = time.time()
            rec["frames_done"] = len(frames_done(self.out / rec["bake"]))
