"""Baking a scene into a folder of OpenVDB frames: what ``saucepan bake``, ``saucepan wedge`` and the Blender add-on
run. The folder's format is :mod:`saucepan.cache.folder`'s.

Nothing is lost: every file is written under a temporary name and renamed; bake.json is rewritten (atomically)
after each frame; Ctrl-C, SIGTERM or cancel() stop whatever step runs (:mod:`.steps`; docs/scenes.md, "Stopping a
bake") and checkpoint the last finished frame; after a crash or kill -9, ``resume`` continues from the newest
checkpoint and writes the frames an uninterrupted bake would. A folder holding another scene's bake is refused
unless ``overwrite`` is given.

Progress goes to two optional callbacks: ``progress`` gets a :class:`~.progress.Progress` per frame (the command line
draws its bar or log lines from it), and ``events`` gets one plain dict per event, the machine-readable channel
(``saucepan bake --progress-json``, :class:`~.progress.JsonLines`).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__, _core
from ..cache.atomic import Late, write_atomic
from ..cache.checkpoint import read_checkpoint, write_checkpoint
from ..cache.folder import (BAKE_FORMAT, CHECKPOINTS, FRAME_KINDS, MANIFEST, check_bake_folder, frame_path,
                            prepare_bake_folder, whole_numbers)
from ..errors import USER_ERRORS, InputError, SaucepanError, io_message
from ..presets import Library, load_library
from ..scene import Scene, load_scene
from ..schema import MAX_FRAMES, MAX_SUBSTEPS_PER_FRAME, MAX_THREADS, time_step_message
from .memory import check_scene_memory
from .progress import PROGRESS_FORMAT, Eta, FrameRecord, Progress
from .steps import STOP_CHECKPOINT, STOP_SYNC, Steps, restore_signals

#: volumeToMesh's adaptivity for mesh_####.ply [-]: the core's default (docs/surfacing.md, Polygon output)
MESH_ADAPTIVITY = _core.MESH_ADAPTIVITY


class BakeError(SaucepanError):
    """A bake stopped: the message says why and that finished frames are intact."""


class BakeCancelled(BakeError):
    """A bake was cancelled (Ctrl-C, SIGTERM, cancel()); finished frames are intact and it can resume."""


@dataclass
class BakeResult:
    out: Path
    frames: list[int] = field(default_factory=list)   # frames written by this run
    skipped: list[int] = field(default_factory=list)  # frames already baked (resume)
    resumed_from: int | None = None                   # checkpoint frame the run started from
    manifest: dict = field(default_factory=dict)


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


def default_out(scene_path: str | Path) -> Path:
    """Where a bake goes without --out: ``<scene name>.bake`` in the current folder."""
    name = Path(scene_path).name
    if name.endswith(".json"):
        name = name[: -len(".json")]
    return Path.cwd() / f"{name}.bake"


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
        self.steps = Steps(stop_seconds)  # runs each long step in a worker thread and carries a stop to it
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                    or not 1 <= threads <= MAX_THREADS):
            raise InputError(f"--threads: must be a whole number from 1 to {MAX_THREADS}, got {threads!r}")

    def cancel(self) -> None:
        """Stop the bake (any thread): the running step ends, the last finished frame is checkpointed."""
        self.steps.stop()

    @property
    def stop_seconds(self) -> float | None:
        return self.steps.stop_seconds

    @property
    def abandoned(self) -> bool:
        """A bounded stop left a step running: the process must end now (end_process_now)."""
        return self.steps.abandoned

    # ---
    def check_folder(self) -> dict | None:
        """Every refusal of the bake's folder (cache.folder.check_bake_folder), writing nothing there; run() makes
        them again. For a caller that has more to say before the bake starts (saucepan main): a refusal first."""
        return check_bake_folder(self.out, self.scene.digest(), self.overwrite, self.resume)

    def run(self) -> BakeResult:
        """Bake; ``events`` hears ``error`` (then the exception propagates) however the bake stops early."""
        previous_handlers = self.steps.install_signals()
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
            restore_signals(previous_handlers)
            self.steps.sim = None

    def _emit(self, event: str, **fields) -> None:
        if self.events is not None:
            self.events({"event": event, **fields})

    def _build(self):
        """Check the whole scene and build it (meshes voxelised, fills seeded): the setup step."""
        sc = self.scene
        last = self.frames[1] if self.frames else sc.frame_end
        try:  # the whole scene is checked and built before the folder is touched (as scene check builds it)
            check_scene_memory(sc, self.library or load_library(), last, self.force)
            return sc.simulation(self.library, cancel=self.steps.token)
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
            sim = self.steps.call("setup", None, self._build)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(f"cancelled before the bake started; nothing was written in {self.out}") from None
        old = prepare_bake_folder(self.out, digest, self.overwrite, self.resume)
        out = self.out
        threads = self.threads or sim.threads
        if threads:
            sim.core.threads = threads  # the core applies it on the worker thread that advances
            _core.set_num_threads(threads)  # and this thread's, for anything else parallel on it
            self.steps.omp_threads = threads  # and every worker thread's (OpenMP's setting is per thread)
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
        manifest["checkpoints"] = sorted(set(whole_numbers(old.get("checkpoints")))) if old is not None else []
        t_begin = time.perf_counter()
        start_event = {"format": PROGRESS_FORMAT, "scene": sc.name, "out": str(out), "first": first, "last": last,
                       "total": len(todo), "particles": int(sim.num_particles),
                       "threads": threads or _core.openmp_max_threads()}
        if not todo:
            self.log(f"frames {first}-{last} are baked already in {out}")
            # a bake stopped after its last frame's files (while checkpointing) is done: bake.json says so now
            self._finish(manifest, completed)
            result.manifest = manifest
            self._emit("start", **start_event, resumed_from=None)
            self._emit("finished", frames=[], skipped=result.skipped, status=manifest.get("status"),
                       seconds=time.perf_counter() - t_begin)
            return result

        try:
            start = self.steps.call("resume", None, self._load_checkpoint, sim, manifest["checkpoints"],
                                    todo[0], digest, result)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(f"cancelled before the bake started; {self._intact(completed)} in {out}") from None
        self.steps.sim = sim.core
        if self.steps.stopped:
            sim.core.cancel()
        self._emit("start", **start_event, resumed_from=result.resumed_from)
        try:
            self._save_manifest(manifest)  # before any frame file: every file the bake writes is listed
        except OSError as e:
            raise BakeError(self._failed(manifest, io_message(e, out / MANIFEST), completed)) from None

        done = 0
        eta = Eta(len(todo))
        last_state: tuple[int, bytes] | None = None
        stop = lambda: self.steps.token.cancelled  # noqa: E731 (asked by the Python writes in the worker threads)
        try:
            for f in range(start, last + 1):
                t0 = time.perf_counter()
                steps0, bounds0 = sim.core.substeps, sim.core.dt_bound_substeps
                if f > start:
                    self._check_time_step(sim, sc.time_of(f) - sim.time, f, manifest, completed)
                    self.steps.call("stepping", f, sim.core.advance, sc.time_of(f) - sim.time)
                sim_s = time.perf_counter() - t0
                write = f in todo_set
                rec = None
                if write:
                    try:
                        manifest["writing"] = f
                        self._save_manifest(manifest)
                        rec = self._write_frame(f, sim, labels, sim_s, sim.core.substeps - steps0, t0)
                        rec.dt_bounds = {k: n - bounds0[k] for k, n in sim.core.dt_bound_substeps.items()
                                         if n > bounds0[k]}
                    except OSError as e:
                        raise BakeError(self._failed(manifest, f"frame {f}: {io_message(e, out)}", completed)) \
                            from None
                    completed[f] = rec.to_json()
                    result.frames.append(f)
                    done += 1
                need_ckpt = f > sc.frame_start and ((f - sc.frame_start) % sc.checkpoint_every == 0 or f == last)
                try:
                    last_state = (f, self.steps.call("state", f, sim.core.save_state, cancel=self.steps.token))
                    # (checkpointed by the stop, if the bake is stopped before the next frame's state)
                    if need_ckpt:
                        manifest["checkpoints"] = self.steps.call("checkpoint", f, write_checkpoint, out, f,
                                                                  digest, last_state[1], manifest["checkpoints"],
                                                                  stop)
                        last_state = None
                    if write:
                        self._list_frames(manifest, completed)
                        manifest["writing"] = None
                        manifest["status"] = "baking"
                        self._save_manifest(manifest)
                except OSError as e:
                    raise BakeError(self._failed(manifest, io_message(e, out), completed)) from None
                elapsed = time.perf_counter() - t_begin
                left = eta.add(elapsed) if write else eta.skip(elapsed)
                p = Progress(f, first, last, rec, write, elapsed, done, len(todo), left)
                if self.progress:
                    self.progress(p)
                self._emit("frame", frame=f, index=done, total=len(todo), written=write,
                           time=rec.time if rec else sim.time, substeps=rec.substeps if rec else None,
                           dt_bounds=dict(rec.dt_bounds) if rec else None,
                           particles=rec.particles if rec else int(sim.num_particles),
                           seconds=rec.wall_s if rec else None, sim_seconds=rec.sim_s if rec else None,
                           substeps_per_s=p.substeps_per_s if rec else None, elapsed_s=p.elapsed_s, eta_s=p.eta_s)
        except (_core.Cancelled, KeyboardInterrupt):
            raise BakeCancelled(self._stopped(manifest, completed, last_state, digest)) from None
        except _core.InstabilityError as e:
            raise BakeError(self._failed(manifest, f"the simulation became unstable: {e}", completed)) from None
        finally:
            self.steps.sim = None
        self._finish(manifest, completed)
        result.manifest = manifest
        self._emit("finished", frames=result.frames, skipped=result.skipped, status=manifest["status"],
                   seconds=time.perf_counter() - t_begin)
        return result

    def _finish(self, manifest: dict, completed: dict) -> None:
        """bake.json's last word: done if every frame of the scene is finished, else partial."""
        sc = self.scene
        manifest["status"] = "done" if len(completed) >= (sc.frame_end - sc.frame_start + 1) else "partial"
        try:
            self._save_manifest(manifest)
        except OSError as e:
            raise BakeError(self._failed(manifest, io_message(e, self.out / MANIFEST), completed)) from None

    def _load_checkpoint(self, sim, checkpoints: list[int], first: int, digest: str, result: BakeResult) -> int:
        """Load the newest valid checkpoint at or before frame @a first; returns the frame the bake starts from."""
        sc = self.scene
        for c in reversed(checkpoints):
            if sc.frame_start <= c <= first:
                state = read_checkpoint(self.out, c, digest, lambda: self.steps.token.cancelled)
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
        elif manifest.get("writing") is not None:
            self._remove_unfinished(manifest)
        note = ""
        if last_state is not None:
            deadline = self.steps.deadline(STOP_CHECKPOINT)
            self.steps.phase("stop-checkpoint", last_state[0])
            try:
                manifest["checkpoints"] = write_checkpoint(self.out, last_state[0], digest, last_state[1],
                                                            manifest["checkpoints"], None, deadline)
            except Late:
                kept = manifest["checkpoints"]
                note = (f"; frame {last_state[0]} was not checkpointed (it would have taken more than the stop's "
                        f"{self.stop_seconds:g} s), --resume starts from "
                        + (f"the checkpoint of frame {kept[-1]}" if kept else "the first frame"))
            except OSError:
                pass
        self._save_manifest_quietly(manifest, sync_by=self.steps.deadline(STOP_SYNC))
        return f"cancelled; {self._intact(completed)} in {self.out}; --resume continues{note}"

    def _remove_unfinished(self, manifest: dict) -> None:
        """The frame being written when the stop came is not finished, so it keeps none of its files: a file whose
        step ended just before the stop was noticed (its rename came first) is whole but belongs to no finished
        frame. ``writing`` lists them as the bake's own; it is cleared once they are gone (kept if one stays)."""
        f = manifest["writing"]
        left = False
        for kind in self._kinds():  # the kinds bake.json lists as the bake's (cache.folder.listed_files)
            try:
                frame_path(self.out, kind, f).unlink(missing_ok=True)
            except OSError:
                left = True
        if not left:
            manifest["writing"] = None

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

    # ---
    def _kinds(self) -> list[str]:
        sc = self.scene
        on = {"surface": sc.write_surface, "particles": sc.write_points, "mesh": sc.write_mesh}
        return [k for k in FRAME_KINDS if on[k]]

    def _check_time_step(self, sim, seconds: float, f: int, manifest: dict, completed: dict) -> None:
        """A collapsed time step is an error naming its cause, not a silent crawl."""
        dt = sim.core.stable_dt()
        if seconds / dt > MAX_SUBSTEPS_PER_FRAME:
            why = f"frame {f}: " + time_step_message(dt, seconds, sim.core.max_speed, self.scene.data.get("solver"),
                                                     sim.core.stable_dt_bound())
            raise BakeError(self._failed(manifest, why, completed))

    def _write_frame(self, f: int, sim, labels, sim_s: float, substeps: int, t0: float) -> FrameRecord:
        sc, out = self.scene, self.out
        x, v = sim.positions, sim.velocities
        mix = sim.dynamic_mixture
        scalars: list[str] = []
        if sim.core.has_heat:  # a `temperature` grid [K] in the surface file and a point attribute
            mix = np.hstack([mix, sim.temperatures.astype(np.float32)[:, None]])
            scalars = ["temperature"]
        surf_s = write_s = 0.0
        tok = self.steps.token
        if sc.write_surface:
            s = sc.surfacing
            r = self.steps.call("surface", f, _core.write_surface, str(frame_path(out, "surface", f)), x, v, mix,
                                labels, s.voxel_size, s.particle_spacing, s.smoothing_radius,
                                half_width=s.half_width, keep_volume=s.keep_volume, cancel=tok, scalar_names=scalars)
            surf_s, write_s = r.surfacing_s, r.write_s
        if sc.write_points:
            tw = time.perf_counter()
            self.steps.call("points", f, _core.write_points, str(frame_path(out, "particles", f)), x, v, mix, sim.ids,
                       labels, float(self.scene.data["domain"]["cell_size"]), cancel=tok, scalar_names=scalars)
            write_s += time.perf_counter() - tw
        mesh_s = 0.0
        if sc.write_mesh:  # from the surface file just written (the schema makes output.mesh need output.surface)
            tm = time.perf_counter()
            self.steps.call("mesh", f, _core.write_mesh, str(frame_path(out, "surface", f)),
                            str(frame_path(out, "mesh", f)), MESH_ADAPTIVITY, labels=labels, cancel=tok)  # mix_<label> in the materials' order
            mesh_s = time.perf_counter() - tm
        sha = self.steps.call("digest", f, state_digest, sim)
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
        write_atomic(self.out / MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode(), sync_by=sync_by)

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


def bake(scene: Scene | str | Path, out: str | Path | None = None, **kw) -> BakeResult:
    """Bake ``scene`` into ``out``; see :class:`Baker` for the options."""
    return Baker(scene, out, **kw).run()
