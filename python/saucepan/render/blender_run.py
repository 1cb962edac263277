"""Running Blender on a render job: the command (Blender, or a Python that has Blender as the bpy module), an
environment of its own, its output followed line by line into a log, and the key that says whether a render's
images are still those its record (render.json) was written for.

Blender runs the add-on's script ``render_bake.py`` (in ``addon/``), which loads the bake through the add-on's own
import. The add-on is copied, with its saucepan_paths.json, into a temporary BLENDER_USER_SCRIPTS, and Blender runs
with ``--factory-startup`` and a temporary BLENDER_USER_CONFIG: the user's own Blender set-up is neither read nor
changed."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
from pathlib import Path
from typing import Callable, Sequence

from ..errors import InputError
from .record import RENDER_RECORD  # noqa: F401 (render.json's name, defined with its format in record.py)

SCRIPT = "render_bake.py"       # in the add-on's folder


def blender_command(exe: str, job_file: Path) -> list[str]:
    """Blender runs the add-on's script on the job; a Python (``python...``) is taken to have Blender as the bpy
    module, and runs it as a plain script."""
    from ..blender import addon_source

    script = str(addon_source() / SCRIPT)
    if Path(exe).name.startswith("python"):
        return [exe, script, "--", str(job_file)]
    return [exe, "-b", "--factory-startup", "--python-exit-code", "1", "--python", script, "--", str(job_file)]


def blender_env(tmp: Path) -> dict:
    """Blender's environment: its user scripts (with the add-on) and config in ``tmp``, nothing of the user's."""
    from ..blender import ADDON_MODULE, copy_addon

    copy_addon(tmp / "scripts" / "addons" / ADDON_MODULE)
    e = dict(os.environ)
    e.update(BLENDER_USER_SCRIPTS=str(tmp / "scripts"), BLENDER_USER_CONFIG=str(tmp / "config"),
             BLENDER_USER_DATAFILES=str(tmp / "datafiles"), BLENDER_USER_EXTENSIONS=str(tmp / "extensions"))
    return e


class RenderProgress:
    """What Blender said of the render so far: the SAUCEPAN_INFO record (its version, the denoiser) and one
    SAUCEPAN_FRAME record per rendered frame; shown by a stopped render's message."""

    def __init__(self):
        self.info: dict = {}
        self.frames: list[dict] = []


def parse_line(line: str) -> tuple[str, dict | str] | None:
    """A line of render_bake.py's protocol: ("info", {...}), ("frame", {frame, path, seconds}), ("error", text), or
    None for any other line (Blender's own output); ValueError if it starts like one and is not one."""
    kind, _, rest = line.partition(" ")
    if kind == "SAUCEPAN_ERROR":
        return "error", rest.strip()
    if kind not in ("SAUCEPAN_INFO", "SAUCEPAN_FRAME"):
        return None
    try:
        rec = json.loads(rest)
    except (ValueError, RecursionError):
        raise ValueError("not JSON") from None
    if not isinstance(rec, dict):
        raise ValueError("not a JSON object")
    if kind == "SAUCEPAN_INFO":
        return "info", {k: str(rec.get(k, "?")) for k in ("blender", "denoiser")}
    f, path, sec = rec.get("frame"), rec.get("path"), rec.get("seconds")
    if isinstance(f, bool) or not isinstance(f, int) or not isinstance(path, str) or isinstance(sec, bool) \
            or not isinstance(sec, (int, float)):
        raise ValueError("needs a whole frame, a path and seconds")
    return "frame", {"frame": f, "path": path, "seconds": float(sec)}


def run_blender(cmd: list[str], env: dict, log_path: Path, exe: str, on_frame: Callable[[dict], None],
                progress: RenderProgress | None = None) -> tuple[dict, int]:
    """Run @a cmd, its output into @a log_path; @a on_frame gets each SAUCEPAN_FRAME record as it comes (and
    @a progress keeps them). Returns the SAUCEPAN_INFO record and the exit status; InputError, naming the log, if
    the render failed or Blender printed a line of the protocol that is not one.

    Blender runs in a process group of its own: however this ends (a stop's KeyboardInterrupt too) the whole group
    is ended (blender.end_process_group), so no Blender, nor anything it started, outlives the render."""
    from collections import deque

    from ..blender import end_process_group

    progress = progress if progress is not None else RenderProgress()
    error, rc = "", -1
    lines: deque[str] = deque(maxlen=20)
    try:
        log = open(log_path, "w", encoding="utf-8")
    except OSError as e:
        raise InputError(f"{log_path}: cannot write Blender's log there ({e.strerror or e})") from None
    with log:
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    text=True, env=env, errors="replace", start_new_session=True)
        except OSError as e:
            raise InputError(f"--blender {exe}: cannot run it ({e.strerror or e})") from None
        try:
            for line in proc.stdout:
                log.write(line)
                lines.append(line.rstrip("\n"))
                try:
                    said = parse_line(line)
                except ValueError as e:
                    shown = line.strip()
                    shown = shown[:80] + "..." if len(shown) > 80 else shown
                    error = (f"it printed a malformed progress line ({e}): {shown!r}, not what saucepan's "
                             f"{SCRIPT} prints")
                    break  # not our script talking: Blender is ended below
                if said is None:
                    continue
                if said[0] == "info":
                    progress.info = said[1]
                elif said[0] == "frame":
                    progress.frames.append(said[1])
                    on_frame(said[1])
                else:
                    error = said[1]
            else:
                rc = proc.wait()
        finally:  # a stop, a failure or the end: nothing of Blender's is left running
            end_process_group(proc)
            proc.stdout.close()
    if rc != 0 or error:
        if not error:
            tail = [ln for ln in lines if ln.strip() and not ln.startswith("SAUCEPAN_")][-3:]
            error = " / ".join(tail) or f"exit status {rc}, no output"
        raise InputError(f"--blender {exe}: the render failed: {error} (Blender's output: {log_path})")
    return progress.info, rc


def render_key(job: dict, exe: str, surfaces: Sequence[Path]) -> str:
    """What a render's images follow from, as a SHA-256: the job Blender is given (frames, camera, materials, image
    size, samples, outputs), the Blender program (its path, size and modification time), this package's version,
    and each surface file's size and modification time (a re-bake rewrites them)."""
    from .. import __version__

    def stat(p: Path) -> list:
        try:
            st = Path(p).stat()
            return [str(p), st.st_size, st.st_mtime_ns]
        except OSError:
            return [str(p), None, None]

    blob = json.dumps({"job": job, "blender": stat(Path(exe).resolve()), "saucepan": __version__,
                       "surfaces": [stat(p) for p in surfaces]}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()
