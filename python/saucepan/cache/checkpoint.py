"""Checkpoints: the solver's whole state at a frame, in ``checkpoints/frame_####.ckpt`` of a bake folder, so that a
stopped or crashed bake resumes and writes the frames an uninterrupted one would.

A checkpoint is a magic line, a JSON header (frame, scene sha256, saucepan version, the state's sha256 and length)
and the state's bytes (``_core.Simulation.save_state``). One that is damaged, torn or of another scene is ignored.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from .. import __version__
from ..schema.fields import json_depth
from ..schema.limits import MAX_JSON_DEPTH
from .atomic import sha256, write_atomic

CHECKPOINTS = "checkpoints"
MAGIC = b"SAUCEPAN-CHECKPOINT/1\n"


def checkpoint_path(out: Path, frame: int) -> Path:
    return Path(out) / CHECKPOINTS / f"frame_{frame:04d}.ckpt"


def is_our_checkpoint(path: Path) -> bool:
    """@a path starts with a checkpoint's magic line (one of ours, even if bake.json does not list it yet)."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def write_checkpoint(out: Path, frame: int, digest: str, state: bytes, listed: list[int],
                     stop: Callable[[], bool] | None = None, deadline: float | None = None) -> list[int]:
    """Write the checkpoint of @a frame and delete the older of the bake's own (@a listed: bake.json's list) but
    the last two; returns the new list. Files in checkpoints/ that the list does not name are left alone. @a stop
    and @a deadline as for write_atomic: a write cut short leaves the older checkpoints as they were."""
    header = json.dumps({"frame": frame, "scene_sha256": digest, "saucepan_version": __version__,
                         "state_sha256": sha256(state, stop, deadline), "bytes": len(state)})
    (Path(out) / CHECKPOINTS).mkdir(exist_ok=True)
    write_atomic(checkpoint_path(out, frame), (MAGIC + header.encode() + b"\n", state), stop, deadline)
    mine = sorted(set(listed) | {frame})
    for f in mine[:-2]:
        checkpoint_path(out, f).unlink(missing_ok=True)
    return mine[-2:]


def read_checkpoint(out: Path, frame: int, digest: str, stop: Callable[[], bool] | None = None) -> bytes | None:
    """The solver state of a checkpoint, or None if it is damaged or of another scene (then it is ignored); @a stop
    is asked while it is hashed (_core.Cancelled)."""
    try:
        data = checkpoint_path(out, frame).read_bytes()
        if not data.startswith(MAGIC):
            return None
        rest = data[len(MAGIC):]
        nl = rest.index(b"\n")
        text = rest[:nl].decode("utf-8")
        if json_depth(text) > MAX_JSON_DEPTH:  # before json.loads, which recurses once per level
            return None
        header = json.loads(text)
        state = rest[nl + 1:]
    except (OSError, ValueError, RecursionError):  # (UnicodeDecodeError and JSONDecodeError are ValueErrors)
        return None
    if not _header_ok(header):
        return None
    if header["scene_sha256"] != digest or header["frame"] != frame or len(state) != header["bytes"] \
            or sha256(state, stop) != header["state_sha256"]:
        return None
    return state


def _header_ok(header) -> bool:
    """A checkpoint header of the shape write_checkpoint writes (any other is a damaged checkpoint, skipped)."""
    whole = lambda v: isinstance(v, int) and not isinstance(v, bool)  # noqa: E731
    return isinstance(header, dict) and whole(header.get("frame")) and whole(header.get("bytes")) \
        and isinstance(header.get("scene_sha256"), str) and isinstance(header.get("state_sha256"), str)
