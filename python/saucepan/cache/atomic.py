"""The one atomic writer: every file saucepan writes (frames' records, bake.json, checkpoints, wedge.json,
render.json, plots, presets, the extension zip, the add-on's scene.json) goes to a temporary name in its folder, is
fsynced and renamed into place, so a reader (or a crash, a kill -9, a full disk) sees the old file or the new one,
never half of one.

Two forms: :func:`write_atomic` for bytes in hand (in 16 MiB pieces, so that a stop or a deadline is seen between
them), and :func:`atomic_file` for a library that writes a path itself (matplotlib's savefig, zipfile).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
import time
from pathlib import Path
from typing import Callable, Iterator

from .. import _core

#: Large writes and hashes go in pieces of this many bytes (16 MiB), so that a stop is seen between them.
CHUNK = 1 << 24


class Late(Exception):
    """A write or hash that would end after its deadline (a stop's checkpoint)."""


def check_stop(stop: Callable[[], bool] | None, deadline: float | None) -> None:
    """_core.Cancelled if @a stop says so, Late once time.monotonic() is past @a deadline."""
    if stop is not None and stop():
        raise _core.Cancelled("cancelled")
    if deadline is not None and time.monotonic() > deadline:
        raise Late()


def sha256(data: bytes, stop: Callable[[], bool] | None = None, deadline: float | None = None) -> str:
    """sha256 of @a data in 16 MiB pieces, asking @a stop between them (_core.Cancelled) and watching @a deadline
    (a time.monotonic(); Late)."""
    h = hashlib.sha256()
    view = memoryview(data)
    for at in range(0, len(view), CHUNK):
        check_stop(stop, deadline)
        h.update(view[at:at + CHUNK])
    return h.hexdigest()


def fsync_by(fd: int, deadline: float) -> None:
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


def temporary_name(path: Path) -> Path:
    """The temporary name of @a path while it is written: hidden, beside it, of this process and thread (a stop's
    checkpoint may be written while a step left behind writes the same file)."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")


def write_atomic(path: str | Path, data: bytes | str | tuple[bytes, ...], stop: Callable[[], bool] | None = None,
                 deadline: float | None = None, sync_by: float | None = None) -> None:
    """Write @a data (bytes, text as UTF-8, or a tuple of bytes written one after the other) to a temporary file,
    fsync it and rename it to @a path. Big data goes in 16 MiB pieces: @a stop (asked between them) cuts the write
    short with _core.Cancelled, @a deadline (a time.monotonic()) with Late, and then no file is left; the fsync is
    waited for until @a sync_by only (default: the deadline; neither: to its end)."""
    path = Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    sync_by = deadline if sync_by is None else sync_by
    tmp = temporary_name(path)
    try:
        with open(tmp, "wb") as f:
            for part in (data if isinstance(data, tuple) else (data,)):
                view = memoryview(part)
                for at in range(0, len(view), CHUNK):
                    check_stop(stop, deadline)
                    f.write(view[at:at + CHUNK])
            f.flush()
            check_stop(stop, deadline)
            if sync_by is None:
                os.fsync(f.fileno())
            else:
                fsync_by(f.fileno(), sync_by)
        check_stop(stop, None)
        os.replace(tmp, path)
    except BaseException:
        _discard(tmp)
        raise


@contextlib.contextmanager
def atomic_file(path: str | Path, suffix: str = "") -> Iterator[Path]:
    """``with atomic_file(out) as tmp: fig.savefig(tmp)``: the body writes the temporary path it is given (ending in
    @a suffix, for libraries that choose a format by the name, e.g. ".png"); on a clean exit it is fsynced and renamed
    to @a path, on any exception (a stop too) it is deleted and @a path is as it was."""
    path = Path(path)
    tmp = temporary_name(path)
    tmp = tmp.with_name(tmp.name + suffix)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        _discard(tmp)
        raise


def _discard(tmp: Path) -> None:
    """A write that did not finish leaves no file behind."""
    try:
        tmp.unlink()
    except OSError:
        pass
