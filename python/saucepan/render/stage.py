"""The hidden folder a render's images go to first (job.py renames them into place only once every frame is a PNG):
``.saucepan-render-XXXXXXXX`` beside the outputs, made fresh for each render and held by it, an exclusive lock
(flock) on the folder itself, for as long as the render runs. The lock ends with the process however it ends, so a
later render into the same place tells a folder left by a render that was killed (kill -9, a power cut: its
``finally`` never ran) from one of a render still running, and removes only the former.
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import tempfile
from pathlib import Path

PREFIX = ".saucepan-render-"
#: The names make_stage gives (tempfile.mkdtemp's: the prefix and 8 of its characters), and only those.
STAGE_NAME = re.compile(r"^\.saucepan-render-[a-z0-9_]{8}$")


def _same(fd: int, path: str) -> bool:
    """The folder open as @a fd is still the one at @a path (not removed, not swapped for another or a link)."""
    try:
        a, b = os.fstat(fd), os.lstat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def make_stage(where: Path) -> tuple[Path, int]:
    """A fresh hidden folder in @a where and the descriptor that holds its lock (close it once the folder is
    removed: close_stage). OSError if no folder can be made there."""
    for _ in range(5):
        path = tempfile.mkdtemp(prefix=PREFIX, dir=where)
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)  # (not inherited by Blender)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if _same(fd, path):
                return Path(path), fd
        except BlockingIOError:  # another render found it unheld in the instant since mkdtemp: it removes it
            pass
        os.close(fd)
    raise OSError(f"could not hold a folder of its own in {where}")


def close_stage(path: Path, fd: int | None) -> None:
    """Remove the render's hidden folder @a path, then let go of its lock @a fd."""
    shutil.rmtree(path, ignore_errors=True)
    if fd is not None:
        os.close(fd)


def remove_stale_stages(where: Path) -> list[Path]:
    """Remove the hidden folders of killed renders in @a where: folders (never a symlink, never followed) of
    exactly make_stage's names whose lock no process holds; nothing else. Returns those removed; one that cannot
    be removed is left as it is (it is hidden, and the render goes on)."""
    removed: list[Path] = []
    try:
        entries = [e for e in os.scandir(where) if STAGE_NAME.match(e.name) and e.is_dir(follow_symlinks=False)]
    except OSError:
        return removed
    for entry in entries:
        try:
            fd = os.open(entry.path, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        except OSError:  # gone, or swapped for a link since
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if _same(fd, entry.path):  # held now by this process: no render can be using it
                shutil.rmtree(entry.path)  # (symlinks inside are removed, not followed)
                removed.append(Path(entry.path))
        except OSError:  # BlockingIOError: a render running now holds it
            pass
        finally:
            os.close(fd)
    return removed
