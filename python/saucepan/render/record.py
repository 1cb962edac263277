"""A render folder's record, ``render.json`` (format saucepan.render/1), and what a render may replace there.

A render into a folder writes only files of fixed names: ``frame_####.png``, ``contact_sheet.png``,
``blender.log`` and ``render.json``. The record lists those it wrote (``files``), so that the next render replaces
them and nothing else: a file under one of those names that the record does not list is someone else's, and the
render refuses the folder rather than replace it. The record also holds the key of what its images follow from
(blender_run.render_key) and a status: ``complete`` once every image is in place, ``writing`` while the images of
a finished render are renamed into the folder (a stop then leaves a record that owns them, and is not reused).

Records written before the format had a name (``key``, ``version``, ``denoiser``, ``frame_seconds``, no
``format``) are read as owning every file of the names above: saucepan render wrote them all.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..cache.folder import read_record
from ..errors import InputError

RENDER_FORMAT = "saucepan.render/1"
#: The record of a render into a folder, beside its images (render_bake).
RENDER_RECORD = "render.json"
LOG = "blender.log"
SHEET = "contact_sheet.png"
#: The names a render into a folder writes (and the only ones its record may list).
OWN_NAME = re.compile(r"^(frame_-?\d+\.png|contact_sheet\.png|blender\.log)$")
STATUSES = ("complete", "writing")
_ADVICE = ("saucepan render replaces only the files a render.json it wrote lists; move the file away, or give "
           "another --out")
_LEGACY = {"key": str, "version": str, "denoiser": str, "frame_seconds": list}


@dataclass
class RenderRecord:
    """What render.json says: the files it owns (None: every file of a render's names, an older record), the key
    of its images, its status, the frames rendered and Blender's version, denoiser and per-frame times [s]."""
    files: set[str] | None = field(default_factory=set)
    key: str = ""
    status: str = "complete"
    frames: list[int] = field(default_factory=list)
    version: str = "?"
    denoiser: str = "?"
    frame_seconds: list[float] = field(default_factory=list)

    def owns(self, name: str) -> bool:
        return bool(OWN_NAME.match(name)) and (self.files is None or name in self.files)

    def to_json(self) -> str:
        return json.dumps({"format": RENDER_FORMAT, "status": self.status, "key": self.key,
                           "files": sorted(self.files or ()), "frames": self.frames, "version": self.version,
                           "denoiser": self.denoiser, "frame_seconds": self.frame_seconds}, indent=1) + "\n"


def _field(path: Path, name: str, allowed: str, value) -> InputError:
    text = repr(value)
    return InputError(f"{path}: field {name!r} must be {allowed}, got {text[:60] + '...' if len(text) > 60 else text}; "
                      f"{_ADVICE}")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf")


def _legacy(path: Path) -> RenderRecord | None:
    """An older record (no format), if that is what @a path holds."""
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    if not (isinstance(d, dict) and "format" not in d and set(d) == set(_LEGACY)
            and all(isinstance(d[k], t) for k, t in _LEGACY.items()) and all(map(_number, d["frame_seconds"]))):
        return None
    return RenderRecord(files=None, key=d["key"], version=d["version"], denoiser=d["denoiser"],
                        frame_seconds=[float(s) for s in d["frame_seconds"]])


def read_render_record(folder: Path) -> RenderRecord | None:
    """The record in @a folder, None if there is none; InputError naming the file (and the field) if it is not a
    render.json saucepan wrote: not JSON, nested too deeply, another format, a field of the wrong shape, a symlink."""
    path = Path(folder) / RENDER_RECORD
    if path.is_symlink():
        raise InputError(f"{path}: is a symlink; saucepan render never writes through one; {_ADVICE}")
    if not path.exists():
        return None
    if not path.is_file():
        raise InputError(f"{path}: is not a file; {_ADVICE}")
    try:
        d = read_record(path, RENDER_FORMAT, "render record", _ADVICE)
    except InputError:
        old = _legacy(path)
        if old is None:
            raise
        return old
    files = d.get("files")
    if not isinstance(files, list) or not all(isinstance(n, str) and OWN_NAME.match(n) for n in files):
        raise _field(path, "files", "a list of the render's file names (frame_####.png, contact_sheet.png, "
                                    "blender.log)", files)
    if d.get("status") not in STATUSES:
        raise _field(path, "status", " or ".join(STATUSES), d.get("status"))
    for name in ("key", "version", "denoiser"):
        if not isinstance(d.get(name), str):
            raise _field(path, name, "a string", d.get(name))
    frames = d.get("frames")
    if not isinstance(frames, list) or not all(isinstance(f, int) and not isinstance(f, bool) for f in frames):
        raise _field(path, "frames", "a list of whole frame numbers", frames)
    secs = d.get("frame_seconds")
    if not isinstance(secs, list) or not all(map(_number, secs)):
        raise _field(path, "frame_seconds", "a list of times in seconds", secs)
    return RenderRecord(files=set(files), key=d["key"], status=d["status"], frames=list(frames),
                        version=d["version"], denoiser=d["denoiser"], frame_seconds=[float(s) for s in secs])


def check_ownership(folder: Path, names: list[str], record: RenderRecord | None) -> None:
    """InputError naming the folder and the file if a render would replace, under one of @a names, a file that is
    not its own (not listed by @a record), a symlink or a folder."""
    for name in names:
        p = Path(folder) / name
        if p.is_symlink():
            raise InputError(f"--out {folder}: {name} is a symlink; saucepan render never writes through one; "
                             f"{_ADVICE}")
        if not p.exists():
            continue
        if not p.is_file():
            raise InputError(f"--out {folder}: {name} is not a file; {_ADVICE}")
        if record is None or not record.owns(name):
            why = "no render.json there lists it" if record is None else "its render.json does not list it"
            raise InputError(f"--out {folder}: holds {name}, which saucepan render did not write ({why}); {_ADVICE}")


_RENDER_NAME = re.compile(r"frame_\d{4,}\.png")


def check_render_folder(folder: Path) -> None:
    """Before a render whose frames are not known yet (saucepan main's, chosen from a bake still to come): the same
    InputError as :func:`check_ownership` if @a folder is a symlink or not a folder, or holds, under any name a
    render writes (frame_NNNN.png, the contact sheet, blender.log), a file no render.json there lists."""
    folder = Path(folder)
    if folder.is_symlink():
        raise InputError(f"--out {folder}: is a symlink; saucepan render never writes through one; {_ADVICE}")
    if not folder.exists():
        return
    if not folder.is_dir():
        raise InputError(f"--out {folder}: is not a folder; {_ADVICE}")
    names = sorted(p.name for p in folder.iterdir() if _RENDER_NAME.fullmatch(p.name) or p.name in (SHEET, LOG))
    check_ownership(folder, names, read_render_record(folder))
