"""A bake's progress: the per-frame record bake.json keeps (:class:`FrameRecord`), what a progress callback gets
(:class:`Progress`), the time left (:class:`Eta`), the machine-readable events (:class:`JsonLines`, format
``saucepan.progress/1``, docs/scenes.md) and the one way saucepan and the add-on write a duration."""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

from ..errors import InputError

PROGRESS_FORMAT = "saucepan.progress/1"


def duration_text(seconds: float | None, words: bool = False) -> str:
    """A duration [s] as people read it: "4.2s", "45s", "3m20s", "1h05m"; with @a words as an artist's panel
    writes it: "45 s", "3 min 20 s", "1 h 05 min". "-" while it is not known (None, NaN, infinite)."""
    if seconds is None or seconds != seconds or seconds in (float("inf"), float("-inf")):
        return "-"
    seconds = max(0.0, float(seconds))
    if seconds < 10 and not words:
        return f"{seconds:.1f}s"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s" if words else f"{s}s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s" if words else f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min" if words else f"{s // 3600}h{s // 60 % 60:02d}m"


@dataclass
class FrameRecord:
    frame: int
    time: float          # simulation time the frame shows [s]
    substeps: int        # solver substeps taken to reach it from the previous frame
    threads: int         # threads that ran the solver's last substep (0 if none was taken)
    particles: int
    sim_s: float         # wall time of the simulation [s]
    surfacing_s: float   # wall time of building the surface [s]
    write_s: float       # wall time of writing the surface and points files [s]
    wall_s: float        # everything, bookkeeping included [s]
    state_sha256: str    # hash of the particles (ids, positions, velocities) at this frame
    mesh_s: float = 0.0  # wall time of meshing the surface and writing mesh_####.ply (0 without output.mesh) [s]
    # of the substeps, how many each time-step bound set: {"cfl": 98, "capillary": 3}, the bounds that set none
    # left out (docs/solver.md, "Time step"; a bake before this field has none)
    dt_bounds: dict[str, int] = field(default_factory=dict)

    def dt_bounds_text(self) -> str:
        """The bounds that set the substeps, for a log line ("cfl 98, capillary 3"); "" in the common case of
        the wave-speed bound alone (cfl, or no substep), so that the usual line stays as it was."""
        b = self.dt_bounds
        if not b or list(b) == ["cfl"]:
            return ""
        return ", ".join(f"{k} {n}" for k, n in b.items())

    def to_json(self) -> dict:
        d = dict(self.__dict__)
        d["dt_bounds"] = dict(self.dt_bounds)
        return d


@dataclass
class Progress:
    """What a progress callback receives after each frame."""

    frame: int
    first: int
    last: int
    record: FrameRecord | None
    written: bool
    elapsed_s: float
    frames_done: int
    frames_total: int
    eta_s: float = float("nan")  # estimated time left [s], from the recent frames' rate (Eta); NaN before the first

    @property
    def substeps_per_s(self) -> float:
        r = self.record
        return r.substeps / r.sim_s if r and r.sim_s > 0 else 0.0


class Eta:
    """The time left of a bake, from the rate of its recent frames.

    A frame's cost changes as the bake goes (an emitter adds particles, the sauce speeds up or settles), so the
    mean since the start lags: with frames that cost twice as much from half-way on, it says 2/3 of the truth at
    3/4. The rate here is that of the last ``window`` frames written, a tenth of the bake's frames (at least 3, at
    most 20): recent enough to follow a change within a tenth of the bake, long enough to smooth one slow frame
    (a checkpoint, a mesh). ``add`` takes the elapsed wall time [s] each time a frame is written."""

    def __init__(self, total: int):
        self.total = total
        self.window = max(3, min(20, total // 10))
        self._times: list[float] = [0.0]  # elapsed wall time [s] at the start and after each written frame

    def add(self, elapsed_s: float) -> float:
        """Record one more written frame at @a elapsed_s [s]; returns the estimated time left [s]."""
        self._times.append(elapsed_s)
        return self.left()

    def skip(self, elapsed_s: float) -> float:
        """A frame only simulated (before --frames' first, or re-simulated on resume): its time is no frame's."""
        if len(self._times) == 1:  # such frames come before the first written one
            self._times[0] = elapsed_s
        return self.left()

    def left(self) -> float:
        done = len(self._times) - 1
        if done <= 0:
            return float("nan")
        k = min(self.window, done)
        per_frame = (self._times[-1] - self._times[-1 - k]) / k  # [s per frame]
        return per_frame * max(0, self.total - done)


def _writable_fd(text: str) -> int:
    """The file descriptor @a text names, if it is open for writing in this process; otherwise InputError naming
    it (before the bake: a descriptor found unwritable after it lost the bake's events, or its summary)."""
    import fcntl

    fd = int(text)
    if fd < 0:
        raise InputError(f"--progress-json {text}: a file descriptor is a whole number >= 0 (give ./{text} for a "
                         "file of that name)")
    try:
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
    except (OSError, OverflowError, ValueError) as e:
        why = e.strerror if isinstance(e, OSError) and e.strerror else "no such descriptor"
        raise InputError(f"--progress-json {text}: not an open file descriptor of this process ({why})") from None
    if flags & os.O_ACCMODE not in (os.O_WRONLY, os.O_RDWR):
        raise InputError(f"--progress-json {text}: the file descriptor is open for reading only, not for writing")
    return fd


class JsonLines:
    """The bake's events as JSON Lines (one object per line, flushed at once) on a file descriptor or a file.

    ``target`` is a whole number (an open, writable file descriptor such as a pipe's, which this object then owns;
    1 and 2 stay the process's stdout and stderr) or a path (created or truncated); a number that is no writable
    descriptor of this process, or one that is not whole (3.5, 1e3), is refused (InputError), never taken for a
    file name (./3.5 is one). Every object has ``event``; the events are
    ``start`` (format, scene, out, first, last, total, resumed_from, particles, threads),
    ``frame`` (frame, index, total, written, time [s], substeps, particles, seconds, sim_seconds, substeps_per_s,
    elapsed_s, eta_s; the record's fields are null for a frame only simulated, not written),
    ``finished`` (frames written, skipped, status, seconds) and ``error`` (message, cancelled). NaN becomes null.
    A reader that goes away does not stop the bake: writing just stops.
    """

    def __init__(self, target: str | int):
        text = str(target).strip()
        self._file = None
        if isinstance(target, int) or re.fullmatch(r"[+-]?\d+", text):  # a number is a descriptor, never a file name
            fd = _writable_fd(text)
            try:
                # stdout and stderr stay the process's (the bake's summary and messages still go there): a copy
                # of them is written and closed; any other descriptor is this object's, closed at the end
                self._file = os.fdopen(os.dup(fd) if fd in (1, 2) else fd, "w", encoding="utf-8", buffering=1)
            except OSError as e:
                raise InputError(f"--progress-json {text}: cannot write to this file descriptor "
                                 f"({e.strerror or e})") from None
            return
        if re.fullmatch(r"[+-]?[\d.]*\d[\d.]*(?:[eE][+-]?\d+)?", text):  # 3.5, 1e3: a descriptor mistyped
            raise InputError(f"--progress-json {text}: a file descriptor is a whole number >= 0 (give ./{text} for a "
                             "file of that name)")
        try:
            self._file = open(text, "w", encoding="utf-8", buffering=1)
        except (OSError, ValueError) as e:  # (ValueError: a NUL in the name)
            why = e.strerror if isinstance(e, OSError) and e.strerror else e
            raise InputError(f"--progress-json {text}: cannot write to this file ({why})") from None

    def __call__(self, event: dict) -> None:
        if self._file is None:
            return
        clean = {k: (None if isinstance(v, float) and v != v else v) for k, v in event.items()}
        try:
            self._file.write(json.dumps(clean, allow_nan=False) + "\n")
            self._file.flush()
        except (OSError, ValueError):  # the reader closed its end (EPIPE): keep baking, stop reporting
            self._file = None

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None
