"""A bake folder: its file names, its record ``bake.json`` (format saucepan.bake/1), the one way to open it, and
deleting what a bake wrote and nothing else.

The folder holds, per frame f of the scene (4-digit padding, numbers as in the scene):

    surface_####.vdb    grids surface (level set, negative inside, metres), velocity [m/s], mix_<label> [-]
    particles_####.vdb  PointDataGrid "particles": P [m], v [m/s], id, mix_<label> [-]
    mesh_####.ply       with output.mesh: the surface as outward-facing triangles (binary PLY), per vertex x y z [m],
                        vx vy vz [m/s], mix_<label> [-] sampled from the surface file's grids
    bake.json           format saucepan.bake/1: version, scene hash, settings, materials, per-frame records
    checkpoints/        solver states every output.checkpoint_every frames (the last two are kept)

Only a bake's own files are ever deleted or replaced: those its bake.json lists (:func:`listed_files`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from ..errors import InputError
from .checkpoint import CHECKPOINTS, checkpoint_path, is_our_checkpoint

BAKE_FORMAT = "saucepan.bake/1"
MANIFEST = "bake.json"
#: Every kind of frame file, in the order a frame writes them; frame_path gives each its suffix.
FRAME_KINDS = ("surface", "particles", "mesh")
_SUFFIX = {"surface": ".vdb", "particles": ".vdb", "mesh": ".ply"}
_FRAME_FILE = re.compile(r"^(surface|particles|mesh)_(-?\d+)\.(?:vdb|ply)$")  # frame_path's names (and near misses)

__all__ = ["BAKE_FORMAT", "MANIFEST", "CHECKPOINTS", "FRAME_KINDS", "frame_path", "read_record", "read_manifest",
           "open_bake",
           "listed_files", "unlisted_bake_names", "clear_bake", "whole_numbers"]


def frame_path(out: Path, kind: str, frame: int) -> Path:
    """``out/surface_0001.vdb``, ``out/particles_0001.vdb`` or ``out/mesh_0001.ply`` (negative frames keep their
    sign: ``_-001``)."""
    return Path(out) / f"{kind}_{frame:04d}{_SUFFIX[kind]}"


def read_record(path: Path, fmt: str, what: str, advice: str) -> dict | None:
    """The JSON record at @a path (a bake.json, a wedge.json, a render.json) of format @a fmt, or None if there is
    none; InputError naming the file, what is wrong and @a advice (what to do instead) if it is not one of ours: not
    readable, not JSON, nested too deeply, not an object, another format."""
    p = Path(path)
    if not p.exists():
        return None
    try:
        r = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError) as e:
        why = "nested too deeply" if isinstance(e, RecursionError) else e
        raise InputError(f"{p}: not a readable {what} ({why}); {advice}") from None
    if not isinstance(r, dict) or r.get("format") != fmt:
        raise InputError(f"{p}: not a {fmt} {what.split()[-1]}; {advice}")
    return r


def read_manifest(out: str | Path) -> dict | None:
    """The folder's bake.json, or None if it has none; InputError if it is not one of ours."""
    return read_record(Path(out) / MANIFEST, BAKE_FORMAT, "bake manifest",
                       "saucepan deletes and replaces only the files a bake.json lists, so bake into another folder")


class NoBake(InputError):
    """A folder that holds no bake (no bake.json), or no folder at all."""


def open_bake(bake_dir: str | Path) -> tuple[Path, dict]:
    """The one way every reader of a bake (measure, preview, render, wedge, the add-on) opens its folder: the folder
    and its bake.json. NoBake if there is no such folder or it holds no bake.json, InputError if its bake.json is not
    one of ours."""
    bake_dir = Path(bake_dir)
    if not bake_dir.is_dir():
        raise NoBake(f"{bake_dir}: no such bake folder")
    m = read_manifest(bake_dir)
    if m is None:
        raise NoBake(f"{bake_dir}: not a bake folder (no {MANIFEST}); give a folder that saucepan bake wrote")
    return bake_dir, m


def whole_numbers(values) -> list[int]:
    """The whole numbers among @a values (a hand-edited or damaged bake.json may hold anything)."""
    out = []
    for v in values if isinstance(values, (list, dict)) else []:
        try:
            out.append(int(v))
        except (TypeError, ValueError):
            pass
    return out


def listed_files(out: str | Path, manifest: dict) -> list[Path]:
    """The files that @a manifest (a folder's bake.json) says its bake wrote in @a out: each recorded frame's files
    of the bake's outputs, the frame it was writing when it stopped, its checkpoints. bake.json itself is not
    included. Names are built from numbers only, so nothing outside @a out can be named."""
    out = Path(out)
    settings = manifest.get("settings") if isinstance(manifest.get("settings"), dict) else {}
    outputs = settings.get("outputs") if isinstance(settings.get("outputs"), list) else ["surface", "particles"]
    kinds = [k for k in FRAME_KINDS if k in outputs]
    frames = set(whole_numbers(manifest.get("frames"))) | set(whole_numbers(manifest.get("completed")))
    frames |= set(whole_numbers([manifest.get("writing")] if manifest.get("writing") is not None else []))
    paths = [frame_path(out, kind, f) for f in sorted(frames) for kind in kinds]
    return paths + [checkpoint_path(out, c) for c in sorted(set(whole_numbers(manifest.get("checkpoints"))))]


def unlisted_bake_names(out: Path, listed: set[Path]) -> list[Path]:
    """Files in @a out that a bake could write over (frame files, checkpoints) and that no bake.json lists."""
    found = [p for p in _frame_files(out) if p == frame_path(out, *_frame_of(p.name))]  # surface_01.vdb is not
    if (out / CHECKPOINTS).is_dir():
        for p in sorted((out / CHECKPOINTS).iterdir()):
            m = re.match(r"^frame_(-?\d+)\.ckpt$", p.name)
            if m and p == checkpoint_path(out, int(m.group(1))) and not is_our_checkpoint(p):
                found.append(p)  # (one of ours, written just before a kill -9, has our header)
    return [p for p in found if p not in listed]


def _frame_of(name: str) -> tuple[str, int]:
    m = _FRAME_FILE.match(name)
    return m.group(1), int(m.group(2))


def _frame_files(out: Path) -> list[Path]:
    return sorted(p for p in out.iterdir() if _FRAME_FILE.match(p.name)) if out.is_dir() else []


def clear_bake(out: str | Path) -> list[Path]:
    """Delete the files the folder's bake.json lists (listed_files), their temporaries, and then bake.json; nothing
    else, so a user's own files in the folder survive. A folder without bake.json is left as it is; InputError if
    its bake.json is not readable (then nothing says which files are the bake's). Returns the paths deleted."""
    out = Path(out)
    m = read_manifest(out) if out.is_dir() else None
    if m is None:
        return []
    deleted = []
    for p in listed_files(out, m):
        for q in [p, p.with_name(p.name + ".tmp"), *p.parent.glob(f".{p.name}.tmp-*")]:
            try:
                q.unlink()
                deleted.append(q)
            except FileNotFoundError:
                pass
    try:
        (out / CHECKPOINTS).rmdir()  # only if nothing else is in it
    except OSError:
        pass
    for q in [*out.glob(f".{MANIFEST}.tmp-*"), out / MANIFEST]:  # last: a clear stopped half-way can be redone
        q.unlink(missing_ok=True)
        deleted.append(q)
    return deleted
