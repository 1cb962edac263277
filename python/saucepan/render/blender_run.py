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

SCRIPT = "render_bake.py"       # in the add-on's folder
#: The record of a render into a folder, beside its images (render_bake).
RENDER_RECORD = "render.json"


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


def run_blender(cmd: list[str], env: dict, log_path: Path, exe: str,
                on_frame: Callable[[dict], None]) -> tuple[dict, int]:
    """Run @a cmd, its output into @a log_path; @a on_frame gets each SAUCEPAN_FRAME record as it comes. Returns
    the SAUCEPAN_INFO record and the exit status; InputError, naming the log, if the render failed."""
    from collections import deque

    info: dict = {}
    error = ""
    lines: deque[str] = deque(maxlen=20)
    try:
        log = open(log_path, "w", encoding="utf-8")
    except OSError as e:
        raise InputError(f"--out {log_path.parent}: cannot write Blender's log there ({e.strerror or e})") from None
    with log:
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                    errors="replace")
        except OSError as e:
            raise InputError(f"--blender {exe}: cannot run it ({e.strerror or e})") from None
        with proc:  # closes the pipe however this ends
            try:
                for line in proc.stdout:
                    log.write(line)
                    lines.append(line.rstrip("\n"))
                    if line.startswith("SAUCEPAN_INFO "):
                        info = json.loads(line.split(" ", 1)[1])
                    elif line.startswith("SAUCEPAN_FRAME "):
                        on_frame(json.loads(line.split(" ", 1)[1]))
                    elif line.startswith("SAUCEPAN_ERROR "):
                        error = line.split(" ", 1)[1].strip()
                rc = proc.wait()
            except BaseException:  # Ctrl-C: Blender stops too
                proc.kill()
                raise
    if rc != 0 or error:
        if not error:
            tail = [ln for ln in lines if ln.strip()][-3:]
            error = " / ".join(tail) or f"exit status {rc}, no output"
        raise InputError(f"--blender {exe}: the render failed: {error} (Blender's output: {log_path})")
    return info, rc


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
