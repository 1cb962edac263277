"""The engine is Dask distributed, not a scheduler of ours: ``--scheduler local`` starts an embedded LocalCluster;
``tcp://HOST:PORT`` connects to a running ``dask scheduler`` and its ``dask worker`` processes. Each bake needs one
unit of the worker resource ``saucepan`` (RESOURCE), and every worker has one (a plugin gives it to the workers that
do not declare it), so two bakes never share a worker's cores; each bake's thread count is set (``--threads-per-bake``,
else the worker's own thread count).

:func:`run_wedge` is a run: the folder checked and prepared (:mod:`.record`), every worker checked to see it, one task
(:func:`.task.bake_variant`) per variant, and the tasks' events and results written into wedge.json by the client
alone (:class:`_Recorder`). Workers need DIR at the same path (a shared filesystem).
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
from ..errors import USER_ERRORS, InputError, SaucepanError
from .compare import compare
from .record import CANCEL, VARIANTS, dask_versions, frames_done, new_result, prepare_folder, read_result, \
    save_result, write_variants
from .spec import Wedge
from .task import STOP_WAIT_S, WedgeError, bake_variant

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
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class Engine:
    """A Dask client: on an embedded LocalCluster (``"local"``) or on the scheduler at ``tcp://HOST:PORT``."""

    def __init__(self, scheduler: str = "local", workers: int | None = None, threads_per_bake: int | None = None):
        self.scheduler = scheduler
        self.workers = workers
        self.threads_per_bake = threads_per_bake
        self.cluster = None
        self.client = None

    def __enter__(self) -> Engine:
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

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            try:
                self.client.close(timeout=10)
            except Exception:  # closing is best effort: the wedge's results are saved already
                pass
        if self.cluster is not None:
            try:
                self.cluster.close(timeout=10)
            except Exception:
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
        probe = out / f".saucepan-wedge-probe-{token[:12]}"
        probe.write_text(token, encoding="utf-8")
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


class _Recorder:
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
        if line:
            self.log(line)

    def finish(self, index: int, attempt: dict | None, error: str | None) -> None:
        with self.lock:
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
            save_result(self.out, self.result)
            status, err = rec["status"], rec["error"]
            name, retries = rec["name"], rec["retries"]
        extra = f" after {retries} retr{'y' if retries == 1 else 'ies'}" if retries else ""
        if status == "cancelled" and err and err.startswith("cancelled"):
            self.log(f"{name}: {err}")  # the bake's own words: which frames are intact
        else:
            self.log(f"{name}: {status}{extra}" + (f": {err}" if err and status != "done" else ""))


def run_wedge(wedge: Wedge, out: str | Path, scheduler: str = "local", workers: int | None = None,
              threads_per_bake: int | None = None, resume: bool = False, overwrite: bool = False,
              log: Callable[[str], None] = lambda s: None, compare_after: bool = True) -> dict:
    """Bake every variant of @a wedge into @a out on Dask; returns wedge.json as written."""
    out = Path(out).resolve()
    old = prepare_folder(wedge, out, resume, overwrite)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    t_begin = time.time()
    try:
        with Engine(scheduler, workers, threads_per_bake) as engine:
            engine.check_folder(out)
            created = False
            write_variants(wedge, out)
            result = new_result(wedge, out, old)
            info = engine.describe()
            result["engine"] = info
            result["status"] = "running"
            run = {"started": t_begin, "engine": scheduler, "workers": len(info["workers"]),
                   "threads_per_bake": engine.threads_per_bake}
            result["runs"].append(run)
            rec = _Recorder(out, result, log)
            rec.save()
            where = "an embedded LocalCluster" if scheduler == "local" else f"the Dask scheduler at {scheduler}"
            tpb = engine.threads_per_bake
            log(f"wedge '{wedge.name}': {len(wedge.variants)} variants into {out}, on {where} with "
                f"{len(info['workers'])} worker(s), one bake per worker, "
                f"{tpb if tpb else 'each worker its own number of'} thread(s) per bake")
            log(f"dask dashboard: {engine.dashboard}" if engine.dashboard else "dask dashboard: none")
            topic = f"saucepan-wedge-{uuid.uuid4().hex[:12]}"
            cancel = out / CANCEL
            cancel.unlink(missing_ok=True)
            engine.client.subscribe_topic(topic, rec.event)
            todo = []
            for v, r in zip(wedge.variants, result["variants"]):
                done = set(frames_done(out / v.name))
                first, last = wedge.frames or v.frame_range
                r["frames"] = [first, last]
                if resume and done >= set(range(first, last + 1)):
                    r["status"] = "done"
                    r["frames_done"] = len(done)
                    log(f"{v.name}: frames {first}-{last} are baked already")
                    continue
                todo.append(v)
            rec.save()
            futures = {}
            from distributed import as_completed

            for v in todo:
                job = {"index": v.index, "name": v.name, "scene": str(out / VARIANTS / f"{v.name}.json"),
                       "out": str(out / v.name), "frames": list(wedge.frames) if wedge.frames else None,
                       "threads": tpb, "topic": topic, "cancel": str(cancel)}
                f = engine.client.submit(bake_variant, job, key=f"saucepan-bake-{topic[-12:]}-{v.name}",
                                         resources={RESOURCE: 1}, pure=False, priority=-v.index)
                futures[f] = v
            finished = set()
            try:
                for f in as_completed(list(futures), loop=engine.client.loop):
                    v = futures[f]
                    try:
                        rec.finish(v.index, f.result(), None)
                    except Exception as e:  # the task failed: a WedgeError of ours, or Dask's KilledWorker
                        rec.finish(v.index, None, _task_error(e))
                    finished.add(f)
            except KeyboardInterrupt:
                log("wedge: stopping: each bake checkpoints its last finished frame; --resume continues")
                cancel.write_text("cancelled\n", encoding="utf-8")
                deadline = time.time() + STOP_WAIT_S + 10
                for f, v in futures.items():
                    if f in finished:
                        continue
                    try:
                        rec.finish(v.index, f.result(timeout=max(1.0, deadline - time.time())), None)
                    except Exception as e:
                        rec.finish(v.index, None, f"stopped: {_task_error(e)}")
                        result["variants"][v.index]["status"] = "cancelled"
                with rec.lock:
                    result["status"] = "cancelled"
                    run["finished"] = time.time()
                    save_result(out, result)
                raise
            finally:
                cancel.unlink(missing_ok=True)
            time.sleep(0.5)  # the last events of the tasks (they travel apart from the results)
            engine.client.unsubscribe_topic(topic)
    except BaseException:
        if created:  # refused before anything was written: leave no empty folder behind
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    with rec.lock:
        states = [r["status"] for r in result["variants"]]
        result["status"] = "done" if all(s == "done" for s in states) else "failed" if "failed" in states else "partial"
        run["finished"] = time.time()
        run["wall_s"] = run["finished"] - t_begin
        save_result(out, result)
    if compare_after and any(r["frames_done"] for r in result["variants"]):
        try:
            compare(out, log=log)
        except USER_ERRORS as e:  # the bakes stand; say why there is no comparison
            log(f"compare: not drawn: {e}")
    return read_result(out)


def _task_error(e: BaseException) -> str:
    name = type(e).__name__
    if name == "KilledWorker":
        return (f"Dask gave up on it: every worker that ran it died ({e}); the finished frames are intact, "
                "--resume continues")
    return str(e) if isinstance(e, SaucepanError) else f"{name}: {e}"
