"""A render of a bake, start to end: the frames and the outputs checked, the shot planned (camera.py), Blender run
on the job (blender_run.py), the contact sheet drawn (sheet.py) and the record render.json written, whole or not at
all, so that a render that is up to date need not run again."""

from __future__ import annotations

import json
import operator
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from ..cache.atomic import write_atomic
from ..cache.folder import frame_path, open_bake
from ..errors import InputError
from .blender_run import RENDER_RECORD, blender_command, blender_env, render_key, run_blender
from .camera import plan
from .frames import DEFAULT_COUNT, default_frames, ranges, surface_frames, with_sauce
from .sheet import render_sheet

DEFAULT_SAMPLES = 32            # Cycles samples per pixel
DEFAULT_RESOLUTION = (640, 480)  # [px]
MAX_SAMPLES = 65536
MIN_SIDE, MAX_SIDE = 16, 8192   # an image's sides [px]


@dataclass
class RenderResult:
    frames: list[int]
    images: list[Path]
    sheet: Path | None
    seconds: float                       # wall time of the whole render, Blender's start included [s]
    frame_seconds: list[float] = field(default_factory=list)  # per frame, as Blender timed it [s]
    blender: str = ""                    # the program
    version: str = ""                    # its version
    denoiser: str = ""
    log: Path | None = None              # Blender's output
    reused: bool = False                 # render_bake(reuse=True) found these images up to date and ran no Blender


def check_samples(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise InputError(f"--samples: must be a whole number of samples per pixel from 1 to {MAX_SAMPLES}, got {n}")
    return n


def check_resolution(resolution) -> tuple[int, int]:
    """(width, height) [px] as whole numbers, each MIN_SIDE to MAX_SIDE."""
    try:
        w, h = operator.index(resolution[0]), operator.index(resolution[1])
    except (TypeError, IndexError):
        w = h = 0
    if not (MIN_SIDE <= w <= MAX_SIDE and MIN_SIDE <= h <= MAX_SIDE):
        text = f"{resolution[0]}x{resolution[1]}" if len(resolution) > 1 else str(resolution)
        raise InputError(f"--resolution: must be WIDTHxHEIGHT in pixels, each {MIN_SIDE} to {MAX_SIDE}, e.g. "
                         f"640x480, got {text!r}")
    return w, h


def outputs(out: Path | None, bake_dir: Path, frames: Sequence[int], sheet: bool) -> tuple[list[Path], Path | None]:
    """The frames' PNGs and the contact sheet's (None for a single .png)."""
    if out is None:
        out = bake_dir / "render"
        try:
            out.mkdir(exist_ok=True)
        except OSError as e:
            raise InputError(f"--out {out}: cannot create the folder ({e.strerror or e}); give --out") from None
    out = Path(out)
    if out.suffix.lower() == ".png" and not out.is_dir():
        if len(frames) != 1:
            raise InputError(f"--out {out}: a .png holds one frame, but there are {len(frames)} to render "
                             f"({ranges(frames)}); give a folder, or one frame with --frames")
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise InputError(f"--out {out}: the folder {parent} does not exist; create it first")
        return [out], None
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder; give a folder, or a .png for one frame")
    if not out.is_dir():
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise InputError(f"--out {out}: neither a .png nor a folder, and its parent {parent} does not exist; "
                             "create it first")
        try:
            out.mkdir()
        except OSError as e:
            raise InputError(f"--out {out}: cannot create the folder ({e.strerror or e})") from None
    if not os.access(out, os.W_OK):
        raise InputError(f"--out {out}: the folder is not writable")
    return [out / f"frame_{f:04d}.png" for f in frames], (out / "contact_sheet.png" if sheet else None)


def render_bake(bake_dir: str | Path, frames: Sequence[int] | None = None, out: str | Path | None = None,
                blender: str | None = None, samples: int = DEFAULT_SAMPLES,
                resolution: tuple[int, int] = DEFAULT_RESOLUTION, transparent: bool = False,
                threads: int | None = None, sheet: bool = True, log: Callable[[str], None] | None = None,
                count: int = DEFAULT_COUNT, reuse: bool = False) -> RenderResult:
    """Render ``frames`` of the bake in ``bake_dir`` (default: ``count`` evenly spread, the last included) to PNGs
    in the folder ``out`` (default ``bake_dir/render``; a .png path for one frame), and a contact sheet.

    A render into a folder records what it rendered in ``render.json`` there (:func:`render_key`). With ``reuse``,
    when that record matches and every image is there, nothing is rendered again: the result says ``reused``."""
    from ..blender import ADDON_MODULE, find_blender

    t0 = time.perf_counter()
    check_samples(samples)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise InputError(f"--threads: must be a whole number >= 1, got {threads}")
    w, h = check_resolution(resolution)
    bake_dir, m = open_bake(bake_dir)
    available = surface_frames(bake_dir, m)
    if frames is None:
        frames = default_frames(with_sauce(m, available), count)
    else:
        frames = list(frames)
        missing = [f for f in frames if f not in set(available)]
        if missing:
            raise InputError(f"--frames: frame{'s' if len(missing) > 1 else ''} {ranges(missing)} "
                             f"{'are' if len(missing) > 1 else 'is'} not in the bake {bake_dir}, which holds "
                             f"surface frames {ranges(available)}")
    exe = find_blender(blender)
    images, sheet_path = outputs(Path(out) if out is not None else None, bake_dir, frames, sheet)
    job = plan(bake_dir, m, frames, (w, h), transparent)
    job.update(addon=ADDON_MODULE, bake=str(bake_dir.resolve()), frames=list(frames),
               outputs=[str(p.resolve()) for p in images], samples=samples, threads=threads or 0)
    log_path = (sheet_path.parent if sheet_path else images[0].parent) / "blender.log"
    record = sheet_path.parent / RENDER_RECORD if sheet_path is not None else None
    key = render_key(job, exe, [frame_path(bake_dir, "surface", f) for f in frames])
    if reuse and record is not None and all(p.is_file() for p in [*images, sheet_path]):
        try:
            old = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        if isinstance(old, dict) and old.get("key") == key:
            return RenderResult(frames=list(frames), images=images, sheet=sheet_path,
                                seconds=time.perf_counter() - t0, frame_seconds=list(old.get("frame_seconds", [])),
                                blender=exe, version=str(old.get("version", "?")),
                                denoiser=str(old.get("denoiser", "?")), log=log_path, reused=True)
    if record is not None:  # a render that stops half way must not leave the old record behind
        record.unlink(missing_ok=True)
    done: list[dict] = []

    def on_frame(rec):
        done.append(rec)
        if log:
            log(f"rendered frame {rec['frame']} ({len(done)}/{len(frames)}) in {rec['seconds']:.1f} s: {rec['path']}")

    with tempfile.TemporaryDirectory(prefix="saucepan-render-") as tmp:
        tmp = Path(tmp)
        job_file = tmp / "job.json"
        job_file.write_text(json.dumps(job, indent=1), encoding="utf-8")
        info, _ = run_blender(blender_command(exe, job_file), blender_env(tmp), log_path, exe, on_frame)
    result = RenderResult(frames=list(frames), images=images, sheet=None, seconds=0.0,
                          frame_seconds=[r["seconds"] for r in done], blender=exe, version=info.get("blender", "?"),
                          denoiser=info.get("denoiser", "?"), log=log_path)
    if sheet_path is not None:
        result.sheet = render_sheet(images, frames, sheet_path, m)
    if record is not None:  # written whole or not at all: a render stopped here leaves no half record
        write_atomic(record, json.dumps({"key": key, "version": result.version, "denoiser": result.denoiser,
                                         "frame_seconds": result.frame_seconds}, indent=1) + "\n")
    result.seconds = time.perf_counter() - t0
    return result
