"""A render of a bake, start to end: the frames and the outputs checked (a folder's files are the render's own:
record.py), the shot planned (camera.py), Blender run on the job (blender_run.py) into a fresh folder of its own,
every image checked, the contact sheet drawn (sheet.py), and only then the images renamed into place and the
record render.json written, so that a render that fails or is stopped leaves the folder as it was, and one that is
up to date need not run again."""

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
from .blender_run import RenderProgress, blender_command, blender_env, render_key, run_blender
from .camera import plan
from .frames import DEFAULT_COUNT, default_frames, ranges, surface_frames, with_sauce
from .record import LOG, OWN_NAME, RENDER_RECORD, SHEET, RenderRecord, check_ownership, read_render_record
from .sheet import render_sheet
from .stage import close_stage, make_stage, remove_stale_stages

DEFAULT_SAMPLES = 32            # Cycles samples per pixel
DEFAULT_RESOLUTION = (640, 480)  # [px]
MAX_SAMPLES = 65536
MIN_SIDE, MAX_SIDE = 16, 8192   # an image's sides [px]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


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
    log: Path | None = None              # Blender's output (a folder's blender.log; none for a single .png)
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


class RenderStopped(KeyboardInterrupt):
    """A render stopped (SIGINT or SIGTERM) after its Blender was ended and its own temporary files removed; its
    message says what was stopped and what is intact, for the command line's one line (exit status 130)."""


def outputs(out: Path | None, bake_dir: Path, frames: Sequence[int], sheet: bool) -> tuple[list[Path], Path | None]:
    """The frames' PNGs and the contact sheet's (None for a single .png, or without @a sheet)."""
    images, sheet_path, _ = _outputs(out, bake_dir, frames, sheet)
    return images, sheet_path


def _outputs(out: Path | None, bake_dir: Path, frames: Sequence[int],
             sheet: bool) -> tuple[list[Path], Path | None, Path | None]:
    """The frames' PNGs, the contact sheet's and the folder they go to (None for a single .png)."""
    if out is None:
        out = bake_dir / "render"
        if out.is_symlink():
            raise InputError(f"--out {out}: is a symlink; saucepan render never writes through one; give --out")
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
        if out.is_symlink() or (out.exists() and not out.is_file()):
            raise InputError(f"--out {out}: is {'a symlink' if out.is_symlink() else 'not a file'}; saucepan render "
                             "replaces only a file there; give another .png")
        return [out], None, None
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
    return [out / f"frame_{f:04d}.png" for f in frames], (out / SHEET if sheet else None), out


def render_bake(bake_dir: str | Path, frames: Sequence[int] | None = None, out: str | Path | None = None,
                blender: str | None = None, samples: int = DEFAULT_SAMPLES,
                resolution: tuple[int, int] = DEFAULT_RESOLUTION, transparent: bool = False,
                threads: int | None = None, sheet: bool = True, log: Callable[[str], None] | None = None,
                count: int = DEFAULT_COUNT, reuse: bool = False) -> RenderResult:
    """Render ``frames`` of the bake in ``bake_dir`` (default: ``count`` evenly spread, the last included) to PNGs
    in the folder ``out`` (default ``bake_dir/render``; a .png path for one frame), and a contact sheet.

    A render into a folder records what it rendered in ``render.json`` there (:func:`render_key`, record.py), and
    replaces only the files a record lists (InputError for another file of a render's names). With ``reuse``, when
    that record matches and every image is there, nothing is rendered again: the result says ``reused``.

    Blender renders into a fresh hidden folder beside the outputs; every image is checked there (this run wrote
    it, and it is a PNG), the contact sheet drawn, and only then are the images renamed into place: a failure
    (InputError, Blender's output kept in a temporary log it names) or a stop (RenderStopped) leaves the outputs,
    render.json and blender.log as they were."""
    from ..blender import ADDON_MODULE, find_blender

    t0 = time.perf_counter()
    check_samples(samples)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise InputError(f"--threads: must be a whole number >= 1, got {threads}")
    w, h = check_resolution(resolution)
    bake_dir, m = open_bake(bake_dir)  # (a name too long, a loop of symlinks: its InputError too)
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
    try:
        images, sheet_path, folder = _outputs(Path(out) if out is not None else None, bake_dir, frames, sheet)
    except OSError as e:  # a name too long, a loop of symlinks on the way
        raise InputError(f"--out {out}: not a path a render can write to ({e.strerror or e})") from None
    old = read_render_record(folder) if folder is not None else None
    if folder is not None:
        check_ownership(folder, [p.name for p in images] + ([SHEET] if sheet_path else []) + [LOG], old)
    job = plan(bake_dir, m, frames, (w, h), transparent)
    job.update(addon=ADDON_MODULE, bake=str(bake_dir.resolve()), frames=list(frames),
               outputs=[str(p.resolve()) for p in images], samples=samples, threads=threads or 0)
    key = render_key(job, exe, [frame_path(bake_dir, "surface", f) for f in frames])
    where = folder if folder is not None else images[0].parent
    remove_stale_stages(where)  # hidden folders of renders killed there (kill -9): ours, and no render holds them
    if reuse and old is not None and old.status == "complete" and old.key == key and all(
            p.is_file() and old.owns(p.name) for p in [*images, *([sheet_path] if sheet_path else [])]):
        return RenderResult(frames=list(frames), images=images, sheet=sheet_path, seconds=time.perf_counter() - t0,
                            frame_seconds=list(old.frame_seconds), blender=exe, version=old.version,
                            denoiser=old.denoiser, log=folder / LOG, reused=True)
    try:
        stage, held = make_stage(where)
    except OSError as e:
        raise InputError(f"--out {out if out is not None else where}: cannot write there ({e.strerror or e})") \
            from None
    try:
        fd, name = tempfile.mkstemp(prefix="saucepan-blender-", suffix=".log")
        os.close(fd)
    except OSError as e:
        close_stage(stage, held)
        raise InputError(f"{tempfile.gettempdir()}: cannot write Blender's log there ({e.strerror or e})") from None
    log_path, progress, moving = Path(name), RenderProgress(), False
    staged = [stage / p.name for p in images]
    try:
        def on_frame(rec):  # its image is renamed into place once every frame is rendered
            if log:
                log(f"rendered frame {rec['frame']} ({len(progress.frames)}/{len(frames)}) in {rec['seconds']:.1f} s")

        with tempfile.TemporaryDirectory(prefix="saucepan-render-") as tmp:
            tmp = Path(tmp)
            job_file = tmp / "job.json"
            job_file.write_text(json.dumps(dict(job, outputs=[str(p) for p in staged]), indent=1), encoding="utf-8")
            info, _ = run_blender(blender_command(exe, job_file), blender_env(tmp), log_path, exe, on_frame,
                                  progress)
        check_images(exe, frames, staged, images, log_path)
        result = RenderResult(frames=list(frames), images=images, sheet=None, seconds=0.0,
                              frame_seconds=[r["seconds"] for r in progress.frames], blender=exe,
                              version=info.get("blender", "?"), denoiser=info.get("denoiser", "?"),
                              log=folder / LOG if folder is not None else None)
        if sheet_path is not None:
            render_sheet(staged, frames, stage / SHEET, m, what=f"--blender {exe}")
            result.sheet = sheet_path
        moving = True
        if folder is None:
            os.replace(staged[0], images[0])
        else:
            try:
                _move_in(folder, stage, images, sheet_path, log_path, old, key, frames, result)
            except OSError as e:
                raise InputError(f"--out {folder}: cannot write there ({e.strerror or e})") from None
        log_path.unlink()
    except KeyboardInterrupt:
        log_path.unlink(missing_ok=True)
        raise RenderStopped(_stopped(folder, images[0], len(progress.frames), frames, old, moving)) from None
    except BaseException:
        if moving:
            log_path.unlink(missing_ok=True)
        raise
    finally:
        close_stage(stage, held)
    result.seconds = time.perf_counter() - t0
    return result


def check_images(exe: str, frames: Sequence[int], staged: Sequence[Path], images: Sequence[Path],
                 log_path: Path) -> None:
    """InputError naming Blender and the image if it wrote no PNG for a frame (in the fresh folder it rendered
    into: an image there is this run's)."""
    for f, p, final in zip(frames, staged, images):
        try:
            with open(p, "rb") as fh:
                head = fh.read(len(PNG_SIGNATURE))
        except OSError:
            head = None
        if head != PNG_SIGNATURE:
            what = "wrote no image" if head is None else "wrote a file that is not a PNG"
            raise InputError(f"--blender {exe}: {what} for frame {f} ({final.name}), though it exited without an "
                             f"error; nothing was replaced (Blender's output: {log_path})")


def _move_in(folder: Path, stage: Path, images: Sequence[Path], sheet_path: Path | None, log_path: Path,
             old: RenderRecord | None, key: str, frames: Sequence[int], result: RenderResult) -> None:
    """Rename the finished render's files into @a folder. First a record that owns them all and is not complete,
    so that a stop half way leaves whole files, owned, and a record that is not reused; then the complete one."""
    if old is None:
        owned: set[str] = set()
    elif old.files is None:  # an older record: every file of a render's names is a render's
        owned = {p.name for p in folder.iterdir() if OWN_NAME.match(p.name)}
    else:
        owned = set(old.files)
    new = {p.name for p in images} | ({SHEET} if sheet_path else set()) | {LOG}
    rec = RenderRecord(files=owned | new, status="writing", frames=list(frames), version=result.version,
                       denoiser=result.denoiser, frame_seconds=result.frame_seconds)
    write_atomic(folder / RENDER_RECORD, rec.to_json())
    for p in images:
        os.replace(stage / p.name, p)
    if sheet_path is not None:
        os.replace(stage / SHEET, sheet_path)
    write_atomic(folder / LOG, log_path.read_bytes())
    rec.status, rec.key = "complete", key
    rec.files = {n for n in rec.files if (folder / n).is_file()}
    write_atomic(folder / RENDER_RECORD, rec.to_json())


def _stopped(folder: Path | None, png: Path, done: int, frames: Sequence[int], old: RenderRecord | None,
             moving: bool) -> str:
    """The stopped render's line: what was stopped, what is intact, what to do."""
    if moving and folder is not None:
        return (f"render stopped while its images were renamed into {folder}: each file there is whole, and its "
                f"render.json marks the render unfinished; run the command again to render")
    if moving:
        return f"render stopped as its image was renamed into place: {png} is whole"
    if folder is None:
        where = f"{png} is as it was"
    elif old is not None and old.frames:
        where = f"{folder} is as it was, its last render (frames {ranges(old.frames)}) intact"
    else:
        where = f"{folder} is as it was"
    return (f"render stopped after {done} of {len(frames)} frame(s), Blender ended: {where}; nothing of this render "
            f"was kept; run the command again to render")
