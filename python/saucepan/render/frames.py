"""Which frames of a bake to render: those with a surface file, the default spread over them, and a set of frames
as people read it (``1-5, 8, 10-12``, for messages)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..cache.folder import frame_path
from ..errors import InputError

DEFAULT_COUNT = 6               # frames rendered without --frames: evenly spread, the last included


def ranges(frames: Sequence[int]) -> str:
    """1-5, 8, 10-12"""
    out, fs = [], sorted(frames)
    i = 0
    while i < len(fs):
        j = i
        while j + 1 < len(fs) and fs[j + 1] == fs[j] + 1:
            j += 1
        out.append(f"{fs[i]}-{fs[j]}" if j > i else f"{fs[i]}")
        i = j + 1
    return ", ".join(out)


def default_frames(available: Sequence[int], count: int = DEFAULT_COUNT) -> list[int]:
    """``count`` frames spread evenly over ``available`` (sorted), the first and the last included."""
    fs = sorted(available)
    if len(fs) <= count:
        return fs
    if count == 1:
        return [fs[-1]]
    return sorted({fs[round(i * (len(fs) - 1) / (count - 1))] for i in range(count)})


def surface_frames(bake_dir: Path, m: dict) -> list[int]:
    """The bake's finished frames whose surface file is there (what the render draws); InputError if none is."""
    frames = sorted(f for f in m.get("completed", []) if isinstance(f, int)
                    and frame_path(bake_dir, "surface", f).is_file())
    if not frames:
        raise InputError(f"{bake_dir}: holds no finished frame with a surface file (surface_####.vdb; the scene's "
                         "output.surface must be true)")
    return frames


def with_sauce(m: dict, frames: Sequence[int]) -> list[int]:
    """The frames whose record says they hold particles (all of them if the records do not say)."""
    recs = m.get("frames", {}) if isinstance(m.get("frames"), dict) else {}
    kept = [f for f in frames if not isinstance(recs.get(str(f)), dict) or recs[str(f)].get("particles", 1) != 0]
    return kept or list(frames)
