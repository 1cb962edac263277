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
import math
import os
import re
import stat
from pathlib import Path

from ..errors import InputError, bad_path_message, is_bad_path, short_path
from ..schema.fields import json_depth, probe_writable
from ..schema.limits import MAX_JSON_DEPTH
from .checkpoint import CHECKPOINTS, checkpoint_path, is_our_checkpoint

BAKE_FORMAT = "saucepan.bake/1"
MANIFEST = "bake.json"
#: Every kind of frame file, in the order a frame writes them; frame_path gives each its suffix.
FRAME_KINDS = ("surface", "particles", "mesh")
_SUFFIX = {"surface": ".vdb", "particles": ".vdb", "mesh": ".ply"}
_FRAME_FILE = re.compile(r"^(surface|particles|mesh)_(-?\d+)\.(?:vdb|ply)$")  # frame_path's names (and near misses)

__all__ = ["BAKE_FORMAT", "MANIFEST", "CHECKPOINTS", "FRAME_KINDS", "frame_path", "read_record", "read_manifest",
           "open_bake", "check_bake_folder", "prepare_bake_folder",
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
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{p}: not a readable {what} ({e}); {advice}") from None
    depth = json_depth(text)  # before json.loads, which recurses once per level
    if depth > MAX_JSON_DEPTH:
        raise InputError(f"{p}: not a readable {what} (its JSON is nested too deeply: {depth} levels of lists and "
                         f"objects, at most {MAX_JSON_DEPTH}); {advice}")
    try:
        r = json.loads(text)
    except (ValueError, RecursionError) as e:
        why = "nested too deeply" if isinstance(e, RecursionError) else e
        raise InputError(f"{p}: not a readable {what} ({why}); {advice}") from None
    if not isinstance(r, dict) or r.get("format") != fmt:
        raise InputError(f"{p}: not a {fmt} {what.split()[-1]}; {advice}")
    return r


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


# What each field of bake.json must be, by its path: a test and its words. Absent fields are allowed (a bake of an
# earlier version, or a record written by hand for a reader, may lack them); a field present is what the bake writes.
_STRING = (lambda v: isinstance(v, str), "a string")
_OBJECT = (lambda v: isinstance(v, dict), "an object")
_NUMBER = (_is_number, "a finite number")
_POSITIVE = (lambda v: _is_number(v) and v > 0, "a number > 0")
_WHOLE = (_is_int, "a whole number")
_WHOLES = (lambda v: isinstance(v, list) and all(_is_int(x) for x in v), "a list of whole numbers")
_STRINGS = (lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v), "a list of strings")
_POINT = (lambda v: isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v), "a list of 3 numbers")
MANIFEST_SHAPE: dict[str, tuple] = {
    "saucepan_version": _STRING, "openvdb_version": _STRING, "status": _STRING, "error": _STRING,
    "scene": _OBJECT, "scene.path": _STRING, "scene.name": _STRING, "scene.sha256": _STRING,
    "settings": _OBJECT, "settings.fps": _POSITIVE, "settings.frame_start": _WHOLE, "settings.frame_end": _WHOLE,
    "settings.threads": _WHOLE, "settings.cell_size": _POSITIVE, "settings.checkpoint_every": _WHOLE,
    "settings.domain": _OBJECT, "settings.domain.min": _POINT, "settings.domain.max": _POINT,
    "settings.blending": _STRING, "settings.outputs": _STRINGS, "settings.mesh": _OBJECT,
    "settings.surfacing": _OBJECT, "settings.surfacing.voxel_size": _POSITIVE,
    "settings.surfacing.smoothing_radius": _NUMBER, "settings.surfacing.half_width": _NUMBER,
    "settings.surfacing.keep_volume": (lambda v: isinstance(v, bool), "true or false"),
    "settings.surfacing.particle_spacing": _POSITIVE,
    "materials": (lambda v: isinstance(v, list), "a list"), "files": _OBJECT,
    "completed": _WHOLES, "checkpoints": _WHOLES, "frames": _OBJECT,
    "writing": (lambda v: v is None or _is_int(v), "a whole number or null"),
}
_MATERIAL_SHAPE = {"label": _STRING, "name": _STRING, "color": _STRING, "h": _NUMBER, "eta": _NUMBER,
                   "sigma_y": _NUMBER, "density": _NUMBER}
_FRAME_SHAPE = {"frame": _WHOLE, "time": _NUMBER, "substeps": _WHOLE, "threads": _WHOLE, "particles": _WHOLE,
                "sim_s": _NUMBER, "surfacing_s": _NUMBER, "write_s": _NUMBER, "wall_s": _NUMBER, "mesh_s": _NUMBER,
                "state_sha256": _STRING,
                # substeps by the time-step bound that set them, {"cfl": 98, "capillary": 3} (absent before it)
                "dt_bounds": (lambda v: isinstance(v, dict) and all(_is_int(n) and n >= 0 for n in v.values()),
                              "an object of whole numbers >= 0 (substeps by time-step bound)")}


def check_manifest(m: dict, path: Path) -> dict:
    """@a m, a bake.json read from @a path, if every field a reader uses has the type the bake writes; otherwise an
    InputError naming the file and the field, so that no reader meets a KeyError or TypeError in a damaged or
    hand-edited record."""
    def bad(field: str, what: str, v) -> InputError:
        got = repr(v) if len(repr(v)) <= 60 else repr(v)[:57] + "..."
        return InputError(f"{path}: {field}: must be {what}, got {got}; a bake.json is written by saucepan bake: "
                          "bake again into another folder")

    absent = object()
    for key, (ok, what) in MANIFEST_SHAPE.items():  # a parent comes before its fields: each is an object here
        node = m
        for part in key.split("."):
            node = node.get(part, absent) if isinstance(node, dict) else absent
        if node is not absent and not ok(node):  # (null too: only "writing" may be null)
            raise bad(key, what, node)
    for i, mat in enumerate(m.get("materials") or []):
        if not isinstance(mat, dict):
            raise bad(f"materials[{i}]", "an object", mat)
        for key, (ok, what) in _MATERIAL_SHAPE.items():
            if key in mat and not ok(mat[key]):
                raise bad(f"materials[{i}].{key}", what, mat[key])
    for k, rec in (m.get("frames") or {}).items():
        if not re.fullmatch(r"-?\d+", k):
            raise bad(f"frames.{k}", "keyed by frame numbers", k)
        if not isinstance(rec, dict):
            raise bad(f"frames.{k}", "an object", rec)
        for key, (ok, what) in _FRAME_SHAPE.items():
            if key in rec and not ok(rec[key]):
                raise bad(f"frames.{k}.{key}", what, rec[key])
    return m


def read_manifest(out: str | Path) -> dict | None:
    """The folder's bake.json, or None if it has none; InputError if it is not one of ours or a field has the wrong
    type (check_manifest)."""
    path = Path(out) / MANIFEST
    m = read_record(path, BAKE_FORMAT, "bake manifest",
                    "saucepan deletes and replaces only the files a bake.json lists, so bake into another folder")
    return check_manifest(m, path) if m is not None else None


class NoBake(InputError):
    """A folder that holds no bake (no bake.json), or no folder at all."""


def open_bake(bake_dir: str | Path) -> tuple[Path, dict]:
    """The one way every reader of a bake (measure, preview, render, wedge, the add-on) opens its folder: the folder
    and its bake.json. NoBake if there is no such folder or it holds no bake.json, InputError if its bake.json is not
    one of ours."""
    bake_dir = Path(bake_dir)
    try:
        try:
            is_folder = stat.S_ISDIR(os.stat(bake_dir).st_mode)
        except (FileNotFoundError, NotADirectoryError):
            is_folder = False
        if not is_folder:
            raise NoBake(f"{bake_dir}: no such bake folder")
        m = read_manifest(bake_dir)
    except OSError as e:  # a name too long, a loop of symlinks: no folder can be there
        advice = "; give a path the file system can hold" if is_bad_path(e) else ""
        raise NoBake(f"{short_path(bake_dir)}: not a bake folder ({e.strerror or e}){advice}") from None
    if m is None:
        raise NoBake(f"{bake_dir}: not a bake folder (no {MANIFEST}); give a folder that saucepan bake wrote")
    return bake_dir, m


def check_bake_folder(out: str | Path, digest: str, overwrite: bool = False, resume: bool = False) -> dict | None:
    """Every refusal of a bake of the scene of sha256 @a digest into the folder @a out (``--out``), before anything
    is written there (a probe file aside) and before any long work: a symbolic link (the folder or its
    checkpoints/: a bake writes and deletes only in its own folder), a file, a path no file system holds, a folder
    (or, if it is still to be made, its nearest existing parent) that cannot be written to, a bake.json that is not
    one of ours or (without @a overwrite) of another scene, files named like a bake's that no bake.json lists,
    (without @a resume or @a overwrite) this scene's finished frames. Returns the folder's bake.json or None."""
    out = Path(out)
    try:
        for link in (out, out / CHECKPOINTS):
            if os.path.islink(link):
                raise InputError(f"--out {out}: {link} is a symbolic link (to {os.readlink(link)}); saucepan writes "
                                 "only in a folder of its own, so give the folder itself")
        there = out
        while True:  # the folder, or the nearest parent that exists: where the bake's folder is to be made
            try:
                mode = os.stat(there).st_mode
                break
            except FileNotFoundError:
                if there.parent == there:
                    raise
                there = there.parent
        if not stat.S_ISDIR(mode):
            if there == out:
                raise InputError(f"--out {out}: is a file, not a folder")
            raise InputError(f"--out {out}: the folder is not writable ({there} is a file, not a folder)")
        probe_writable(there)
    except OSError as e:
        if is_bad_path(e):
            raise InputError(bad_path_message(e, out, "--out")) from None
        raise InputError(f"--out {out}: the folder is not writable ({e.strerror or e})") from None
    if there != out:
        return None
    # Only our own files are ever deleted or replaced: those the folder's bake.json lists. An unreadable
    # bake.json lists nothing, so it is refused even with --overwrite (read_manifest's InputError).
    old = read_manifest(out)
    scene = old.get("scene") if old is not None and isinstance(old.get("scene"), dict) else {}
    if old is not None and scene.get("sha256") != digest and not overwrite:
        raise InputError(f"--out {out}: holds the bake of another scene ('{scene.get('name', '?')}', "
                         f"{scene.get('path', '?')}); pass --overwrite to replace it or bake into another folder")
    strangers = unlisted_bake_names(out, set(listed_files(out, old)) if old is not None else set())
    if strangers:
        names = ", ".join(str(q.relative_to(out)) for q in strangers[:3]) + (", ..." if len(strangers) > 3 else "")
        raise InputError(f"--out {out}: holds {len(strangers)} file(s) named like a bake's ({names}) that no "
                         f"{MANIFEST} lists; saucepan never deletes or replaces files it did not write, so bake "
                         "into another folder or move them away")
    if old is not None and scene.get("sha256") == digest and not overwrite and not resume and old.get("completed"):
        done = old["completed"]
        raise InputError(f"--out {out}: already holds frames {done[0]}-{done[-1]} of this scene's bake; pass "
                         "--resume to continue it or --overwrite to bake it anew")
    return old


def prepare_bake_folder(out: str | Path, digest: str, overwrite: bool = False, resume: bool = False) -> dict | None:
    """The folder @a out made ready for a bake of the scene of sha256 @a digest, once check_bake_folder has no
    refusal (checked before anything is deleted: a refused bake leaves the folder as it was): made if it is not
    there, another scene's bake (with @a overwrite, this scene's too) cleared. Returns the bake.json of this scene's
    bake to continue, or None."""
    out = Path(out)
    old = check_bake_folder(out, digest, overwrite, resume)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {out}: the folder is not writable ({e.strerror or e})") from None
    if old is not None and (old.get("scene", {}).get("sha256") != digest or overwrite):
        clear_bake(out)
        return None
    return old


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
