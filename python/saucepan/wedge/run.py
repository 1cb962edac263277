"""A wedge's run, :func:`run_wedge`: the folder checked and prepared (:mod:`.record`), every worker checked to see it,
wedge.json written first (so whatever the run leaves is listed there), then one task (:func:`.task.bake_variant`) per
variant, their events and results written into wedge.json by the client alone (:class:`.engine.Recorder`).

A stop (SIGINT, or SIGTERM, which the command line turns into KeyboardInterrupt) is bounded: the bakes are told to
stop (each checkpoints its last finished frame), those of this process's LocalCluster that are not gone after
STOP_BAKES_S are killed (their finished frames and checkpoints stand, as after any kill), the variants that did not
finish and wedge.json are marked "cancelled", Dask is closed, and :class:`WedgeStopped` carries the one line to print,
all within STOP_TOTAL_S of the signal. A bake on a remote worker that has not stopped by then finishes its own stop
there (its contract: SIGTERM checkpoints and exits).
"""

from __future__ import annotations

import logging
import signal
import threading
import time
import uuid
from pathlib import Path
from typing import Callable

from ..errors import USER_ERRORS, InputError, SaucepanError
from .compare import compare
from .engine import RESOURCE, Engine, Recorder, local_workers
from .record import CANCEL, VARIANTS, frames_done, new_result, prepare_folder, read_result, resolve_out, \
    save_result, write_variants
from .spec import Wedge
from .task import bake_variant, stop_local_bakes

#: After a stop signal, the bakes get this long [s] to checkpoint and exit before those of the LocalCluster are
#: killed (a bake's own stop takes about 1.3 s at 778k particles; a wedge's variants are usually smaller) ...
STOP_BAKES_S = 1.0
#: ... and the whole stop this long [s]: the outcome recorded, Dask closed, the line printed (the promise is 2 s).
STOP_TOTAL_S = 1.7


class WedgeStopped(KeyboardInterrupt):
    """A wedge stopped by SIGINT or SIGTERM, its bakes ended and wedge.json marked; ``str()`` is the one line that
    says what stopped, what is intact and how to continue."""


def _make_folder(out: Path) -> bool:
    """Create @a out if it is not there and check that files can be written in it; whether it was created.
    InputError naming the folder (inside /proc, read-only, a symlink loop, a path through a file)."""
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".saucepan-wedge-write-{uuid.uuid4().hex[:12]}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        if created:
            _remove_empty(out)
        raise InputError(f"--out {out}: cannot write a wedge folder there ({e.strerror or e}); give a folder you "
                         "can write") from None
    return created


def _remove_empty(out: Path) -> None:
    try:
        out.rmdir()
    except OSError:
        pass


def _ignore_stops() -> dict:
    """While a stop cleans up (bounded), a second Ctrl-C or SIGTERM must not cut it short; the handlers replaced."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}


def run_wedge(wedge: Wedge, out: str | Path, scheduler: str = "local", workers: int | None = None,
              threads_per_bake: int | None = None, resume: bool = False, overwrite: bool = False,
              log: Callable[[str], None] = lambda s: None, compare_after: bool = True) -> dict:
    """Bake every variant of @a wedge into @a out on Dask; returns wedge.json as written. WedgeStopped after a
    stop (SIGINT, SIGTERM)."""
    t_begin = time.time()
    out = resolve_out(out)
    if scheduler == "local":
        workers = local_workers(workers, len(wedge.variants))
    old = prepare_folder(wedge, out, resume, overwrite)
    created = _make_folder(out)
    state = _State(out, log)
    engine = state.engine = Engine(scheduler, workers, threads_per_bake)
    try:
        engine.open()
        engine.check_folder(out)
        result = _start(wedge, out, old, engine, state, t_begin, log)
        _bake(wedge, out, resume, engine, state, log)
        _finish(state, t_begin)
        engine.close()
        if compare_after and any(r["frames_done"] for r in result["variants"]):
            try:
                compare(out, log=log)
            except USER_ERRORS as e:  # the bakes stand; say why there is no comparison
                log(f"compare: not drawn: {e}")
    except KeyboardInterrupt:  # Dask is closed by the stop, after its bakes are ended and recorded
        raise WedgeStopped(_stop(wedge, state, created)) from None
    except BaseException:
        engine.close()
        if created and state.rec is None:  # refused before anything was written: leave no empty folder behind
            _remove_empty(out)
        raise
    return read_result(out)


def _finish(state: _State, t_begin: float) -> None:
    """Every task has its result: the run's status (done, failed, partial) into wedge.json."""
    rec = state.rec
    with rec.lock:
        states = [r["status"] for r in rec.result["variants"]]
        rec.result["status"] = "done" if all(s == "done" for s in states) else \
            "failed" if "failed" in states else "partial"
        state.run["finished"] = time.time()
        state.run["wall_s"] = state.run["finished"] - t_begin
        save_result(state.out, rec.result)
        state.finished = True


class _State:
    """What a stop needs of a run, as far as it got: the engine, wedge.json's recorder, this run's entry, the tasks
    (future: variant) whose result is not recorded yet, the stop request file."""

    def __init__(self, out: Path, log):
        self.out, self.log = out, log
        self.engine: Engine | None = None
        self.rec: Recorder | None = None
        self.run: dict | None = None
        self.futures: dict = {}
        self.cancel = out / CANCEL
        self.finished = False  # every bake ended and wedge.json says how (a stop then only closes Dask)


def _start(wedge: Wedge, out: Path, old: dict | None, engine: Engine, state: _State, t_begin: float, log) -> dict:
    """wedge.json of this run, saved before anything else is written (it lists every file the run may write),
    then the variant files."""
    result = new_result(wedge, out, old)
    info = engine.describe()
    result["engine"] = info
    result["status"] = "running"
    state.run = {"started": t_begin, "engine": engine.scheduler, "workers": len(info["workers"]),
                 "threads_per_bake": engine.threads_per_bake}
    result["runs"].append(state.run)
    state.rec = Recorder(out, result, log)
    state.rec.save()
    write_variants(wedge, out)
    where = "an embedded LocalCluster" if engine.scheduler == "local" else f"the Dask scheduler at {engine.scheduler}"
    tpb = engine.threads_per_bake
    log(f"wedge '{wedge.name}': {len(wedge.variants)} variants into {out}, on {where} with "
        f"{len(info['workers'])} worker(s), one bake per worker, "
        f"{tpb if tpb else 'each worker its own number of'} thread(s) per bake")
    log(f"dask dashboard: {engine.dashboard}" if engine.dashboard else "dask dashboard: none")
    return result


def _bake(wedge: Wedge, out: Path, resume: bool, engine: Engine, state: _State, log) -> None:
    """One task per variant still to bake, each result recorded as it comes."""
    from distributed import as_completed

    rec, result = state.rec, state.rec.result
    topic = f"saucepan-wedge-{uuid.uuid4().hex[:12]}"
    state.cancel.unlink(missing_ok=True)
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
    for v in todo:
        job = {"index": v.index, "name": v.name, "scene": str(out / VARIANTS / f"{v.name}.json"),
               "out": str(out / v.name), "frames": list(wedge.frames) if wedge.frames else None,
               "threads": engine.threads_per_bake, "topic": topic, "cancel": str(state.cancel)}
        f = engine.client.submit(bake_variant, job, key=f"saucepan-bake-{topic[-12:]}-{v.name}",
                                 resources={RESOURCE: 1}, pure=False, priority=-v.index)
        state.futures[f] = v
    for f in as_completed(list(state.futures), loop=engine.client.loop):
        v = state.futures[f]
        try:
            rec.finish(v.index, f.result(), None)
        except Exception as e:  # the task failed: a WedgeError of ours, or Dask's KilledWorker
            rec.finish(v.index, None, _task_error(e))
        # let Dask forget the result: were the worker holding it to die later, the scheduler would run the task
        # again (a "lost" key), and that second run, which nothing waits for, would leave the variant "baking"
        del state.futures[f]
        f.release()
    engine.client.unsubscribe_topic(topic)


def _stop(wedge: Wedge, state: _State, created: bool) -> str:
    """The bounded stop after KeyboardInterrupt (see the module's docstring); the line that says what happened."""
    t0 = time.monotonic()
    previous = _ignore_stops()
    quiet = logging.root.manager.disable
    logging.disable(logging.CRITICAL)  # Dask logs the tasks it drops as it closes: the stop's line is the only one
    try:
        return _stop_within(wedge, state, created, t0)
    finally:
        logging.disable(quiet)
        for s, h in previous.items():
            signal.signal(s, h)


def _stop_within(wedge: Wedge, state: _State, created: bool, t0: float) -> str:
    out, rec = state.out, state.rec
    killed = 0
    if state.finished:  # stopped while Dask closed or the comparison was drawn: the bakes are all recorded
        if state.engine is not None:
            _close_within(state.engine, max(0.1, STOP_TOTAL_S - (time.monotonic() - t0)))
        states = [r["status"] for r in rec.result["variants"]]
        return (f"wedge '{wedge.name}' stopped after its bakes had ended ({states.count('done')} of {len(states)} "
                f"variants done, as {out / 'wedge.json'} says); the comparison may be missing: saucepan wedge compare "
                f"{out} draws it")
    if rec is not None:
        try:
            state.cancel.write_text("cancelled\n", encoding="utf-8")  # every task: start no bake, stop yours
        except OSError:
            pass
        if state.engine is not None and state.engine.scheduler == "local":
            killed = stop_local_bakes(state.cancel, max(0.0, STOP_BAKES_S - (time.monotonic() - t0)))
        rec.quiet = True
        _collect(state, t0 + STOP_BAKES_S + 0.3)
        with rec.lock:
            for r in rec.result["variants"]:
                if r["status"] in ("pending", "baking"):
                    r["status"] = "cancelled"
            rec.result["status"] = "cancelled"
            if state.run is not None:
                state.run["finished"] = time.time()
                state.run["stopped"] = True
            save_result(out, rec.result)
    if state.engine is not None:
        _close_within(state.engine, max(0.1, STOP_TOTAL_S - (time.monotonic() - t0)))
    state.cancel.unlink(missing_ok=True)
    if rec is None:
        if created:
            _remove_empty(out)
        return (f"wedge '{wedge.name}' stopped before any bake began; nothing was written"
                + ("" if created else f" ({out} is as it was)"))
    states = [r["status"] for r in rec.result["variants"]]
    done = states.count("done")
    frames = sum(r["frames_done"] or 0 for r in rec.result["variants"] if r["status"] != "done")
    why = f"; {killed} bake{'s' if killed != 1 else ''} that had not stopped after {STOP_BAKES_S:g} s killed" \
        if killed else ""
    return (f"wedge '{wedge.name}' stopped: {done} of {len(states)} variants done, {len(states) - done} cancelled "
            f"with {frames} finished frame{'s' if frames != 1 else ''} kept (each bake keeps its frames and "
            f"checkpoints{why}); {out / 'wedge.json'} says cancelled; the same command with --resume continues")


def _collect(state: _State, deadline: float) -> None:
    """Record the results of the tasks that end by @a deadline (a time.monotonic()): the bakes that were running
    (told to stop), and the tasks that found the stop request before they began; every other variant cancelled.
    The results come in one gather, bounded too: a stop of 2000 variants must not wait for each in turn."""
    rec, futures = state.rec, state.futures
    baking = [f for f, v in futures.items() if rec.result["variants"][v.index]["status"] == "baking"]
    while time.monotonic() < deadline and not all(f.done() for f in baking):
        time.sleep(0.02)
    done = [f for f in futures if f.status == "finished"]
    got: list = []

    def gather():
        got.extend(state.engine.client.gather(done, errors="skip"))

    if done:
        t = threading.Thread(target=gather, name="saucepan-wedge-gather", daemon=True)
        t.start()
        t.join(max(0.05, deadline + 0.2 - time.monotonic()))
    results = dict(zip(done, got)) if len(got) == len(done) else {}
    for f, v in futures.items():
        if f in results:
            rec.finish(v.index, results[f], None, save=False)
        else:
            rec.cancel(v.index)


def _close_within(engine: Engine, seconds: float) -> None:
    """Close Dask, waiting at most @a seconds [s]: a LocalCluster whose closing hangs is left to end with the
    process (its workers are threads of it, their bakes ended already)."""
    t = threading.Thread(target=engine.close, kwargs={"fast": True}, name="saucepan-wedge-close", daemon=True)
    t.start()
    t.join(seconds)


def _task_error(e: BaseException) -> str:
    name = type(e).__name__
    if name == "KilledWorker":
        return (f"Dask gave up on it: every worker that ran it died ({e}); the finished frames are intact, "
                "--resume continues")
    return str(e) if isinstance(e, SaucepanError) else f"{name}: {e}"

