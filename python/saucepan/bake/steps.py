"""How a bake stops: every long step runs in a worker thread, so the main thread takes SIGINT and SIGTERM at once,
and the stop reaches the step through a ``_core.CancelToken`` (and the solver's own cancel flag).

A C++ call releases the GIL, but a signal's Python handler runs only on the main thread, between bytecodes: a bake
that ran its steps on the main thread would not see Ctrl-C until a substep or a surface ended. docs/scenes.md,
"Stopping a bake", gives the measured stop times.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Callable

from .. import _core
from ..signals import end_process_now, interrupt_on_terminate, restore_signals  # noqa: F401 (re-exported)

#: A command-line bake ends within this long [s] of SIGINT or SIGTERM, whatever it is doing (Baker's stop_seconds).
STOP_SECONDS = 2.0
#: SAUCEPAN_TRACE_PHASES=1 prints a line on stderr as each step of a bake starts (docs/scenes.md, Stopping a bake).
TRACE_ENV = "SAUCEPAN_TRACE_PHASES"
# A bounded stop (stop_seconds = S) waits for the running step until 0.4 S after the stop, writes its checkpoint
# only if that ends by 0.65 S, and waits for bake.json's fsync until 0.85 S: the command line then ends its process.
STOP_GRACE, STOP_CHECKPOINT, STOP_SYNC = 0.4, 0.65, 0.85


class Steps:
    """Runs a bake's steps in worker threads and carries a stop to them.

    ``stop_seconds``: None waits for the running step to notice the stop (a fraction of a second for all but a
    solver substep and OpenVDB's volumeToMesh, which take no interrupter); a number S bounds the whole stop: a step
    still running 0.4 S after it is left behind (``abandoned`` becomes True; the command line then ends its process
    at once)."""

    def __init__(self, stop_seconds: float | None = None):
        self.stop_seconds = stop_seconds
        self.token = _core.CancelToken()  # polled by the core's long calls
        self.stop_at: float | None = None  # time.monotonic() of the stop request
        self.abandoned = False  # a stop left a step running (stop_seconds): end the process now
        self.sim = None  # the solver advancing now, told to stop too
        self.omp_threads: int | None = None  # OpenMP threads of every worker thread (a per-thread setting)
        self._polling = False  # the main thread waits in call(), which polls stop_at: a signal must not raise there
        self._workers: list[threading.Thread] = []  # the worker threads started, for running()
        self._trace = bool(os.environ.get(TRACE_ENV))

    @property
    def stopped(self) -> bool:
        return self.stop_at is not None

    def stop(self) -> None:
        """Stop whatever step runs (any thread)."""
        if self.stop_at is None:
            self.stop_at = time.monotonic()
        self.token.cancel()
        if self.sim is not None:
            self.sim.cancel()

    def deadline(self, fraction: float) -> float | None:
        """The time.monotonic() @a fraction of stop_seconds after the stop (None without stop_seconds)."""
        if self.stop_seconds is None:
            return None
        return (self.stop_at or time.monotonic()) + fraction * self.stop_seconds

    def phase(self, name: str, frame: int | None) -> None:
        """SAUCEPAN_TRACE_PHASES: one line on stderr as a step starts (for tests and for finding what is slow)."""
        if self._trace:
            where = f" frame {frame}" if frame is not None else ""
            # microseconds: a stop's own step starts well within a millisecond of its signal, and the stop tests
            # order the steps against the moment they sent it
            sys.stderr.write(f"saucepan: trace: {name}{where} starts at {time.monotonic():.6f}\n")
            sys.stderr.flush()

    def call(self, phase: str, frame: int | None, fn: Callable, *args, **kw):
        """fn(*args, **kw) in a worker thread. However this thread is interrupted, the stop goes to the worker (the
        CancelToken, the solver's cancel flag), and the worker is waited for (until 0.4 stop_seconds after the
        stop, if it is set; then it is abandoned)."""
        self.phase(phase, frame)
        if self.stop_at is not None:
            raise _core.Cancelled(f"{phase}: cancelled")
        out: list = []
        err: list[BaseException] = []
        finished = threading.Event()
        threads = self.omp_threads

        def work():
            try:
                if threads:
                    _core.set_num_threads(threads)
                out.append(fn(*args, **kw))
            except BaseException as e:  # handed to the caller's thread
                err.append(e)
            finally:
                finished.set()

        worker = threading.Thread(target=work, name=f"saucepan-{phase}", daemon=True)
        # polling from before the thread starts: a signal then only passes the stop on. Raised inside start(), its
        # KeyboardInterrupt left a thread that had started but did not count as alive yet (is_alive() is False until
        # start() sees it run), so the bake ended at once while the step ran on in the core; Python's finalisation
        # then ended that thread as it took the GIL back, which aborted the process (SIGABRT, issue 31)
        self._polling = True
        try:
            try:
                worker.start()
                self._workers.append(worker)
                while not finished.wait(0.05):
                    if self.stop_at is not None:  # a signal, or stop() from another thread
                        self._wait_for(worker)
                        break
            finally:
                self._polling = False
        except BaseException:
            self._wait_for(worker)
            raise
        if self.abandoned:
            raise _core.Cancelled(f"{phase}: cancelled")
        if err:
            raise err[0]
        if self.stop_at is not None:  # a stop came while the step ran, which then ended: the stop wins
            raise _core.Cancelled(f"{phase}: cancelled")
        return out[0]

    def running(self) -> bool:
        """Whether a step this object started still runs (in the core, in a worker thread): only after a bounded stop
        left it behind (``abandoned``). A process must then end with end_process_now, not by returning from main:
        Python's finalisation would end the thread as it takes the GIL back."""
        self._workers = [w for w in self._workers if w.is_alive()]
        return bool(self._workers)

    def _wait_for(self, worker: threading.Thread) -> None:
        """After a stop: pass it on to the running step and wait for it to end, or until 0.4 stop_seconds."""
        self.stop()
        while worker.is_alive():
            if self.stop_seconds is not None and time.monotonic() > self.deadline(STOP_GRACE):
                self.abandoned = True
                return
            try:
                worker.join(0.02)
            except BaseException:  # (the handlers ignore a second signal; anything else: keep waiting)
                pass

    def install_signals(self) -> dict | None:
        """SIGTERM and SIGINT both stop the bake as Ctrl-C does. SIGINT too: a process started in the background
        by a shell without job control inherits SIGINT ignored, and Python then never raises KeyboardInterrupt, so
        a parent's explicit SIGINT (the add-on's cancel, a test, a pipeline) did nothing. A second signal while the
        bake stops is ignored: the stop is under way (and bounded by stop_seconds), and cutting it short could leave
        bake.json unwritten. Returns the handlers replaced, for restore_signals (None off the main thread)."""
        if threading.current_thread() is not threading.main_thread():
            return None

        def on_stop(signum, frame):
            if self.stop_at is not None:
                return
            self.stop_at = time.monotonic()
            if self._polling:
                # call() waits for its worker: pass the stop on now, and let the wait see the worker end. Raised
                # there, KeyboardInterrupt could land inside threading.Event.wait's lock handling and leave it
                # broken ("release unlocked lock"), an internal error instead of a stop
                self.stop()
                return
            raise KeyboardInterrupt

        previous = {}
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                previous[sig] = signal.signal(sig, on_stop)
            except (ValueError, OSError):
                pass
        return previous
