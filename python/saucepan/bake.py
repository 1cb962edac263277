"""Baking a scene into a folder of OpenVDB frames: what ``saucepan bake`` and the Blender add-on run.

The folder holds, per frame f of the scene (4-digit padding, numbers as in the scene):

    surface_####.vdb    grids surface (level set, negative inside, metres), velocity [m/s], mix_<label> [-]
    particles_####.vdb  PointDataGrid "particles": P [m], v [m/s], id, mix_<label> [-]
    mesh_####.ply       with output.mesh: the surface as outward-facing triangles (binary PLY), per vertex x y z [m],
                        vx vy vz [m/s], mix_<label> [-] sampled from the surface file's grids
    bake.json           format saucepan.bake/1: version, scene hash, settings, materials, per-frame records
    checkpoints/        solver states every output.checkpoint_every frames (the last two are kept)

Nothing is lost: every file is written under a temporary name and renamed; bake.json is rewritten (atomically)
after each frame; Ctrl-C, SIGTERM or cancel() stop whatever step runs (docs/scenes.md, "Stopping a bake": the
long steps run in a worker thread and poll a ``_core.CancelToken``, so the main thread takes the signal at once) and
checkpoint the last finished frame; after a crash or kill -9, ``resume`` continues from the newest checkpoint and
writes the frames an uninterrupted bake would. A folder holding another scene's bake is refused unless
``overwrite`` is given.

Progress goes to two optional callbacks: ``progress`` gets a :class:`Progress` per frame (the command line draws its
bar or log lines from it), and ``events`` gets one plain dict per event, the machine-readable channel
(``saucepan bake --progress-json``, :class:`JsonLines`, format ``saucepan.progress/1``; docs/scenes.md).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__, _core
from .errors import USER_ERRORS, InputError, SaucepanError
from .presets import Library, load_library
from .scene import Scene, load_scene
from .schema import MAX_FRAMES, MAX_SUBSTEPS_PER_FRAME, MAX_THREADS, check_simulation, time_step_message

BAKE_FORMAT = "saucepan.bake/1"
PROGRESS_FORMAT = "saucepan.progress/1"
MANIFEST = "bake.json"
CHECKPOINTS = "checkpoints"
_CKPT_MAGIC = b"SAUCEPAN-CHECKPOINT/1\n"
#: volumeToMesh's adaptivity for mesh_####.ply [-]: the core's default (docs/surfacing.md, Polygon output)
MESH_ADAPTIVITY = _core.MESH_ADAPTIVITY
#: A command-line bake ends within this long [s] of SIGINT or SIGTERM, whatever it is doing (Baker's stop_seconds).
STOP_SECONDS = 2.0
#: SAUCEPAN_TRACE_PHASES=1 prints a line on stderr as each step of a bake starts (docs/scenes.md, Stopping a bake).
TRACE_ENV = "SAUCEPAN_TRACE_PHASES"
_CHUNK = 1 << 24  # 16 MiB: large writes and hashes go in pieces, so that a stop is seen between them
# A bounded stop (Baker.stop_seconds = S) waits for the running step until 0.4 S after the stop, writes its checkpoint
# only if that ends by 0.65 S, and waits for bake.json's fsync until 0.85 S: the command line then ends its process.
_STOP_GRACE, _STOP_CHECKPOINT, _STOP_SYNC = 0.4, 0.65, 0.85
_FRAME_FILE = re.compile(r"^(surface|particles|mesh)_(-?\d+)\.(?:vdb|ply)$")  # frame_path's names (and near misses)
#: Every kind of frame file, in the order a frame writes them; frame_path gives each its suffix.
FRAME_KINDS = ("surface", "particles", "mesh")
_SUFFIX = {"surface": ".vdb", "particles": ".vdb", "mesh": ".ply"}


class BakeError(SaucepanError):
    """A bake stopped: the message says why and that finished frames are intact."""


class BakeCancelled(BakeError):
    """A bake was cancelled (Ctrl-C, SIGTERM, cancel()); finished frames are intact and it can resume."""


def frame_path(out: Path, kind: str, frame: int) -> Path:
    """``out/surface_0001.vdb``, ``out/particles_0001.vdb`` or ``out/mesh_0001.ply`` (negative frames keep their
    sign: ``_-001``)."""
    return Path(out) / f"{kind}_{frame:04d}{_SUFFIX[kind]}"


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

    def to_json(self) -> dict:
        return dict(self.__dict__)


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


@dataclass
class BakeResult:
    out: Path
    frames: list[int] = field(default_factory=list)   # frames written by this run
    skipped: list[int] = field(default_factory=list)  # frames already baked (resume)
    resumed_from: int | None = None                   # checkpoint frame the run started from
    manifest: dict = field(default_factory=dict)


class JsonLines:
    """The bake's events as JSON Lines (one object per line, flushed at once) on a file descriptor or a file.

    ``target`` is a whole number (an open, writable file descriptor such as a pipe's, which this object then owns)
    or a path (created or truncated). Every object has ``event``; the events are
    ``start`` (format, scene, out, first, last, total, resumed_from, particles, threads),
    ``frame`` (frame, index, total, written, time [s], substeps, particles, seconds, sim_seconds, substeps_per_s,
    elapsed_s, eta_s; the record's fields are null for a frame only simulated, not written),
    ``finished`` (frames written, skipped, status, seconds) and ``error`` (message, cancelled). NaN becomes null.
    A reader that goes away does not stop the bake: writing just stops.
    """

    def __init__(self, target: str | int):
        text = str(target).strip()
        try:
            if isinstance(target, int) or text.isdigit():
                self._file = os.fdopen(int(text), "w", encoding="utf-8", buffering=1)
            else:
                self._file = open(text, "w", encoding="utf-8", buffering=1)
        except OSError as e:
            what = "file descriptor" if text.isdigit() else "file"
            raise InputError(f"--progress-json {text}: cannot write to this {what} ({e.strerror or e})") from None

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


# --- files ----------------------------------------------------------------------------------------------------

class _Late(Exception):
    """A write or hash that would end after its deadline (a stop's checkpoint)."""


def _check_stop(stop: Callable[[], bool] | None, deadline: float | None) -> None:
    if stop is not None and stop():
        raise _core.Cancelled("cancelled")
    if deadline is not None and time.monotonic() > deadline:
        raise _Late()


def _sha256(data: bytes, stop: Callable[[], bool] | None = None, deadline: float | None = None) -> str:
    """sha256 of @a data in 16 MiB pieces, asking @a stop between them (_core.Cancelled) and watching @a deadline
    (a time.monotonic(); _Late)."""
    h = hashlib.sha256()
    view = memoryview(data)
    for at in range(0, len(view), _CHUNK):
        _check_stop(stop, deadline)
        h.update(view[at:at + _CHUNK])
    return h.hexdigest()


def _fsync_by(fd: int, deadline: float) -> None:
    """fsync @a fd, waiting for it until @a deadline at most (it goes on in the background; a checkpoint's hash tells
    a torn file should the machine lose power before)."""
    dup = os.dup(fd)
    done = threading.Event()

    def sync():
        try:
            os.fsync(dup)
        except OSError:
            pass
        finally:
            os.close(dup)
            done.set()

    threading.Thread(target=sync, name="saucepan-fsync", daemon=True).start()
    done.wait(max(0.0, deadline - time.monotonic()))


def _write_atomic(path: Path, data: bytes | tuple[bytes, ...], stop: Callable[[], bool] | None = None,
                  deadline: float | None = None, sync_by: float | None = None) -> None:
    """Write @a data (bytes, or a tuple of bytes written one after the other) to a temporary file, fsync it and
    rename it to @a path. Big data goes in 16 MiB pieces: @a stop (asked between them) cuts the write short with
    _core.Cancelled, @a deadline (a time.monotonic()) with _Late, and then no file is left; the fsync is waited for
    until @a sync_by only (default: the deadline; neither: to its end)."""
    sync_by = deadline if sync_by is None else sync_by
    # (this thread's own name: a stop's checkpoint may be written while a step left behind writes the same file)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")
    try:
        with open(tmp, "wb") as f:
            for part in (data if isinstance(data, tuple) else (data,)):
                view = memoryview(part)
                for at in range(0, len(view), _CHUNK):
                    _check_stop(stop, deadline)
                    f.write(view[at:at + _CHUNK])
            f.flush()
            _check_stop(stop, deadline)
            if sync_by is None:
                os.fsync(f.fileno())
            else:
                _fsync_by(f.fileno(), sync_by)
        _check_stop(stop, None)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def read_manifest(out: str | Path) -> dict | None:
    """The folder's bake.json, or None if it has none; InputError if it is not one of ours."""
    p = Path(out) / MANIFEST
    if not p.exists():
        return None
    try:
        m = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{p}: not a readable bake manifest ({e}); saucepan deletes and replaces only the files a "
                         "bake.json lists, so bake into another folder") from None
    if not isinstance(m, dict) or m.get("format") != BAKE_FORMAT:
        raise InputError(f"{p}: not a {BAKE_FORMAT} manifest; saucepan deletes and replaces only the files a "
                         "bake.json lists, so bake into another folder")
    return m


def _ints(values) -> list[int]:
    """The whole numbers among @a values (a hand-edited or damaged bake.json may hold anything)."""
    out = []
    for v in values if isinstance(values, (list, dict)) else []:
        try:
            out.append(int(v))
        except (TypeError, ValueError):
            pass
    return out


def listed_files(out: str | Path, manifest: dict) -> list[Path]:
    """The files that @a manifest (a folder's bake.json) says its bake wrote in @a out: each recorded frame's files
    of the bake's outputs, the frame it was writing when it stopped, its checkpoints. bake.json itself is not
    included. Names are built from numbers only, so nothing outside @a out can be named."""
    out = Path(out)
    settings = manifest.get("settings") if isinstance(manifest.get("settings"), dict) else {}
    outputs = settings.get("outputs") if isinstance(settings.get("outputs"), list) else ["surface", "particles"]
    kinds = [k for k in FRAME_KINDS if k in outputs]
    frames = set(_ints(manifest.get("frames"))) | set(_ints(manifest.get("completed")))
    frames |= set(_ints([manifest.get("writing")] if manifest.get("writing") is not None else []))
    paths = [frame_path(out, kind, f) for f in sorted(frames) for kind in kinds]
    return paths + [_checkpoint_path(out, c) for c in sorted(set(_ints(manifest.get("checkpoints"))))]


def _unlisted_bake_names(out: Path, listed: set[Path]) -> list[Path]:
    """Files in @a out that a bake could write over (frame files, checkpoints) and that no bake.json lists."""
    found = [p for p in _frame_files(out) if p == frame_path(out, *_frame_of(p.name))]  # surface_01.vdb is not
    if (out / CHECKPOINTS).is_dir():
        for p in sorted((out / CHECKPOINTS).iterdir()):
            m = re.match(r"^frame_(-?\d+)\.ckpt$", p.name)
            if m and p == _checkpoint_path(out, int(m.group(1))) and not _is_our_checkpoint(p):
                found.append(p)  # (one of ours, written just before a kill -9, has our header)
    return [p for p in found if p not in listed]


def _frame_of(name: str) -> tuple[str, int]:
    m = _FRAME_FILE.match(name)
    return m.group(1), int(m.group(2))


def _is_our_checkpoint(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(_CKPT_MAGIC)) == _CKPT_MAGIC
    except OSError:
        return False


def _frame_files(out: Path) -> list[Path]:
    return sorted(p for p in out.iterdir() if _FRAME_FILE.match(p.name)) if out.is_dir() else []


def clear_bake(out: str | Path) -> list[Path]:
    """Delete the files the folder's bake.json lists (listed_files), their temporaries, and then bake.json; nothing
    else, so a user's own files in the folder survive. A folder without bake.json is left as it is; InputError if
    its bake.json is not readable (then nothing says which files are the bake's). Returns the paths deleted."""
    out = Path(out)
    m = read_manifest(out) if out.is_dir() else None
    if m is None:
        return []
    deleted = []
    for p in listed_files(out, m):
        for q in [p, p.with_name(p.name + ".tmp"), *p.parent.glob(f".{p.name}.tmp-*")]:
            try:
                q.unlink()
                deleted.append(q)
            except FileNotFoundError:
                pass
    try:
        (out / CHECKPOINTS).rmdir()  # only if nothing else is in it
    except OSError:
        pass
    for q in [*out.glob(f".{MANIFEST}.tmp-*"), out / MANIFEST]:  # last: a clear stopped half-way can be redone
        q.unlink(missing_ok=True)
        deleted.append(q)
    return deleted


def _checkpoint_path(out: Path, frame: int) -> Path:
    return out / CHECKPOINTS / f"frame_{frame:04d}.ckpt"


def _write_checkpoint(out: Path, frame: int, digest: str, state: bytes, listed: list[int],
                      stop: Callable[[], bool] | None = None, deadline: float | None = None) -> list[int]:
    """Write the checkpoint of @a frame and delete the older of the bake's own (@a listed: bake.json's list) but
    the last two; returns the new list. Files in checkpoints/ that the list does not name are left alone. @a stop
    and @a deadline as for _write_atomic: a write cut short leaves the older checkpoints as they were."""
    header = json.dumps({"frame": frame, "scene_sha256": digest, "saucepan_version": __version__,
                         "state_sha256": _sha256(state, stop, deadline), "bytes": len(state)})
    (out / CHECKPOINTS).mkdir(exist_ok=True)
    _write_atomic(_checkpoint_path(out, frame), (_CKPT_MAGIC + header.encode() + b"\n", state), stop, deadline)
    mine = sorted(set(listed) | {frame})
    for f in mine[:-2]:
        _checkpoint_path(out, f).unlink(missing_ok=True)
    return mine[-2:]


def _read_checkpoint(out: Path, frame: int, digest: str, stop: Callable[[], bool] | None = None) -> bytes | None:
    """The solver state of a checkpoint, or None if it is damaged or of another scene (then it is ignored); @a stop
    is asked while it is hashed (_core.Cancelled)."""
    try:
        data = _checkpoint_path(out, frame).read_bytes()
        if not data.startswith(_CKPT_MAGIC):
            return None
        rest = data[len(_CKPT_MAGIC):]
        nl = rest.index(b"\n")
        header = json.loads(rest[:nl])
        state = rest[nl + 1:]
    except (OSError, ValueError):
        return None
    if header.get("scene_sha256") != digest or header.get("frame") != frame or len(state) != header.get("bytes") \
            or _sha256(state, stop) != header.get("state_sha256"):
        return None
    return state


def state_digest(sim, fields: tuple[str, ...] = ("positions", "velocities")) -> str:
    """sha256 of the particles' ids and their ``fields`` (per-particle read-outs of the core: positions [m],
    velocities [m/s], kirchhoff_stress [Pa], J [-], dynamic_mixture [-], ...) in id order, independent of the
    solver's sorting. The bake records the default, ids, positions and velocities."""
    ids = np.asarray(sim.ids)
    order = np.argsort(ids, kind="stable")
    h = hashlib.sha256()
    for a in (ids, *(getattr(sim, f) for f in fields)):
        h.update(np.ascontiguousarray(np.asarray(a)[order]).tobytes())
    return h.hexdigest()


# --- the bake -------------------------------------------------------------------------------------------------

#: Grid nodes per cell of sauce (8 particles) the memory estimate allows. The grid is sparse (docs/solver.md, "The
#: grid's storage"): it holds the blocks of 4^3 nodes the particles reach, which the example scenes' previews
#: measured at 5 (the celery) to 21 (the nozzle's thin stream) nodes per cell of sauce.
NODES_PER_SAUCE_CELL = 32


#: What the projection's pressure solve keeps per grid node (``_core.Simulation.grid_bytes``): its boundary
#: condition (a direction and a wall velocity in doubles, a kind and a friction, 56 bytes) and a cell slot and a
#: node slot (ints) [bytes]; and per particle its cell's slot (an int).
PROJECTION_NODE_BYTES = 64
PROJECTION_PARTICLE_BYTES = 4
#: What the explicit integrator's F-bar (solver.volume_ratio "cell") keeps: per grid node a cell slot (an int), per
#: particle its cell's slot (an int) and its J at the substep's start (a double) [bytes].
FBAR_NODE_BYTES = 4
FBAR_PARTICLE_BYTES = 12


def _cell_bytes(integrator: str, volume_ratio: str) -> tuple[int, int]:
    """The cell pass's bytes per node and per particle: the projection's, F-bar's, or none."""
    if integrator == "projection":
        return PROJECTION_NODE_BYTES, PROJECTION_PARTICLE_BYTES
    return (FBAR_NODE_BYTES, FBAR_PARTICLE_BYTES) if volume_ratio == "cell" else (0, 0)


def node_bytes(constituents: int, mixing: str = "blend", integrator: str = "projection",
               volume_ratio: str = "cell") -> int:
    """A grid node's bytes (``_core.Simulation.grid_bytes``): a mass and a velocity in doubles, and when two or more
    constituents blend (``mixing`` "blend", not "labels") a volume in a double and a mixing ratio per constituent in
    a float; with the projection (the default integrator) its pressure solve's PROJECTION_NODE_BYTES, with the
    explicit one and its F-bar (``volume_ratio`` "cell") FBAR_NODE_BYTES."""
    own = 32 if constituents == 1 or mixing != "blend" else 40 + 4 * constituents
    return own + _cell_bytes(integrator, volume_ratio)[0]


def grid_bytes(cells: tuple[int, int, int], constituents: int, particles: int, mixing: str = "blend",
               integrator: str = "projection", volume_ratio: str = "cell") -> int:
    """The solver grid's bytes at its peak, estimated for @a particles: NODES_PER_SAUCE_CELL nodes per cell of sauce
    (8 particles) plus a cube of 2 x 2 x 2 blocks (what a lone drop takes), but never more than the blocks that
    cover the domain, (nx+3)(ny+3)(nz+3) storage nodes rounded up to whole blocks, and the cell pass's bytes per
    particle (_cell_bytes); the arrays are held with 1/4 more room (a growing sauce reallocates now and then)."""
    blocks = 1
    for n in cells:
        blocks *= (n + 3 + 3) // 4
    nodes = min(64 * blocks, 512 + NODES_PER_SAUCE_CELL * particles / 8)
    slots = _cell_bytes(integrator, volume_ratio)[1] * particles
    return int(1.25 * (nodes * node_bytes(constituents, mixing, integrator, volume_ratio) + slots))


def particle_bytes(constituents: int, mixing: str = "blend") -> int:
    """Bytes per particle (``_core.Simulation.bytes_per_particle``): 200 + 12 per constituent, and 20 more for the
    blended parameters (float) when two or more constituents blend (``mixing`` "blend"; "labels" looks up the pure
    ones)."""
    return 200 + 12 * constituents + (20 if constituents > 1 and mixing == "blend" else 0)


@dataclass
class MemoryEstimate:
    """What a bake holds at its peak [bytes]: the grid, and the particles twice (their arrays and a checkpoint's
    copy of the state)."""

    cells: int
    grid: int
    particles: int        # the most particles the fills and emitters can make
    particle_bytes: int

    @property
    def total(self) -> int:
        return self.grid + 2 * self.particles * self.particle_bytes


def estimate_memory(c, seconds: float) -> MemoryEstimate:
    """The peak memory of a checked simulation (:class:`saucepan.schema.CheckedSimulation`) run for @a seconds:
    8 particles per cell in each fill's bounding box (clipped to the domain), and each emitter's flow
    (speed x pi r^2 over its active time) at 8 particles per cell volume."""
    d = c.domain
    lo, hi, dx = np.asarray(d["min"], float), np.asarray(d["max"], float), float(d["cell_size"])
    n = tuple(int(round((hi[a] - lo[a]) / dx)) for a in range(3))
    per_m3 = 8.0 / dx ** 3
    count = 0.0
    for f in c.fills:
        kind, args = f.shape
        if kind == "box":
            bmin, bmax = np.asarray(args[0], float), np.asarray(args[1], float)
        elif kind == "sphere":
            bmin, bmax = np.asarray(args[0], float) - args[1], np.asarray(args[0], float) + args[1]
        elif kind == "cylinder":
            a, b = np.asarray(args[0], float), np.asarray(args[1], float)
            bmin, bmax = np.minimum(a, b) - args[2], np.maximum(a, b) + args[2]
        else:  # mesh
            v = np.asarray(args[0], float)
            bmin, bmax = v.min(axis=0), v.max(axis=0)
        ext = np.clip(np.minimum(bmax, hi) - np.maximum(bmin, lo), 0, None)
        count += float(np.prod(ext)) * per_m3
    for e in c.emitters:
        a = e.args
        active = max(0.0, min(float(a["stop"]), seconds) - float(a["start"]))
        count += float(a["speed"]) * np.pi * float(a["radius"]) ** 2 * active * per_m3
    m = len(c.materials)
    grid = grid_bytes(n, m, int(count), c.mixing, c.solver["integrator"], c.solver["volume_ratio"])
    return MemoryEstimate(cells=n[0] * n[1] * n[2], grid=grid, particles=int(count),
                          particle_bytes=particle_bytes(m, c.mixing))


def available_memory() -> int | None:
    """The memory this process may still take [bytes]: /proc/meminfo's MemAvailable, or less if a cgroup (v2)
    limits it; None where neither can be read."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
            left = max(0, int(limit) - used)
            avail = left if avail is None else min(avail, left)
    except (OSError, ValueError):
        pass
    return avail


def parse_frames(text: str) -> tuple[int, int]:
    """``A:B`` (inclusive) or ``A`` as a frame range."""
    m = re.fullmatch(r"\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?", text or "")
    if not m:
        raise InputError(f"--frames: must be A:B (inclusive) or A, whole frame numbers, got {text!r}")
    a = int(m.group(1))
    b = int(m.group(2)) if m.group(2) is not None else a
    if b < a:
        raise InputError(f"--frames: the last frame must be >= the first, got {text!r}")
    return a, b


def default_out(scene_path: str | Path) -> Path:
    """Where a bake goes without --out: ``<scene name>.bake`` in the current folder."""
    name = Path(scene_path).name
    for suffix in (".json",):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    return Path.cwd() / f"{name}.bake"


def _io_message(e: OSError, what: Path | str) -> str:
    import errno

    if isinstance(e, _core.IoError):  # the core's message names the file and the reason
        return str(e)
    why = e.strerror or str(e)
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        why = "no space left on the disk"
    elif e.errno == errno.EFBIG:
        why = "file too large (a size limit or a full disk)"
    return f"{what}: cannot write ({why})"


class Baker:
    """One bake of a scene into a folder. ``run()`` bakes; ``cancel()`` (any thread), SIGINT or SIGTERM (when run()
    runs on the main thread) stop it, whatever step runs: each long step (building the scene, a frame's simulation,
    surfacing, writing, meshing, checkpointing) runs in a worker thread and polls a ``_core.CancelToken``.

    ``stop_seconds``: None waits for the running step to notice the stop (a fraction of a second for all but a
    solver substep and OpenVDB's volumeToMesh, which take no interrupter); a number S bounds the whole stop: a step
    still running 0.4 S after it is left behind (``abandoned`` becomes True; the command line then ends its process
    at once), and the stop's checkpoint is written only if that ends by 0.65 S.
    """

    def __init__(self, scene: Scene | str | Path, out: str | Path | None = None, frames: tuple[int, int] | None = None,
                 resume: bool = False, overwrite: bool = False, threads: int | None = None,
                 library: Library | None = None, progress: Callable[[Progress], None] | None = None,
                 log: Callable[[str], None] | None = None, events: Callable[[dict], None] | None = None,
                 force: bool = False, stop_seconds: float | None = None):
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.out = Path(out) if out is not None else default_out(self.scene.source)
        self.frames = frames
        self.resume = resume
        self.overwrite = overwrite
        self.threads = threads
        self.library = library
        self.progress = progress
        self.log = log or (lambda s: None)
        self.events = events
        self.force = force  # skip the memory estimate's check
        self.stop_seconds = stop_seconds
        self.abandoned = False  # a stop left a step running (stop_seconds): end the process now
        self._cancel = threading.Event()
        self._token = _core.CancelToken()  # polled by the core's long calls
        self._stop_at: float | None = None  # time.monotonic() of the stop request
        self._polling = False  # the main thread waits in _call, which polls _stop_at: a signal must not raise there
        self._omp_threads: int | None = None  # OpenMP threads of every worker thread (a per-thread setting)
        self._trace = bool(os.environ.get(TRACE_ENV))
        self._sim = None
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                    or not 1 <= threads <= MAX_THREADS):
            raise InputError(f"--threads: must be a whole number from 1 to {MAX_THREADS}, got {threads!r}")

    def cancel(self) -> None:
        if self._stop_at is None:
            self._stop_at = time.monotonic()
        self._cancel.set()
        self._token.cancel()
        if self._sim is not None:
            self._sim.cancel()

    # ---
    def _prepare_folder(self, digest: str) -> dict | None:
        out = self.out
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: is a file, not a folder")
        try:
            out.mkdir(parents=True, exist_ok=True)
            probe = out / f".saucepan-probe-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as e:
            raise InputError(f"--out {out}: the folder is not writable ({e.strerror or e})") from None
        # Only our own files are ever deleted or replaced: those the folder's bake.json lists. An unreadable
        # bake.json lists nothing, so it is refused even with --overwrite (read_manifest's InputError).
        old = read_manifest(out)
        scene = old.get("scene") if old is not None and isinstance(old.get("scene"), dict) else {}
        if old is not None and scene.get("sha256") != digest and not self.overwrite:
            raise InputError(f"--out {out}: holds the bake of another scene ('{scene.get('name', '?')}', "
                             f"{scene.get('path', '?')}); pass --overwrite to replace it or bake into another folder")
        # checked before anything is deleted: a refused bake leaves the folder as it was
        strangers = _unlisted_bake_names(out, set(listed_files(out, old)) if old is not None else set())
        if strangers:
            names = ", ".join(str(q.relative_to(out)) for q in strangers[:3]) + (", ..." if len(strangers) > 3 else "")
            raise InputError(f"--out {out}: holds {len(strangers)} file(s) named like a bake's ({names}) that no "
                             f"{MANIFEST} lists; saucepan never deletes or replaces files it did not write, so bake "
                             "into another folder or move them away")
        if old is None:
            return None
        if scene.get("sha256") != digest or self.overwrite:
            clear_bake(out)
            return None
        if not self.resume and old.get("completed"):
            done = old["completed"]
            raise InputError(f"--out {out}: already holds frames {done[0]}-{done[-1]} of this scene's bake; pass "
                             "--resume to continue it or --overwrite to bake it anew")
        return old

    def run(self) -> BakeResult:
        """Bake; ``events`` hears ``error`` (then the exception propagates) however the bake stops early."""
        previous_handlers = self._install_signals()
        try:
            return self._run()
        except BakeCancelled as e:
            self._emit("error", message=str(e), cancelled=True)
            raise
        except KeyboardInterrupt:  # a stop between two steps, before the first frame
            e = BakeCancelled(f"cancelled before the bake started; no frame was written in {self.out}")
            self._emit("error", message=str(e), cancelled=True)
            raise e from None
        except BaseException as e:
            text = str(e) if isinstance(e, USER_ERRORS) else f"{type(e).__name__}: {e}"
            self._emit("error", message=text, cancelled=False)
            raise
        finally:
            self._restore_signals(previous_handlers)
            self._sim = None

    def _emit(self, event: str, **fields) -> None:
        if self.events is not None:
            self.events({"event": event, **fields})

    def _build(self):
        """Check the whole scene and build it (meshes voxelised, fills seeded): the setup step."""
        sc = self.scene
        last = self.frames[1] if self.frames else sc.frame_end
        try:  # the whole scene is checked and built before the folder is touched (as scene check builds it)
            checked = check_simulation(sc.data, self.library or load_library())
            self._check_memory(estimate_memory(checked, sc.time_of(last)))
            return sc.simulation(self.library, cancel=self._token)
        except InputError as e:  # named as scene check names it
            raise InputError(f"{sc.source}: {e}" if sc.source != "<scene>" else str(e)) from None

    def _run(self) -> BakeResult:
        sc = self.scene
        digest = sc.digest()
        first, last = self.frames or (sc.frame_start, sc.frame_end)
        if first < sc.frame_start:
            raise InputError(f"--frames: the scene starts at frame {sc.frame_start}, got {first}")
        if last - sc.frame_start + 1 > MAX_FRAMES:
            raise InputError(f"--frames: a bake spans at most {MAX_FRAMES} frames from the scene's first frame "
                             f"({sc.frame_start}), so the last frame is at most {sc.frame_start + MAX_FRAMES - 1}, "
                             f"got {last}")
        try:
            sim = self._call("setup", None, self._build)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(f"cancelled before the bake started; nothing was written in {self.out}") from None
        old = self._prepare_folder(digest)
        out = self.out
        threads = self.threads or sim.threads
        if threads:
            sim.core.threads = threads  # the core applies it on the worker thread that advances
            _core.set_num_threads(threads)  # and this thread's, for anything else parallel on it
            self._omp_threads = threads  # and every worker thread's (OpenMP's setting is per thread)
        labels = [m.label for m in sim.materials]

        completed: dict[int, dict] = {}
        if old is not None:
            for k, rec in (old.get("frames") or {}).items():
                f = int(k)
                if all(frame_path(out, kind, f).exists() for kind in self._kinds()):
                    completed[f] = rec
        todo = [f for f in range(first, last + 1) if not (self.resume and f in completed)]
        todo_set = set(todo)  # a range may hold 100,000 frames: no list lookups per frame
        result = BakeResult(out=out, skipped=[f for f in range(first, last + 1) if f not in todo_set])
        manifest = self._manifest(digest, threads, sim, completed)
        manifest["checkpoints"] = sorted(set(_ints(old.get("checkpoints")))) if old is not None else []
        t_begin = time.perf_counter()
        start_event = {"format": PROGRESS_FORMAT, "scene": sc.name, "out": str(out), "first": first, "last": last,
                       "total": len(todo), "particles": int(sim.num_particles),
                       "threads": threads or _core.openmp_max_threads()}
        if not todo:
            self.log(f"frames {first}-{last} are baked already in {out}")
            # a bake stopped after its last frame's files (while checkpointing) is done: bake.json says so now
            manifest["status"] = "done" if len(completed) >= (sc.frame_end - sc.frame_start + 1) else "partial"
            try:
                self._save_manifest(manifest)
            except OSError as e:
                raise BakeError(self._failed(manifest, _io_message(e, out / MANIFEST), completed)) from None
            result.manifest = manifest
            self._emit("start", **start_event, resumed_from=None)
            self._emit("finished", frames=[], skipped=result.skipped, status=manifest.get("status"),
                       seconds=time.perf_counter() - t_begin)
            return result

        try:
            start = self._call("resume", None, self._load_checkpoint, sim, manifest["checkpoints"], todo[0], digest,
                               result)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(f"cancelled before the bake started; {self._intact(completed)} in {out}") from None
        self._sim = sim.core
        if self._cancel.is_set():
            sim.core.cancel()
        self._emit("start", **start_event, resumed_from=result.resumed_from)
        try:
            self._save_manifest(manifest)  # before any frame file: every file the bake writes is listed
        except OSError as e:
            raise BakeError(self._failed(manifest, _io_message(e, out / MANIFEST), completed)) from None

        done = 0
        eta = Eta(len(todo))
        last_state: tuple[int, bytes] | None = None
        stop = lambda: self._token.cancelled  # noqa: E731 (asked by the Python writes in the worker threads)
        try:
            for f in range(start, last + 1):
                t0 = time.perf_counter()
                steps0 = sim.core.substeps
                if f > start:
                    self._check_time_step(sim, sc.time_of(f) - sim.time, f, manifest, completed)
                    self._call("stepping", f, sim.core.advance, sc.time_of(f) - sim.time)
                sim_s = time.perf_counter() - t0
                write = f in todo_set
                rec = None
                if write:
                    try:
                        manifest["writing"] = f
                        self._save_manifest(manifest)
                        rec = self._write_frame(f, sim, labels, sim_s, sim.core.substeps - steps0, t0)
                    except OSError as e:
                        raise BakeError(self._failed(manifest, f"frame {f}: {_io_message(e, out)}", completed)) \
                            from None
                    completed[f] = rec.to_json()
                    result.frames.append(f)
                    done += 1
                need_ckpt = f > sc.frame_start and ((f - sc.frame_start) % sc.checkpoint_every == 0 or f == last)
                try:
                    last_state = (f, self._call("state", f, sim.core.save_state, cancel=self._token))
                    # (checkpointed by the stop, if the bake is stopped before the next frame's state)
                    if need_ckpt:
                        manifest["checkpoints"] = self._call("checkpoint", f, _write_checkpoint, out, f, digest,
                                                             last_state[1], manifest["checkpoints"], stop)
                        last_state = None
                    if write:
                        self._list_frames(manifest, completed)
                        manifest["writing"] = None
                        manifest["status"] = "baking"
                        self._save_manifest(manifest)
                except OSError as e:
                    raise BakeError(self._failed(manifest, _io_message(e, out), completed)) from None
                elapsed = time.perf_counter() - t_begin
                left = eta.add(elapsed) if write else eta.skip(elapsed)
                p = Progress(f, first, last, rec, write, elapsed, done, len(todo), left)
                if self.progress:
                    self.progress(p)
                self._emit("frame", frame=f, index=done, total=len(todo), written=write,
                           time=rec.time if rec else sim.time, substeps=rec.substeps if rec else None,
                           particles=rec.particles if rec else int(sim.num_particles),
                           seconds=rec.wall_s if rec else None, sim_seconds=rec.sim_s if rec else None,
                           substeps_per_s=p.substeps_per_s if rec else None, elapsed_s=p.elapsed_s, eta_s=p.eta_s)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(self._stopped(manifest, completed, last_state, digest)) from None
        except _core.InstabilityError as e:
            raise BakeError(self._failed(manifest, f"the simulation became unstable: {e}", completed)) from None
        finally:
            self._sim = None
        manifest["status"] = "done" if len(completed) >= (sc.frame_end - sc.frame_start + 1) else "partial"
        try:
            self._save_manifest(manifest)
        except OSError as e:
            raise BakeError(self._failed(manifest, _io_message(e, out / MANIFEST), completed)) from None
        result.manifest = manifest
        self._emit("finished", frames=result.frames, skipped=result.skipped, status=manifest["status"],
                   seconds=time.perf_counter() - t_begin)
        return result

    def _load_checkpoint(self, sim, checkpoints: list[int], first: int, digest: str, result: BakeResult) -> int:
        """Load the newest valid checkpoint at or before frame @a first; returns the frame the bake starts from."""
        sc = self.scene
        for c in reversed(checkpoints):
            if sc.frame_start <= c <= first:
                state = _read_checkpoint(self.out, c, digest, lambda: self._token.cancelled)
                if state is not None:
                    try:
                        sim.core.load_state(state)
                    except _core.DomainError:
                        continue
                    result.resumed_from = c
                    self.log(f"resuming from the checkpoint of frame {c}")
                    return c
        return sc.frame_start

    @staticmethod
    def _list_frames(manifest: dict, completed: dict) -> None:
        manifest["frames"] = {str(k): completed[k] for k in sorted(completed)}
        manifest["completed"] = sorted(completed)

    def _stopped(self, manifest: dict, completed: dict, last_state: tuple[int, bytes] | None, digest: str) -> str:
        """After a stop: list every finished frame, checkpoint the last one (if it can be written in time), mark
        bake.json cancelled; returns the message."""
        self._list_frames(manifest, completed)  # a frame whose files are all written is finished, listed or not
        if manifest.get("writing") in completed:
            manifest["writing"] = None
        manifest["status"] = "cancelled"
        if self.abandoned:  # the process ends at once: it must not leave its temporary files behind
            self._remove_own_temporaries(manifest.get("writing"))
        note = ""
        if last_state is not None:
            deadline = self._stop_deadline(_STOP_CHECKPOINT)
            self._phase("stop-checkpoint", last_state[0])
            try:
                manifest["checkpoints"] = _write_checkpoint(self.out, last_state[0], digest, last_state[1],
                                                            manifest["checkpoints"], None, deadline)
            except _Late:
                kept = manifest["checkpoints"]
                note = (f"; frame {last_state[0]} was not checkpointed (it would have taken more than the stop's "
                        f"{self.stop_seconds:g} s), --resume starts from "
                        + (f"the checkpoint of frame {kept[-1]}" if kept else "the first frame"))
            except OSError:
                pass
        self._save_manifest_quietly(manifest, sync_by=self._stop_deadline(_STOP_SYNC))
        return f"cancelled; {self._intact(completed)} in {self.out}; --resume continues{note}"

    def _remove_own_temporaries(self, writing: int | None) -> None:
        """The temporary files this process may be writing: the frame being written's (the core writes ``name.tmp``)
        and this process's own Python ones (``.name.tmp-<pid>-<thread>``). A step left behind still writing one
        then fails to rename it, and the process ends before it could retry."""
        found = [q for folder in (self.out, self.out / CHECKPOINTS) if folder.is_dir()
                 for q in folder.glob(f".*.tmp-{os.getpid()}-*")]
        if writing is not None:
            found += [frame_path(self.out, kind, writing).with_name(frame_path(self.out, kind, writing).name + ".tmp")
                      for kind in FRAME_KINDS]
        for q in found:
            try:
                q.unlink()
            except OSError:
                pass

    def _stop_deadline(self, fraction: float) -> float | None:
        """The time.monotonic() @a fraction of stop_seconds after the stop (None without stop_seconds)."""
        if self.stop_seconds is None:
            return None
        return (self._stop_at or time.monotonic()) + fraction * self.stop_seconds

    def _phase(self, name: str, frame: int | None) -> None:
        """SAUCEPAN_TRACE_PHASES: one line on stderr as a step starts (for tests and for finding what is slow)."""
        if self._trace:
            import sys

            where = f" frame {frame}" if frame is not None else ""
            # microseconds: a stop's own step starts well within a millisecond of its signal, and the stop tests
            # order the steps against the moment they sent it
            sys.stderr.write(f"saucepan: trace: {name}{where} starts at {time.monotonic():.6f}\n")
            sys.stderr.flush()

    def _call(self, phase: str, frame: int | None, fn: Callable, *args, **kw):
        """fn(*args, **kw) in a worker thread, so that this thread takes SIGINT and SIGTERM at once (a C++ call
        releases the GIL, but the signal's Python handler runs only on the main thread, between bytecodes).
        However this thread is interrupted, the stop goes to the worker (the CancelToken, the solver's cancel
        flag), and the worker is waited for (until 0.4 stop_seconds after the stop, if it is set; then it is
        abandoned)."""
        self._phase(phase, frame)
        if self._stop_at is not None:
            raise _core.Cancelled(f"{phase}: cancelled")
        out: list = []
        err: list[BaseException] = []
        finished = threading.Event()
        threads = self._omp_threads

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
        try:
            worker.start()
            self._polling = True
            try:
                while not finished.wait(0.05):
                    if self._stop_at is not None:  # a signal, or cancel() from another thread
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
        if self._stop_at is not None:  # a stop came while the step ran, which then ended: the stop wins
            raise _core.Cancelled(f"{phase}: cancelled")
        return out[0]

    def _wait_for(self, worker: threading.Thread) -> None:
        """After a stop: pass it on to the running step and wait for it to end, or until 0.4 stop_seconds."""
        if self._stop_at is None:
            self._stop_at = time.monotonic()
        self._token.cancel()
        if self._sim is not None:
            self._sim.cancel()
        while worker.is_alive():
            if self.stop_seconds is not None and time.monotonic() > self._stop_deadline(_STOP_GRACE):
                self.abandoned = True
                return
            try:
                worker.join(0.02)
            except BaseException:  # (the handlers ignore a second signal; anything else: keep waiting)
                pass

    # ---
    def _check_memory(self, est: MemoryEstimate) -> None:
        """Refuse a bake that cannot fit in the memory left (before the grid is allocated), unless ``force``."""
        avail = available_memory()
        if self.force or avail is None or est.total <= avail:
            return
        gb = 1e9
        raise InputError(
            f"domain.cell_size: the bake would need about {est.total / gb:.3g} GB at its peak, more than the "
            f"{avail / gb:.3g} GB this machine has available (MemAvailable): the grid over {est.cells:,} cells takes "
            f"{est.grid / gb:.3g} GB and up to {est.particles:,} particles from the fills and emitters "
            f"{2 * est.particles * est.particle_bytes / gb:.3g} GB (docs/scenes.md, Memory). Use a larger cell size, a "
            "smaller domain or fewer particles, or pass --force to bake anyway")

    def _kinds(self) -> list[str]:
        sc = self.scene
        on = {"surface": sc.write_surface, "particles": sc.write_points, "mesh": sc.write_mesh}
        return [k for k in FRAME_KINDS if on[k]]

    def _check_time_step(self, sim, seconds: float, f: int, manifest: dict, completed: dict) -> None:
        """A collapsed time step is an error naming its cause, not a silent crawl."""
        dt = sim.core.stable_dt()
        if seconds / dt > MAX_SUBSTEPS_PER_FRAME:
            why = f"frame {f}: " + time_step_message(dt, seconds, sim.core.max_speed, self.scene.data.get("solver"))
            raise BakeError(self._failed(manifest, why, completed))

    def _write_frame(self, f: int, sim, labels, sim_s: float, substeps: int, t0: float) -> FrameRecord:
        sc, out = self.scene, self.out
        x, v = sim.positions, sim.velocities
        mix = sim.dynamic_mixture
        surf_s = write_s = 0.0
        tok = self._token
        if sc.write_surface:
            s = sc.surfacing
            r = self._call("surface", f, _core.write_surface, str(frame_path(out, "surface", f)), x, v, mix, labels,
                           s.voxel_size, s.particle_spacing, s.smoothing_radius, half_width=s.half_width,
                           keep_volume=s.keep_volume, cancel=tok)
            surf_s, write_s = r.surfacing_s, r.write_s
        if sc.write_points:
            tw = time.perf_counter()
            self._call("points", f, _core.write_points, str(frame_path(out, "particles", f)), x, v, mix, sim.ids,
                       labels, float(self.scene.data["domain"]["cell_size"]), cancel=tok)
            write_s += time.perf_counter() - tw
        mesh_s = 0.0
        if sc.write_mesh:  # from the surface file just written (the schema makes output.mesh need output.surface)
            tm = time.perf_counter()
            self._call("mesh", f, _core.write_mesh, str(frame_path(out, "surface", f)), str(frame_path(out, "mesh", f)),
                       MESH_ADAPTIVITY, labels=labels, cancel=tok)  # mix_<label> in the materials' order
            mesh_s = time.perf_counter() - tm
        sha = self._call("digest", f, state_digest, sim)
        return FrameRecord(frame=f, time=sim.time, substeps=substeps, threads=sim.core.team_size if substeps else 0,
                           particles=int(sim.num_particles), sim_s=sim_s, surfacing_s=surf_s, write_s=write_s,
                           wall_s=time.perf_counter() - t0, state_sha256=sha, mesh_s=mesh_s)

    def _manifest(self, digest: str, threads, sim, completed: dict) -> dict:
        sc = self.scene
        s = sc.surfacing
        return {
            "format": BAKE_FORMAT,
            "saucepan_version": __version__,
            "openvdb_version": _core.openvdb_version(),
            "scene": {"path": str(Path(sc.source).resolve()) if sc.source != "<scene>" else sc.source,
                      "name": sc.name, "sha256": digest},
            "settings": {
                "fps": sc.fps, "frame_start": sc.frame_start, "frame_end": sc.frame_end,
                "threads": threads or _core.openmp_max_threads(), "cell_size": sc.data["domain"]["cell_size"],
                "domain": {"min": list(sc.data["domain"]["min"]), "max": list(sc.data["domain"]["max"])},
                "blending": sc.data.get("blending", "nonlinear"), "checkpoint_every": sc.checkpoint_every,
                "surfacing": {"voxel_size": s.voxel_size, "smoothing_radius": s.smoothing_radius,
                              "half_width": s.half_width, "keep_volume": s.keep_volume,
                              "particle_spacing": s.particle_spacing},
                "outputs": self._kinds(),
                "mesh": {"isovalue": 0.0, "adaptivity": MESH_ADAPTIVITY},
            },
            "materials": [{"label": m.label, "name": m.name, "color": m.color, "h": m.h, "eta": m.eta,
                           "sigma_y": m.sigma_y, "density": m.density} for m in sim.materials],
            "files": {"surface": "surface_{frame:04d}.vdb", "particles": "particles_{frame:04d}.vdb",
                      "mesh": "mesh_{frame:04d}.ply",
                      "grids": ["surface", "velocity"] + [f"mix_{m.label}" for m in sim.materials],
                      "mesh_vertex_properties": ["x", "y", "z", "vx", "vy", "vz"] +
                                                [f"mix_{m.label}" for m in sim.materials]},
            "status": "baking",
            "completed": sorted(completed),
            "frames": {str(k): completed[k] for k in sorted(completed)},
            "checkpoints": [],
            "writing": None,  # the frame whose files are being written (listed, so they count as the bake's)
        }

    def _save_manifest(self, manifest: dict, sync_by: float | None = None) -> None:
        _write_atomic(self.out / MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode(), sync_by=sync_by)

    def _save_manifest_quietly(self, manifest: dict, sync_by: float | None = None) -> None:
        try:
            self._save_manifest(manifest, sync_by)
        except OSError:
            pass

    def _intact(self, completed: dict) -> str:
        done = sorted(completed) if completed else []
        if not done:
            return "no frame was finished"
        return f"finished frames {done[0]}-{done[-1]} are intact" if len(done) == done[-1] - done[0] + 1 \
            else f"{len(done)} finished frames are intact"

    def _failed(self, manifest: dict, why: str, completed: dict) -> str:
        manifest["status"] = "failed"
        manifest["error"] = why
        self._save_manifest_quietly(manifest)
        return f"{why}; {self._intact(completed)}; --resume continues once it is fixed"

    def _install_signals(self):
        """SIGTERM and SIGINT both stop the bake as Ctrl-C does. SIGINT too: a process started in the background
        by a shell without job control inherits SIGINT ignored, and Python then never raises KeyboardInterrupt, so
        a parent's explicit SIGINT (the add-on's cancel, a test, a pipeline) did nothing. A second signal while the
        bake stops is ignored: the stop is under way (and bounded by stop_seconds), and cutting it short could leave
        bake.json unwritten."""
        if threading.current_thread() is not threading.main_thread():
            return None

        def on_stop(signum, frame):
            if self._stop_at is not None:
                return
            self._stop_at = time.monotonic()
            if self._polling:
                # _call waits for its worker: pass the stop on now, and let the wait see the worker end. Raised
                # there, KeyboardInterrupt could land inside threading.Event.wait's lock handling and leave it
                # broken ("release unlocked lock"), an internal error instead of a stop
                self._token.cancel()
                if self._sim is not None:
                    self._sim.cancel()
                return
            raise KeyboardInterrupt

        previous = {}
        for sig, handler in ((signal.SIGTERM, on_stop), (signal.SIGINT, on_stop)):
            try:
                previous[sig] = signal.signal(sig, handler)
            except (ValueError, OSError):
                pass
        return previous

    def _restore_signals(self, previous) -> None:
        restore_signals(previous)


def interrupt_on_terminate() -> dict:
    """SIGTERM, and SIGINT even if this process inherited it ignored, raise KeyboardInterrupt in the main thread, as
    Ctrl-C does: the command line's bake from its start, so that a stop while a large scene is read ends alike (exit
    status 130). Returns the handlers it replaced, for restore_signals (none off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def on_term(signum, frame):
        raise KeyboardInterrupt

    return {signal.SIGTERM: signal.signal(signal.SIGTERM, on_term),
            signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler)}


def restore_signals(previous: dict) -> None:
    """Put back the handlers interrupt_on_terminate (or Baker.run) replaced."""
    for sig, handler in (previous or {}).items():
        signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


def end_process_now(code: int) -> None:
    """Flush stdout and stderr and end the process at once with @a code (os._exit): after a bounded stop that left a
    step running in a worker thread (Baker.abandoned), which must not outlive the bake. Whatever file that step was
    writing stays under its temporary name, which clear_bake and the next bake of the frame replace."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def bake(scene: Scene | str | Path, out: str | Path | None = None, **kw) -> BakeResult:
    """Bake ``scene`` into ``out``; see :class:`Baker` for the options."""
    return Baker(scene, out, **kw).run()
