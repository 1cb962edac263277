"""Wedge bakes: one command bakes a series of variants of a scene on Dask distributed, locally or on a cluster.

``saucepan wedge SCENE --vary PATH=V1,V2,... --out DIR`` (or ``saucepan wedge WEDGE.json --out DIR``) makes one
scene file per variant, ``DIR/variants/NNN_<slug>.json``, and bakes each into ``DIR/NNN_<slug>/`` with
``saucepan bake`` itself: the same files, bake.json, checkpoints and resume. docs/wedge.md is the manual.

The pieces:

- **The spec.** ``--vary PATH=V1,V2`` options multiply (cartesian) or, with ``--zip``, pair up; a wedge file
  (format ``saucepan.wedge/1``) gives a base scene and either value lists or explicit per-variant overrides. PATH
  is a field path in the scene's own error-message style (``emitters[0].mixture.Ho``, ``blending``,
  ``domain.cell_size``). Every variant is validated as a scene before anything is written, so a bad spec is one
  line naming the field, exit status 2, and nothing baked.
- **The engine** is Dask distributed, not a scheduler of ours: ``--scheduler local`` starts an embedded
  LocalCluster; ``tcp://HOST:PORT`` connects to a running ``dask scheduler`` and its ``dask worker`` processes.
  Each bake needs one unit of the worker resource ``saucepan`` (RESOURCE), and every worker has one (a plugin
  gives it to the workers that do not declare it), so two bakes never share a worker's cores; each bake's
  thread count is set (``--threads-per-bake``, else the worker's own thread count).
- **A task** (:func:`bake_variant`, on a worker) runs ``saucepan bake`` in a subprocess, so a crash kills the task,
  not the worker. The subprocess dies with its worker (PR_SET_PDEATHSIG: SIGTERM, which checkpoints the last
  finished frame), and a lock file in the bake folder keeps a retry from baking beside a bake still stopping.
  When a worker dies, Dask runs the task again on another one, and ``--resume`` continues from the checkpoint.
- **The record** ``DIR/wedge.json`` (format ``saucepan.wedge-result/1``, written atomically by the client): the
  base scene's sha256, each variant's overrides, status, attempts (worker, times, the checkpoint it resumed
  from), timings and bake folder, the Dask versions, and the comparison.
- **The comparison** (:func:`compare`, ``saucepan wedge compare DIR``): a contact sheet with one row per variant at
  the same frames, and each variant's front along a direction over time (:func:`saucepan.measure.measure_front`),
  into wedge.json and a matplotlib plot.

Workers need DIR at the same path (a shared filesystem); the client checks that every worker sees it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from . import __version__
from .bake import MANIFEST, _write_atomic, clear_bake, frame_path, parse_frames, read_manifest
from .errors import USER_ERRORS, InputError, SaucepanError
from .schema import (MAX_FRAMES, Field, check_section, check_simulation, field_path, read_json_file,
                     whole_number)

WEDGE_FORMAT = "saucepan.wedge/1"
RESULT_FORMAT = "saucepan.wedge-result/1"
RESULT = "wedge.json"
VARIANTS = "variants"
COMPARE = "compare"
#: More variants than this need --max-variants (a typo in a value list must not start 10,000 bakes).
MAX_VARIANTS = 1000
#: The largest --max-variants.
MAX_VARIANTS_LIMIT = 100_000
#: The worker resource one bake takes; every worker has one unit, so it runs one bake at a time.
RESOURCE = "saucepan"
#: A task waits at most this long [s] for a bake folder's lock (a bake of a dead worker still checkpointing).
LOCK_WAIT_S = 120.0
#: A cancelled bake gets this long [s] to checkpoint and stop after SIGTERM before it is killed.
STOP_WAIT_S = 60.0
LOCK = ".wedge.lock"
LOG = "bake.log"
CANCEL = ".wedge-cancel"
#: The contact sheet's frames, evenly spread over those every variant finished.
COMPARE_FRAMES = 6


class WedgeError(SaucepanError):
    """A wedge could not run as asked (a worker that cannot see the folder, a bake folder still locked)."""


# --- field paths ----------------------------------------------------------------------------------------------

_NAME = r"[A-Za-z_][A-Za-z0-9_-]*"
_PATH = re.compile(rf"^{_NAME}(?:\[\d+\])*(?:\.{_NAME}(?:\[\d+\])*)*$")
_TOKEN = re.compile(rf"({_NAME})|\[(\d+)\]")


def parse_path(text: str, where: str) -> list[str | int]:
    """``emitters[0].mixture.Ho`` as ["emitters", 0, "mixture", "Ho"]; @a where names it in errors."""
    if not isinstance(text, str) or not _PATH.match(text.strip()):
        raise InputError(f"{where}: a field path is names and [index]es joined by dots, as the scene's error "
                         f"messages write them (emitters[0].mixture.Ho, blending, domain.cell_size), got {text!r}")
    return [m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _TOKEN.finditer(text.strip())]


def format_path(tokens: Sequence[str | int]) -> str:
    out = ""
    for t in tokens:
        out = field_path(out, t)
    return out


def set_path(raw: dict, tokens: Sequence[str | int], value: Any) -> None:
    """Set the field at @a tokens of the scene @a raw (in place). Objects on the way that the scene omits are made
    (``surfacing.voxel_size`` in a scene without ``surfacing``); list items must exist. The scene's validator then
    judges the field: an unknown name is its "unknown field" error."""
    node: Any = raw
    where = ""
    for i, tok in enumerate(tokens):
        last = i == len(tokens) - 1
        here = field_path(where, tok)
        if isinstance(tok, int):
            if not isinstance(node, list):
                raise InputError(f"{here}: {where} is not a list in the base scene, so it has no item [{tok}]")
            if not 0 <= tok < len(node):
                raise InputError(f"{here}: no such item: the base scene's {where} has {len(node)} "
                                 f"item{'s' if len(node) != 1 else ''}")
            if last:
                node[tok] = copy.deepcopy(value)
                return
        else:
            if not isinstance(node, dict):
                kind = "a list" if isinstance(node, list) else f"the value {node!r}"
                raise InputError(f"{here}: {where or 'the scene'} is {kind} in the base scene, not an object with "
                                 "fields")
            if last:
                node[tok] = copy.deepcopy(value)
                return
            if tok not in node:
                if isinstance(tokens[i + 1], int):
                    raise InputError(f"{field_path(here, tokens[i + 1])}: no such item: the base scene has no {here}")
                node[tok] = {}
        node = node[tok]
        where = here


# --- values on the command line -------------------------------------------------------------------------------

def split_values(text: str) -> list[str]:
    """Split at the commas outside brackets, braces and quotes: ``[0,0,-9.81],[0,0,-4.9]`` is two values."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch == '"':
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    parts.append(cur)
    return parts


def parse_value(text: str) -> Any:
    """A value as JSON (numbers, true, false, null, "quoted", [lists], {objects}); otherwise the text itself, so
    ``blending=linear`` needs no quotes."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_vary(text: str) -> tuple[str, list[Any]]:
    """``--vary PATH=V1,V2,...`` as (PATH, [values])."""
    if not isinstance(text, str) or "=" not in text:
        raise InputError(f"--vary {text}: must be PATH=V1,V2,... (e.g. emitters[0].mixture.Ho=0,50,100)")
    path, _, values = text.partition("=")
    path = path.strip()
    tokens = parse_path(path, f"--vary {path}")
    path = format_path(tokens)
    if not values.strip():
        raise InputError(f"--vary {path}: the value list is empty; give at least one value, e.g. {path}=V1,V2")
    items = split_values(values)
    for i, item in enumerate(items):
        if not item.strip():
            raise InputError(f"--vary {path}: value {i + 1} of {len(items)} is empty, in {values!r}")
    return path, [parse_value(item.strip()) for item in items]


# --- the spec -------------------------------------------------------------------------------------------------

WEDGE: dict[str, Field] = {  # a wedge file's fields (saucepan.wedge/1), in the documented order
    "format": Field("string", choices=(WEDGE_FORMAT,), doc="the format and its version"),
    "name": Field("string", default=lambda got: got["file_stem"], doc="display name (default the file's name)"),
    "description": Field("string", default="", doc="free text"),
    "base": Field("string", check=bool, allowed="a path to a scene file, relative to the wedge file",
                  doc="the scene every variant starts from"),
    "frames": Field("any", default=None, doc="[A, B]: the frames every variant bakes (default the base scene's)"),
    "vary": Field("any", default=None, doc="value lists: [{path, values}], multiplied (or paired with zip)"),
    "zip": Field("bool", default=False, doc="pair the value lists up instead of multiplying them"),
    "variants": Field("any", default=None, doc="explicit variants: [{name, set: {path: value}}]"),
}


@dataclass
class Variant:
    """One variant: its index, folder name (NNN_<slug>), overrides (field path -> value) and scene."""

    index: int
    name: str
    overrides: dict
    raw: dict            # the variant's scene file, as written to DIR/variants/
    digest: str          # Scene.digest(): what shapes its frames (bake.json's scene sha256)

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={json.dumps(v)}" for k, v in self.overrides.items()) or "the base scene"


@dataclass
class Wedge:
    name: str
    description: str
    source: str                     # the wedge file, or "command line"
    base_path: Path
    base_digest: str                # the base scene's Scene.digest()
    base_file_sha256: str           # sha256 of the base scene file's bytes
    mode: str                       # cartesian, zip or variants
    vary: list                      # [(path, values)] of cartesian and zip
    variants: list[Variant]
    frames: tuple[int, int] | None  # None: each variant's own range

    @property
    def identity(self) -> str:
        """What makes a wedge this wedge: its variants' folder names and scenes (not the frame range, which a
        --resume may extend)."""
        text = json.dumps([[v.name, v.digest] for v in self.variants], separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _slug_part(path: str, value: Any) -> str:
    key = [t for t in parse_path(path, path) if isinstance(t, str)][-1]
    if isinstance(value, str):
        return value
    if isinstance(value, bool) or value is None:
        return f"{key}-{json.dumps(value)}"
    if isinstance(value, (int, float)):
        return f"{key}{value:g}" if isinstance(value, float) else f"{key}{value}"
    if isinstance(value, list) and all(isinstance(x, (int, float, str)) for x in value):
        return f"{key}{','.join(str(x) for x in value)}"
    return f"{key}-{hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:8]}"


def slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.+-]+", "-", text).strip("-._")
    return s[:60].rstrip("-.") or "variant"


def _combinations(vary: list[tuple[str, list]], zipped: bool, max_variants: int, where: str) -> list[dict]:
    if zipped:
        n = len(vary[0][1])
        for path, values in vary[1:]:
            if len(values) != n:
                raise InputError(f"{where} {path}: {len(values)} value{'s' if len(values) != 1 else ''}, but "
                                 f"{vary[0][0]} has {n}; with zip every value list has the same length")
        count = n
    else:
        count = math.prod(len(values) for _, values in vary)
    if count > max_variants:
        why = f"{' x '.join(str(len(v)) for _, v in vary)} = {count}" if not zipped else str(count)
        raise InputError(f"{where}: the wedge has {why} variants, more than {max_variants}; pass --max-variants "
                         f"{count} to bake them all")
    paths = [p for p, _ in vary]
    rows = zip(*[v for _, v in vary]) if zipped else itertools.product(*[v for _, v in vary])
    return [dict(zip(paths, row)) for row in rows]


def _absolute_meshes(raw: dict, base_dir: Path) -> None:
    """Mesh files named relative to the base scene, made absolute: the variant files live in DIR/variants/."""
    for group in ("fills", "colliders"):
        items = raw.get(group)
        for item in items if isinstance(items, list) else []:
            if isinstance(item, dict) and isinstance(item.get("file"), str) and item["file"] \
                    and not Path(item["file"]).is_absolute():
                item["file"] = str((base_dir / item["file"]).resolve())


def _make_variant(index: int, name: str, base_raw: dict, base_dir: Path, base_name: str, overrides: dict,
                  where: str, library) -> Variant:
    from .scene import parse_scene

    raw = copy.deepcopy(base_raw)
    label = ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items()) or "the base scene"
    folder = f"{index:03d}_{slug(name)}"
    try:
        for path, value in overrides.items():
            set_path(raw, parse_path(path, path), value)
        _absolute_meshes(raw, base_dir)
        raw.setdefault("name", base_name)
        if "name" not in overrides:
            raw["name"] = f"{base_name} [wedge variant {folder}]"
        scene = parse_scene(raw, base_dir, folder)
        check_simulation(scene.data, library)
    except InputError as e:
        raise InputError(f"{where} {label} (variant {folder}): {e}") from None
    return Variant(index=index, name=folder, overrides=dict(overrides), raw=raw, digest=scene.digest())


def _check_frames(frames: tuple[int, int] | None, variants: list[Variant], where: str) -> None:
    if frames is None:
        return
    first, last = frames
    for v in variants:
        t = v.raw.get("time") or {}
        fs = t.get("frame_start", 1)
        if first < fs:
            raise InputError(f"{where}: variant {v.name} starts at frame {fs} (time.frame_start), got {first}")
        if last - fs + 1 > MAX_FRAMES:
            raise InputError(f"{where}: a bake spans at most {MAX_FRAMES} frames from the scene's first frame ({fs}), "
                             f"so the last frame is at most {fs + MAX_FRAMES - 1}, got {last}")


def _load_base(path: Path, where: str) -> tuple[dict, str, str, str]:
    """The base scene file: (raw, Scene.digest(), file sha256, display name)."""
    from .scene import load_scene

    if not path.is_file():
        raise InputError(f"{where}: no such scene file: {path}")
    scene = load_scene(path)
    return (copy.deepcopy(scene.raw), scene.digest(), hashlib.sha256(path.read_bytes()).hexdigest(),
            scene.name)


def wedge_from_scene(scene: str | Path, vary: Sequence[str], zipped: bool = False,
                     max_variants: int | None = None, frames: tuple[int, int] | None = None,
                     library=None) -> Wedge:
    """The wedge of ``saucepan wedge SCENE --vary ... [--zip]``; every variant validated."""
    from .presets import load_library

    library = library or load_library()
    base = Path(scene)
    base_raw, digest, file_sha, base_name = _load_base(base, "wedge")
    if not vary:
        raise InputError("--vary: give at least one --vary PATH=V1,V2,... (or a wedge file, docs/wedge.md)")
    pairs = [parse_vary(v) for v in vary]
    seen = set()
    for path, _ in pairs:
        if path in seen:
            raise InputError(f"--vary {path}: given twice; give each field once")
        seen.add(path)
    combos = _combinations(pairs, zipped, max_variants or MAX_VARIANTS, "--vary")
    variants = []
    for i, over in enumerate(combos):
        name = "_".join(_slug_part(p, v) for p, v in over.items())
        variants.append(_make_variant(i, name, base_raw, base.parent, base_name, over, "--vary", library))
    _check_frames(frames, variants, "--frames")
    return Wedge(name=f"{base_name}: {' x '.join(p for p, _ in pairs) if not zipped else ' + '.join(p for p, _ in pairs)}",
                 description="", source="command line", base_path=base.resolve(), base_digest=digest,
                 base_file_sha256=file_sha, mode="zip" if zipped else "cartesian", vary=pairs, variants=variants,
                 frames=frames)


def _frames_field(v: Any, where: str) -> tuple[int, int] | None:
    if v is None:
        return None
    if isinstance(v, str):
        try:
            return parse_frames(v)
        except InputError:
            raise InputError(f"{where}: must be [A, B] or \"A:B\" (inclusive, whole frame numbers), got {v!r}") from None
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            and v[0] <= v[1]):
        raise InputError(f"{where}: must be [A, B] (inclusive, whole frame numbers, A <= B), got {v!r}")
    return v[0], v[1]


def load_wedge(path: str | Path, max_variants: int | None = None, frames: tuple[int, int] | None = None,
               library=None) -> Wedge:
    """A wedge file (``saucepan.wedge/1``); @a frames (``--frames``) replaces its own. Every variant validated."""
    from .presets import load_library

    library = library or load_library()
    p = Path(path)
    raw = read_json_file(p, "wedge file")
    try:
        if not isinstance(raw, dict):
            raise InputError("a wedge file must be a JSON object")
        w = check_section(raw, "", WEDGE, context={"file_stem": p.stem})
        if (w["vary"] is None) == (w["variants"] is None):
            raise InputError("vary, variants: give one of them: value lists (vary) or explicit variants (variants)")
        base = Path(w["base"])
        base = base if base.is_absolute() else p.parent / base
        if not base.is_file():
            raise InputError(f"base: no such scene file: {base}")
        base_raw, digest, file_sha, base_name = _load_base(base, "base")
        limit = max_variants or MAX_VARIANTS
        if w["vary"] is not None:
            if not isinstance(w["vary"], list) or not w["vary"]:
                raise InputError(f"vary: must be a non-empty list of {{\"path\": PATH, \"values\": [...]}}, got "
                                 f"{w['vary']!r}")
            pairs, seen = [], set()
            for i, item in enumerate(w["vary"]):
                at = f"vary[{i}]"
                v = check_section(item, at, {"path": Field("string"), "values": Field("any")})
                path = format_path(parse_path(v["path"], f"{at}.path"))
                if path in seen:
                    raise InputError(f"{at}.path: {path} is varied twice; give each field once")
                seen.add(path)
                if not isinstance(v["values"], list) or not v["values"]:
                    raise InputError(f"{at}.values: the value list of {path} must be a non-empty list, got "
                                     f"{v['values']!r}")
                pairs.append((path, v["values"]))
            combos = _combinations(pairs, w["zip"], limit, "vary")
            variants = []
            for i, over in enumerate(combos):
                name = "_".join(_slug_part(pp, vv) for pp, vv in over.items())
                variants.append(_make_variant(i, name, base_raw, base.parent, base_name, over, "vary", library))
            mode = "zip" if w["zip"] else "cartesian"
        else:
            if w["zip"]:
                raise InputError("zip: pairs value lists (vary); explicit variants need none")
            items = w["variants"]
            if not isinstance(items, list) or not items:
                raise InputError(f"variants: must be a non-empty list of {{\"name\": NAME, \"set\": {{PATH: VALUE}}}}, "
                                 f"got {items!r}")
            if len(items) > limit:
                raise InputError(f"variants: the wedge has {len(items)} variants, more than {limit}; pass "
                                 f"--max-variants {len(items)} to bake them all")
            variants, pairs = [], []
            for i, item in enumerate(items):
                at = f"variants[{i}]"
                v = check_section(item, at, {"name": Field("string", default=None), "set": Field("any")})
                if not isinstance(v["set"], dict) or not v["set"]:
                    raise InputError(f"{at}.set: must be an object of field paths and values, e.g. "
                                     f"{{\"blending\": \"linear\"}}, got {v['set']!r}")
                over = {}
                for k, val in v["set"].items():
                    over[format_path(parse_path(k, f"{at}.set.{k}"))] = val
                name = v["name"] or "_".join(_slug_part(pp, vv) for pp, vv in over.items())
                variants.append(_make_variant(i, name, base_raw, base.parent, base_name, over, at, library))
            mode = "variants"
        own = _frames_field(w["frames"], "frames")
        _check_frames(frames or own, variants, "--frames" if frames else "frames")
    except InputError as e:
        raise InputError(f"{p}: {e}") from None
    return Wedge(name=w["name"], description=w["description"], source=str(p), base_path=base.resolve(),
                 base_digest=digest, base_file_sha256=file_sha, mode=mode, vary=pairs, variants=variants,
                 frames=frames or own)


def is_wedge_file(path: str | Path) -> bool:
    """Whether @a path is a wedge file (its JSON names a format saucepan.wedge/N) rather than a scene."""
    try:
        with open(path, encoding="utf-8") as f:
            head = f.read(4096)
    except (OSError, UnicodeDecodeError):
        return False
    return re.search(r'"format"\s*:\s*"saucepan\.wedge/', head) is not None


# --- the folder -------------------------------------------------------------------------------------------------

def read_result(out: str | Path) -> dict | None:
    """DIR/wedge.json, or None if there is none; InputError if it is not one of ours."""
    p = Path(out) / RESULT
    if not p.exists():
        return None
    try:
        r = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{p}: not a readable wedge record ({e}); saucepan replaces only what a wedge.json "
                         "lists, so use another folder") from None
    if not isinstance(r, dict) or r.get("format") != RESULT_FORMAT:
        raise InputError(f"{p}: not a {RESULT_FORMAT} record; use another folder")
    return r


def _clear_wedge(out: Path, old: dict) -> None:
    """Delete what the wedge.json @a old lists: each variant's bake (clear_bake: only the files its bake.json
    lists), its log and lock, the variant files, the comparison, and then wedge.json."""
    for v in old.get("variants") or []:
        if not isinstance(v, dict) or not isinstance(v.get("bake"), str) or "/" in v["bake"] or v["bake"] in ("", ".", ".."):
            continue
        d = out / v["bake"]
        if d.is_dir():
            clear_bake(d)
            for name in (LOG, LOCK, CANCEL):
                (d / name).unlink(missing_ok=True)
            try:
                d.rmdir()
            except OSError:
                pass
        s = v.get("scene")
        if isinstance(s, str) and s.startswith(f"{VARIANTS}/") and s.count("/") == 1:
            (out / s).unlink(missing_ok=True)
    try:
        (out / VARIANTS).rmdir()
    except OSError:
        pass
    comp = old.get("comparison") or {}
    for key in ("sheet", "front_plot"):
        s = comp.get(key)
        if isinstance(s, str) and s.startswith(f"{COMPARE}/") and s.count("/") == 1:
            (out / s).unlink(missing_ok=True)
    try:
        (out / COMPARE).rmdir()
    except OSError:
        pass
    (out / RESULT).unlink(missing_ok=True)


def _frames_done(bake_dir: Path) -> list[int]:
    try:
        m = read_manifest(bake_dir) if bake_dir.is_dir() else None
    except InputError:
        return []
    return sorted(int(f) for f in (m or {}).get("completed", []) if isinstance(f, int))


def prepare_folder(wedge: Wedge, out: Path, resume: bool, overwrite: bool) -> dict | None:
    """Check @a out before anything is written (refusals leave it as it was); with @a overwrite clear the wedge it
    holds. Returns the wedge.json to resume, or None."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    old = read_result(out) if out.is_dir() else None
    if old is None and (out / MANIFEST).exists():
        raise InputError(f"--out {out}: holds a bake ({MANIFEST}), not a wedge; give the wedge its own folder")
    if old is not None:
        same = old.get("identity") == wedge.identity
        if not same and not overwrite:
            raise InputError(f"--out {out}: holds another wedge ('{old.get('name', '?')}', "
                             f"{len(old.get('variants') or [])} variants); pass --overwrite to replace it or use "
                             "another folder")
        if same and not resume and not overwrite:
            started = [v["bake"] for v in old.get("variants") or [] if _frames_done(out / v.get("bake", "?"))]
            if started:
                raise InputError(f"--out {out}: already holds this wedge's bakes ({len(started)} of "
                                 f"{len(wedge.variants)} variants started); pass --resume to continue it or "
                                 "--overwrite to bake it anew")
        if overwrite:
            _clear_wedge(out, old)
            old = None
    for v in wedge.variants:  # a bake folder of ours that holds another scene's bake
        d = out / v.name
        m = read_manifest(d) if d.is_dir() else None
        if m is not None and (m.get("scene") or {}).get("sha256") != v.digest:
            if not overwrite:
                raise InputError(f"--out {out}: {v.name}/ holds the bake of another scene ("
                                 f"'{(m.get('scene') or {}).get('name', '?')}'); pass --overwrite to replace it")
            clear_bake(d)
    return old


def write_variants(wedge: Wedge, out: Path) -> None:
    (out / VARIANTS).mkdir(parents=True, exist_ok=True)
    for v in wedge.variants:
        p = out / VARIANTS / f"{v.name}.json"
        data = (json.dumps(v.raw, indent=1) + "\n").encode()
        if not p.is_file() or p.read_bytes() != data:
            _write_atomic(p, data)


def _versions() -> dict:
    import dask
    import distributed

    return {"dask": dask.__version__, "distributed": distributed.__version__}


def new_result(wedge: Wedge, out: Path, old: dict | None) -> dict:
    """The wedge.json of this run: what the spec says, with the records of @a old (a resumed run) kept."""
    old_variants = {v.get("name"): v for v in (old or {}).get("variants") or [] if isinstance(v, dict)}
    variants = []
    for v in wedge.variants:
        prev = old_variants.get(v.name) or {}
        variants.append({
            "index": v.index, "name": v.name, "overrides": v.overrides,
            "scene": f"{VARIANTS}/{v.name}.json", "scene_sha256": v.digest, "bake": v.name,
            "status": "pending", "frames": None, "frames_done": len(_frames_done(out / v.name)),
            "attempts": prev.get("attempts") or [], "retries": prev.get("retries", 0),
            "started": None, "finished": None, "wall_s": None, "error": None,
        })
    now = time.time()
    return {
        "format": RESULT_FORMAT,
        "saucepan_version": __version__,
        **{f"{k}_version": val for k, val in _versions().items()},
        "name": wedge.name,
        "description": wedge.description,
        "spec": {"source": wedge.source, "mode": wedge.mode,
                 "vary": [{"path": p, "values": vals} for p, vals in wedge.vary]},
        "base": {"path": str(wedge.base_path), "sha256": wedge.base_digest, "file_sha256": wedge.base_file_sha256},
        "identity": wedge.identity,
        "frames": list(wedge.frames) if wedge.frames else None,
        "created": (old or {}).get("created", now),
        "updated": now,
        "status": "starting",
        "engine": None,
        "runs": ((old or {}).get("runs") or []),
        "variants": variants,
        "comparison": (old or {}).get("comparison"),
    }


def save_result(out: Path, result: dict) -> None:
    result["updated"] = time.time()
    _write_atomic(out / RESULT, (json.dumps(result, indent=1, allow_nan=False) + "\n").encode())


# --- the task, on a worker ------------------------------------------------------------------------------------

def _take_lock(path: Path, timeout: float) -> int:
    """An exclusive flock on @a path (its descriptor); waits up to @a timeout [s] for a bake still stopping."""
    import fcntl

    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    t0 = time.monotonic()
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except BlockingIOError:
            if time.monotonic() - t0 > timeout:
                os.close(fd)
                raise WedgeError(f"{path.parent}: another process still bakes into this folder ({path.name} is "
                                 f"locked after {timeout:g} s); stop it or wait, then --resume") from None
            time.sleep(0.2)


def _task_state() -> str | None:
    """The worker's state of the task running in this thread ("executing", or "cancelled" once the client let it
    go), or None outside a worker."""
    try:
        from distributed import get_worker
        from distributed.worker import thread_state

        ts = get_worker().state.tasks.get(getattr(thread_state, "key", None))
        return ts.state if ts is not None else None
    except (ImportError, ValueError, AttributeError):
        return None


def bake_variant(job: dict) -> dict:
    """Bake one variant (a Dask task): ``saucepan bake VARIANT --out DIR/NNN --frames A:B --resume --threads M`` in a
    subprocess, with the bake's progress sent to the client as Dask events (topic ``job["topic"]``). Returns the
    attempt's record. A worker that cannot see the folder raises WedgeError; a bake stopped by a signal that was
    not a cancel (the worker is shutting down) asks Dask to run the task elsewhere (Reschedule)."""
    from distributed import Reschedule, get_worker

    worker = get_worker()
    scene, out = Path(job["scene"]), Path(job["out"])
    attempt = {"id": uuid.uuid4().hex[:12], "worker": worker.address, "host": socket.gethostname(),
               "threads": int(job.get("threads") or worker.state.nthreads or 1), "started": time.time()}

    def emit(kind: str, **fields) -> None:
        worker.log_event(job["topic"], {"kind": kind, "variant": job["index"], "attempt": attempt["id"], **fields})

    if not scene.is_file():
        raise WedgeError(f"worker {worker.address} on {attempt['host']} cannot see {scene}: every worker needs the "
                         "wedge folder at the same path, on a shared filesystem (docs/wedge.md)")
    if job.get("cancel") and Path(job["cancel"]).exists():  # the wedge was stopped before this bake began
        attempt.update(finished=time.time(), seconds=0.0, outcome="cancelled", returncode=None, resumed_from=None,
                       frames_written=[], error="the wedge was stopped before this variant began")
        return attempt
    emit("start", worker=attempt["worker"], host=attempt["host"], threads=attempt["threads"],
         time=attempt["started"])
    out.mkdir(exist_ok=True)
    lock = _take_lock(out / LOCK, float(job.get("lock_wait_s", LOCK_WAIT_S)))
    read_fd, write_fd = os.pipe()
    cmd = [sys.executable, "-m", "saucepan.wedge", "child", str(os.getpid()), "bake", str(scene), "--out", str(out),
           "--resume", "--threads", str(attempt["threads"]), "--progress-json", str(write_fd)]
    if job.get("frames"):
        cmd += ["--frames", f"{job['frames'][0]}:{job['frames'][1]}"]
    env = dict(os.environ, SAUCEPAN_PROGRESS="lines")
    cancelled = False
    events: list[dict] = []
    try:
        with open(out / LOG, "ab") as log:
            log.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} attempt {attempt['id']} on {worker.address} "
                      f"({attempt['host']}): {' '.join(cmd[5:])}\n".encode())
            log.flush()
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log, env=env,
                                    pass_fds=(write_fd, lock))
        os.close(write_fd)
        write_fd = -1
        attempt["pid"] = proc.pid

        def read_progress():
            with os.fdopen(read_fd, encoding="utf-8", errors="replace") as f:
                for line in f:
                    try:
                        e = json.loads(line)
                    except ValueError:
                        continue
                    events.append(e)
                    if e.get("event") == "start":
                        emit("bake", resumed_from=e.get("resumed_from"), total=e.get("total"),
                             first=e.get("first"), last=e.get("last"), pid=proc.pid)
                    elif e.get("event") == "frame" and e.get("written"):
                        emit("frame", frame=e.get("frame"), index=e.get("index"), total=e.get("total"),
                             seconds=e.get("seconds"), particles=e.get("particles"), time=time.time())

        reader = threading.Thread(target=read_progress, name="saucepan-wedge-progress", daemon=True)
        reader.start()
        cancel_file = Path(job["cancel"]) if job.get("cancel") else None
        while True:
            try:
                rc = proc.wait(timeout=1.0)
                break
            except subprocess.TimeoutExpired:
                pass
            if not cancelled and ((cancel_file is not None and cancel_file.exists()) or _task_state() == "cancelled"):
                cancelled = True
                proc.terminate()  # the bake checkpoints its last finished frame and exits 130
                try:
                    rc = proc.wait(timeout=STOP_WAIT_S)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    rc = proc.wait()
                break
        reader.join(timeout=10)
    finally:
        if write_fd >= 0:
            os.close(write_fd)
        os.close(lock)
    start = next((e for e in events if e.get("event") == "start"), {})
    end = next((e for e in reversed(events) if e.get("event") in ("finished", "error")), {})
    attempt.update(finished=time.time(), returncode=rc, resumed_from=start.get("resumed_from"),
                   frames_written=[e["frame"] for e in events if e.get("event") == "frame" and e.get("written")],
                   error=end.get("message") if end.get("event") == "error" else None)
    attempt["seconds"] = attempt["finished"] - attempt["started"]
    if rc == 0:
        attempt["outcome"] = "done"
    elif cancelled:
        attempt["outcome"] = "cancelled"
    elif rc == 130:  # stopped by a signal we did not send: the worker is going away; run it elsewhere
        emit("rescheduled", returncode=rc)
        raise Reschedule()
    else:
        attempt["outcome"] = "failed"
        if rc < 0:
            try:
                name = signal.Signals(-rc).name
            except ValueError:
                name = f"signal {-rc}"
            attempt["error"] = (f"the bake process was killed by {name}"
                                + (f" after: {attempt['error']}" if attempt["error"] else "")
                                + f"; its output is in {out / LOG}")
        elif not attempt["error"]:
            attempt["error"] = f"saucepan bake exited with status {rc}; its output is in {out / LOG}"
    return attempt


def _child(argv: list[str]) -> int:
    """``python -m saucepan.wedge child PPID ARGS...``: ``saucepan ARGS...`` that dies with its worker. SIGTERM on
    the parent's death (Linux PR_SET_PDEATHSIG) stops the bake as Ctrl-C does, checkpointing the last finished
    frame; a parent already gone stops it before it starts."""
    ppid = int(argv[0])
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != ppid:
        return 130
    from .cli import main

    return main(argv[1:])


# --- the engine -----------------------------------------------------------------------------------------------

def _one_bake_per_worker_plugin():
    from distributed.diagnostics.plugin import WorkerPlugin

    class OneBakePerWorker(WorkerPlugin):
        """Gives every worker that does not declare the resource one unit of it (a plain ``dask worker ADDRESS``
        does not), so that it runs one bake at a time. Also applies to workers that join later."""

        name = "saucepan-one-bake-per-worker"
        idempotent = True

        async def setup(self, worker):
            if RESOURCE not in worker.state.total_resources:
                await worker.set_resources(**{RESOURCE: 1})

    return OneBakePerWorker()


def _probe_folder(path: str, token: str, dask_worker=None) -> dict:
    """Run on each worker: can it see the probe file @a path holding @a token, and which saucepan does it run."""
    import saucepan

    try:
        seen = Path(path).read_text(encoding="utf-8") == token
        why = "" if seen else "the probe file there holds something else"
    except OSError as e:
        seen, why = False, f"{e.strerror or e}"
    return {"sees": seen, "why": why, "host": socket.gethostname(), "saucepan": saucepan.__version__,
            "python": sys.executable, "nthreads": dask_worker.state.nthreads if dask_worker is not None else None,
            "resources": dict(dask_worker.state.total_resources) if dask_worker is not None else {}}


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class Engine:
    """A Dask client: on an embedded LocalCluster (``"local"``) or on the scheduler at ``tcp://HOST:PORT``."""

    def __init__(self, scheduler: str = "local", workers: int | None = None, threads_per_bake: int | None = None):
        self.scheduler = scheduler
        self.workers = workers
        self.threads_per_bake = threads_per_bake
        self.cluster = None
        self.client = None

    def __enter__(self) -> Engine:
        import logging

        from distributed import Client, LocalCluster

        logging.getLogger("distributed").setLevel(logging.ERROR)
        if self.scheduler == "local":
            n = self.workers or default_workers()
            if self.threads_per_bake is None:
                self.threads_per_bake = max(1, default_workers() // n)
            # in-process workers (their tasks only wait for a bake subprocess), one task slot each
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=False,
                                        resources={RESOURCE: 1}, dashboard_address="127.0.0.1:0",
                                        memory_limit=0, silence_logs=logging.ERROR)
            self.client = Client(self.cluster, set_as_default=False)
        else:
            try:
                self.client = Client(self.scheduler, timeout="15s", set_as_default=False)
            except (OSError, TimeoutError) as e:
                raise InputError(f"--scheduler {self.scheduler}: cannot connect to a Dask scheduler there ({e}); "
                                 "start one with 'dask scheduler' and workers with 'dask worker ADDRESS'") from None
        self.client.register_plugin(_one_bake_per_worker_plugin())
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            try:
                self.client.close(timeout=10)
            except Exception:  # closing is best effort: the wedge's results are saved already
                pass
        if self.cluster is not None:
            try:
                self.cluster.close(timeout=10)
            except Exception:
                pass

    @property
    def dashboard(self) -> str | None:
        try:
            link = self.client.dashboard_link
        except (AttributeError, KeyError):
            return None
        return link or None

    def describe(self) -> dict:
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        return {"scheduler": self.scheduler, "address": info.get("address"), "dashboard": self.dashboard,
                "workers": [{"address": a, "name": str(w.get("name")), "nthreads": w.get("nthreads"),
                             "host": w.get("host")} for a, w in workers.items()],
                "threads_per_bake": self.threads_per_bake, "resource": RESOURCE, **_versions()}

    def check_folder(self, out: Path) -> dict:
        """Every worker present must see @a out at the same path (a probe file with a random token) and run this
        saucepan; otherwise WedgeError naming the worker. Returns each worker's answer."""
        token = uuid.uuid4().hex
        probe = out / f".saucepan-wedge-probe-{token[:12]}"
        probe.write_text(token, encoding="utf-8")
        try:
            answers = self.client.run(_probe_folder, str(probe), token, on_error="return")
        finally:
            probe.unlink(missing_ok=True)
        for addr, a in answers.items():
            if isinstance(a, BaseException):
                raise WedgeError(f"worker {addr} cannot run saucepan's wedge task ({type(a).__name__}: {a}); install "
                                 f"saucepan {__version__} in the workers' Python (docs/wedge.md)")
            if not a["sees"]:
                raise WedgeError(f"--out {out}: worker {addr} (host {a['host']}) cannot see this folder ({a['why']}): "
                                 "every worker needs the wedge folder at the same path, on a shared filesystem "
                                 "(docs/wedge.md, 'Shared folder'); nothing was baked")
            if a["saucepan"] != __version__:
                raise WedgeError(f"worker {addr} (host {a['host']}) runs saucepan {a['saucepan']} ({a['python']}), "
                                 f"this is {__version__}: the variants must bake with the same saucepan")
        return answers


# --- running a wedge --------------------------------------------------------------------------------------------

def _duration(seconds: float) -> str:
    if seconds < 10:
        return f"{seconds:.1f}s"
    seconds = int(round(seconds))
    return f"{seconds // 3600}h{seconds // 60 % 60:02d}m" if seconds >= 3600 else \
        f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


class _Recorder:
    """The client's side of a run: Dask events and task results into wedge.json (one writer, under a lock) and
    progress lines."""

    #: Frame events rewrite wedge.json at most this often [s] (a wedge of 1000 variants has a large record);
    #: every other event, and every result, rewrites it at once.
    SAVE_EVERY_S = 2.0

    def __init__(self, out: Path, result: dict, log: Callable[[str], None]):
        self.out, self.result, self.log = out, result, log
        self.lock = threading.Lock()
        self.saved = 0.0
        self.run = len(result.get("runs") or []) - 1  # this run's index in wedge.json's runs

    def _retries(self, rec: dict) -> int:
        """The attempts of this run beyond the first (those of earlier runs, continued by --resume, are not
        retries)."""
        return max(0, sum(1 for a in rec["attempts"] if a.get("run") == self.run) - 1)

    def _attempt(self, rec: dict, aid: str) -> dict:
        for a in rec["attempts"]:
            if a.get("id") == aid:
                return a
        a = {"id": aid, "outcome": "running"}
        rec["attempts"].append(a)
        return a

    def save(self) -> None:
        with self.lock:
            save_result(self.out, self.result)

    def event(self, ev) -> None:
        _, msg = ev
        try:
            self._event(msg)
        except Exception as e:  # a handler must not raise into Dask's event loop; the record stays as it was
            self.log(f"wedge: could not record an event ({type(e).__name__}: {e})")

    def _event(self, msg: dict) -> None:
        with self.lock:
            rec = self.result["variants"][int(msg["variant"])]
            kind = msg.get("kind")
            if kind == "start":
                for a in rec["attempts"]:
                    if a.get("outcome") == "running":
                        a["outcome"] = "lost"  # its worker died or left while it baked
                        a["error"] = f"worker {a.get('worker')} went away while it baked; retried"
                a = self._attempt(rec, msg["attempt"])
                a.update(worker=msg.get("worker"), host=msg.get("host"), threads=msg.get("threads"),
                         started=msg.get("time"), run=self.run)
                rec["retries"] = self._retries(rec)
                rec["status"] = "baking"
                rec["started"] = rec["started"] or msg.get("time")
                line = f"{rec['name']}: baking on {msg.get('worker')} ({msg.get('threads')} threads)"
                if rec["retries"]:
                    line += f", attempt {rec['retries'] + 1}"
            elif kind == "bake":
                a = self._attempt(rec, msg["attempt"])
                a["resumed_from"] = msg.get("resumed_from")
                rec["frames"] = [msg.get("first"), msg.get("last")]
                line = None if msg.get("resumed_from") is None else \
                    f"{rec['name']}: resumed from the checkpoint of frame {msg['resumed_from']}"
            elif kind == "frame":
                rec["frames_done"] = rec.get("frames_done", 0) + 1
                a = self._attempt(rec, msg["attempt"])
                a["frames_seen"] = a.get("frames_seen", 0) + 1
                sec = msg.get("seconds")
                line = (f"{rec['name']}: frame {msg.get('frame')} ({msg.get('index')}/{msg.get('total')}), "
                        f"{msg.get('particles'):,} particles, {sec:.2f} s" if sec is not None else
                        f"{rec['name']}: frame {msg.get('frame')}")
            elif kind == "rescheduled":
                a = self._attempt(rec, msg["attempt"])
                a["outcome"] = "lost"
                a["error"] = "the bake was stopped by a signal on its worker (shutting down); retried elsewhere"
                line = f"{rec['name']}: stopped on its worker, retried elsewhere"
            else:
                line = None
            if kind != "frame" or time.monotonic() - self.saved > self.SAVE_EVERY_S:
                save_result(self.out, self.result)
                self.saved = time.monotonic()
        if line:
            self.log(line)

    def finish(self, index: int, attempt: dict | None, error: str | None) -> None:
        with self.lock:
            rec = self.result["variants"][index]
            if attempt is not None:
                a = self._attempt(rec, attempt["id"])
                a.update(attempt, run=self.run)
                for other in rec["attempts"]:
                    if other is not a and other.get("outcome") == "running":
                        other["outcome"] = "lost"
                        other["error"] = f"worker {other.get('worker')} went away while it baked; retried"
                rec["status"] = {"done": "done", "cancelled": "cancelled"}.get(attempt["outcome"], "failed")
                rec["error"] = attempt.get("error")
            else:
                for other in rec["attempts"]:
                    if other.get("outcome") == "running":
                        other["outcome"] = "lost"
                rec["status"] = "failed"
                rec["error"] = error
            rec["retries"] = self._retries(rec)
            rec["finished"] = time.time()
            if rec.get("started"):
                rec["wall_s"] = rec["finished"] - rec["started"]
            rec["frames_done"] = len(_frames_done(self.out / rec["bake"]))
            save_result(self.out, self.result)
            status, err = rec["status"], rec["error"]
            name, retries = rec["name"], rec["retries"]
        extra = f" after {retries} retr{'y' if retries == 1 else 'ies'}" if retries else ""
        if status == "cancelled" and err and err.startswith("cancelled"):
            self.log(f"{name}: {err}")  # the bake's own words: which frames are intact
        else:
            self.log(f"{name}: {status}{extra}" + (f": {err}" if err and status != "done" else ""))


def run_wedge(wedge: Wedge, out: str | Path, scheduler: str = "local", workers: int | None = None,
              threads_per_bake: int | None = None, resume: bool = False, overwrite: bool = False,
              log: Callable[[str], None] = lambda s: None, compare_after: bool = True) -> dict:
    """Bake every variant of @a wedge into @a out on Dask; returns wedge.json as written."""
    out = Path(out).resolve()
    old = prepare_folder(wedge, out, resume, overwrite)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    t_begin = time.time()
    try:
        with Engine(scheduler, workers, threads_per_bake) as engine:
            engine.check_folder(out)
            created = False
            write_variants(wedge, out)
            result = new_result(wedge, out, old)
            info = engine.describe()
            result["engine"] = info
            result["status"] = "running"
            run = {"started": t_begin, "engine": scheduler, "workers": len(info["workers"]),
                   "threads_per_bake": engine.threads_per_bake}
            result["runs"].append(run)
            rec = _Recorder(out, result, log)
            rec.save()
            where = "an embedded LocalCluster" if scheduler == "local" else f"the Dask scheduler at {scheduler}"
            tpb = engine.threads_per_bake
            log(f"wedge '{wedge.name}': {len(wedge.variants)} variants into {out}, on {where} with "
                f"{len(info['workers'])} worker(s), one bake per worker, "
                f"{tpb if tpb else 'each worker its own number of'} thread(s) per bake")
            log(f"dask dashboard: {engine.dashboard}" if engine.dashboard else "dask dashboard: none")
            topic = f"saucepan-wedge-{uuid.uuid4().hex[:12]}"
            cancel = out / CANCEL
            cancel.unlink(missing_ok=True)
            engine.client.subscribe_topic(topic, rec.event)
            todo = []
            for v, r in zip(wedge.variants, result["variants"]):
                done = set(_frames_done(out / v.name))
                first, last = wedge.frames or ((v.raw.get("time") or {}).get("frame_start", 1),
                                               _scene_frame_end(v))
                r["frames"] = [first, last]
                if resume and done >= set(range(first, last + 1)):
                    r["status"] = "done"
                    r["frames_done"] = len(done)
                    log(f"{v.name}: frames {first}-{last} are baked already")
                    continue
                todo.append(v)
            rec.save()
            futures = {}
            from distributed import as_completed

            for v in todo:
                job = {"index": v.index, "name": v.name, "scene": str(out / VARIANTS / f"{v.name}.json"),
                       "out": str(out / v.name), "frames": list(wedge.frames) if wedge.frames else None,
                       "threads": tpb, "topic": topic, "cancel": str(cancel)}
                f = engine.client.submit(bake_variant, job, key=f"saucepan-bake-{topic[-12:]}-{v.name}",
                                         resources={RESOURCE: 1}, pure=False, priority=-v.index)
                futures[f] = v
            finished = set()
            try:
                for f in as_completed(list(futures), loop=engine.client.loop):
                    v = futures[f]
                    try:
                        rec.finish(v.index, f.result(), None)
                    except Exception as e:  # the task failed: a WedgeError of ours, or Dask's KilledWorker
                        rec.finish(v.index, None, _task_error(e))
                    finished.add(f)
            except KeyboardInterrupt:
                log("wedge: stopping: each bake checkpoints its last finished frame; --resume continues")
                cancel.write_text("cancelled\n", encoding="utf-8")
                deadline = time.time() + STOP_WAIT_S + 10
                for f, v in futures.items():
                    if f in finished:
                        continue
                    try:
                        rec.finish(v.index, f.result(timeout=max(1.0, deadline - time.time())), None)
                    except Exception as e:
                        rec.finish(v.index, None, f"stopped: {_task_error(e)}")
                        result["variants"][v.index]["status"] = "cancelled"
                with rec.lock:
                    result["status"] = "cancelled"
                    run["finished"] = time.time()
                    save_result(out, result)
                raise
            finally:
                cancel.unlink(missing_ok=True)
            time.sleep(0.5)  # the last events of the tasks (they travel apart from the results)
            engine.client.unsubscribe_topic(topic)
    except BaseException:
        if created:  # refused before anything was written: leave no empty folder behind
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    with rec.lock:
        states = [r["status"] for r in result["variants"]]
        result["status"] = "done" if all(s == "done" for s in states) else "failed" if "failed" in states else "partial"
        run["finished"] = time.time()
        run["wall_s"] = run["finished"] - t_begin
        save_result(out, result)
    if compare_after and any(r["frames_done"] for r in result["variants"]):
        try:
            compare(out, log=log)
        except USER_ERRORS as e:  # the bakes stand; say why there is no comparison
            log(f"compare: not drawn: {e}")
    return read_result(out)


def _scene_frame_end(v: Variant) -> int:
    t = v.raw.get("time") or {}
    fs = t.get("frame_start", 1)
    return t.get("frame_end", fs + 49)


def _task_error(e: BaseException) -> str:
    name = type(e).__name__
    if name == "KilledWorker":
        return (f"Dask gave up on it: every worker that ran it died ({e}); the finished frames are intact, "
                "--resume continues")
    return str(e) if isinstance(e, SaucepanError) else f"{name}: {e}"


# --- status and comparison ------------------------------------------------------------------------------------

def status(out: str | Path) -> dict:
    """wedge.json with each variant's frames read from its bake.json now (a run may be going on, or have died)."""
    out = Path(out)
    r = read_result(out) if out.is_dir() else None
    if r is None:
        raise InputError(f"{out}: not a wedge folder (no {RESULT})")
    for v in r.get("variants") or []:
        done = _frames_done(out / v.get("bake", "?"))
        v["frames_done"] = len(done)
        v["frames_baked"] = [done[0], done[-1]] if done else None
        m = None
        try:
            m = read_manifest(out / v.get("bake", "?")) if (out / v.get("bake", "?")).is_dir() else None
        except InputError:
            pass
        v["bake_status"] = (m or {}).get("status")
    return r


def _even(frames: list[int], count: int) -> list[int]:
    if len(frames) <= count:
        return list(frames)
    return [frames[round(i * (len(frames) - 1) / (count - 1))] for i in range(count)] if count > 1 else [frames[-1]]


def compare(out: str | Path, frames: Sequence[int] | None = None, direction=None, origin=None,
            count: int = COMPARE_FRAMES, log: Callable[[str], None] = lambda s: None) -> dict:
    """The comparison of a wedge's variants: ``DIR/compare/contact_sheet.png`` (one row per variant, the same
    frames: @a frames, or @a count evenly spread over those every variant finished), and each variant's front along
    @a direction from @a origin [m] over time (default: downhill on its scene's first plane collider, from under its
    first emitter) into wedge.json and ``DIR/compare/front.png``. Returns wedge.json's ``comparison``."""
    out = Path(out)
    r = status(out)
    rows = []
    for v in r["variants"]:
        d = out / v["bake"]
        m = read_manifest(d) if d.is_dir() else None
        if m and m.get("completed"):
            rows.append((v, d, m))
    if not rows:
        raise InputError(f"{out}: no variant has a finished frame yet")
    with_points = [set(f for f in m["completed"] if frame_path(d, "particles", f).exists()) for _, d, m in rows]
    if frames is not None:
        missing = [(v["name"], f) for (v, _, _), have in zip(rows, with_points) for f in frames if f not in have]
        if missing:
            name, f = missing[0]
            raise InputError(f"--frames: variant {name} has no finished frame {f} with a points file")
        chosen = list(frames)
    else:
        chosen = _even(sorted(set.intersection(*with_points)), count)
        if not chosen:
            log("contact sheet: not drawn: the variants have no finished frame with a points file in common "
                "(output.points)")
    (out / COMPARE).mkdir(exist_ok=True)
    sheet = _sheet(out, r, rows, chosen, log) if chosen else None
    fronts = _fronts(out, r, rows, direction, origin, log)
    comparison = {"frames": chosen, "sheet": f"{COMPARE}/{sheet.name}" if sheet else None,
                  "front_plot": f"{COMPARE}/front.png", "variants": [v["name"] for v, _, _ in rows],
                  "made": time.time()}
    raw = read_result(out)
    raw["comparison"] = comparison
    for v in raw["variants"]:
        if v["name"] in fronts:
            v["front"] = fronts[v["name"]]
    save_result(out, raw)
    return comparison


def _sheet(out: Path, r: dict, rows: list, chosen: list[int], log) -> Path:
    """The contact sheet: a row per variant, a column per frame of @a chosen (saucepan preview's panels)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .preview import draw_frame

    dom = (rows[0][2].get("settings") or {}).get("domain") or {}
    lo, hi = dom.get("min"), dom.get("max")
    aspect = (hi[2] - lo[2]) / (hi[0] - lo[0]) if lo and hi else 0.75
    cell = 2.0  # [inches] a panel's width
    fig, axes = plt.subplots(len(rows), len(chosen), figsize=(cell * len(chosen) + 1.6,
                                                              cell * aspect * len(rows) + 0.8), squeeze=False)
    for i, (v, d, m) in enumerate(rows):
        fps = (m.get("settings") or {}).get("fps", 50.0)
        fs = (m.get("settings") or {}).get("frame_start", 1)
        for j, f in enumerate(chosen):
            draw_frame(axes[i, j], d, m, f, title=f"t = {(f - fs) / fps:.2f} s" if i == 0 else "")
        axes[i, 0].set_ylabel(v["name"], fontsize=7, rotation=0, ha="right", va="center")
    fig.suptitle(f"{r.get('name', out.name)}: side view (x right, z up), frames {', '.join(map(str, chosen))}",
                 fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.3 / fig.get_figheight()))  # room for the title above the top row
    sheet = out / COMPARE / "contact_sheet.png"
    try:
        fig.savefig(sheet, dpi=100)
    finally:
        plt.close(fig)
    log(f"contact sheet: {sheet}")
    return sheet


def _fronts(out: Path, r: dict, rows: list, direction, origin, log) -> dict:
    """Each variant's front over time, plotted into DIR/compare/front.png; returns {variant: its wedge.json
    front} (source, axis, per frame time [s] and front [m])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .measure import measure_front

    fig, ax = plt.subplots(figsize=(7, 4.2))
    fronts = {}
    for v, d, m in rows:
        outputs = (m.get("settings") or {}).get("outputs") or []
        source = "surface" if "surface" in outputs else "points"
        try:
            axis, series = measure_front(d, direction, origin, source=source)
        except InputError as e:
            fronts[v["name"]] = {"error": str(e)}
            log(f"{v['name']}: front not measured: {e}")
            continue
        pts = [{"frame": f, "time_s": t, "front_m": fr if fr == fr else None} for f, t, fr in series]
        fronts[v["name"]] = {"source": source, "axis": {"origin_m": axis.origin.tolist(),
                                                        "direction": axis.direction.tolist(), "why": axis.why},
                             "frames": pts, "last_m": pts[-1]["front_m"]}
        ax.plot([p["time_s"] for p in pts], [1e3 * p["front_m"] if p["front_m"] is not None else float("nan")
                                            for p in pts], marker="." if len(pts) < 40 else None, label=v["name"])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("front [mm]")
    whys = sorted({f["axis"]["why"] for f in fronts.values() if "axis" in f})
    ax.set_title(f"{r.get('name', out.name)}: front along {'; '.join(whys) or 'the axis'}", fontsize=8)
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7)
    fig.tight_layout()
    plot = out / COMPARE / "front.png"
    try:
        fig.savefig(plot, dpi=100)
    finally:
        plt.close(fig)
    log(f"front plot: {plot}")
    return fronts


# --- the command line ------------------------------------------------------------------------------------------

_SCHEDULER = re.compile(r"^(?:tcp|tls)://[^\s/:]+(?::\d+)?$|^(?:tcp|tls)://\[[0-9A-Fa-f:]+\](?::\d+)?$")
#: The options of each mode: any other given is an error naming it (their defaults say which were given).
_RUN_ONLY = ("vary", "zip", "out", "scheduler", "workers", "threads_per_bake", "resume", "overwrite", "max_variants",
             "no_compare")
_COMPARE_ONLY = ("direction", "origin")


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _given(args, name: str) -> bool:
    v = getattr(args, name, None)
    return v not in (None, False, []) and not (name == "scheduler" and v == "local")


def _refuse(args, names, mode: str) -> None:
    for n in names:
        if _given(args, n):
            raise InputError(f"wedge {mode}: {_flag(n)} does not apply here (see saucepan wedge --help)")


def cli_wedge(args, library) -> int:
    """``saucepan wedge ...``: a run, ``status DIR`` or ``compare DIR``."""
    what = args.what
    if what in ("status", "compare"):
        _refuse(args, _RUN_ONLY + (_COMPARE_ONLY if what == "status" else ()), what)
        if what == "status" and args.frames:
            raise InputError("wedge status: --frames does not apply here (see saucepan wedge --help)")
        if not args.folder:
            raise InputError(f"wedge {what}: give the wedge folder: saucepan wedge {what} DIR")
        return _cli_status(args) if what == "status" else _cli_compare(args)
    if args.folder:
        raise InputError(f"wedge: unexpected argument {args.folder!r}; the output folder is --out DIR")
    _refuse(args, _COMPARE_ONLY, "(a run)")
    if not args.out:
        raise InputError("wedge: --out DIR is required: the folder the variants and their bakes go to")
    sched = args.scheduler.strip()
    if sched != "local" and not _SCHEDULER.match(sched):
        raise InputError(f"--scheduler: must be local or a Dask scheduler's address tcp://HOST:PORT, got {sched!r}")
    workers = whole_number(args.workers, "--workers", 1, 1024, "workers") if args.workers is not None else None
    if workers is not None and sched != "local":
        raise InputError(f"--workers: starts workers of the local cluster only; with --scheduler {sched} start them "
                         "with 'dask worker ADDRESS' (docs/wedge.md)")
    from .schema import MAX_THREADS

    tpb = whole_number(args.threads_per_bake, "--threads-per-bake", 1, MAX_THREADS, "threads") \
        if args.threads_per_bake is not None else None
    maxv = whole_number(args.max_variants, "--max-variants", 1, MAX_VARIANTS_LIMIT, "variants") \
        if args.max_variants is not None else None
    frames = parse_frames(args.frames) if args.frames else None
    if is_wedge_file(what):
        if args.vary or args.zip:
            raise InputError(f"{_flag('vary') if args.vary else _flag('zip')}: {what} is a wedge file, which gives "
                             "the variants itself; --vary and --zip go with a scene file")
        wedge = load_wedge(what, maxv, frames, library)
    else:
        wedge = wedge_from_scene(what, args.vary or [], args.zip, maxv, frames, library)
    log = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    result = run_wedge(wedge, args.out, sched, workers, tpb, args.resume, args.overwrite, log,
                       compare_after=not args.no_compare)
    out = Path(args.out).resolve()
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_table(result, out)
    bad = [v for v in result["variants"] if v["status"] != "done"]
    if bad:
        raise WedgeError(f"wedge: {len(bad)} of {len(result['variants'])} variants did not finish "
                         f"({', '.join(v['name'] + ': ' + v['status'] for v in bad[:3])}"
                         f"{', ...' if len(bad) > 3 else ''}); finished frames are intact, --resume continues")
    return 0


def _print_table(r: dict, out: Path) -> None:
    print(f"{'variant':32} {'status':9} {'frames':>11} {'wall':>7} {'attempts':>8} {'front [mm]':>10}")
    for v in r["variants"]:
        fr = v.get("front") or {}
        last = fr.get("last_m")
        span = v.get("frames")
        done = f"{v.get('frames_done', 0)}" + (f" of {span[1] - span[0] + 1}" if span else "")
        print(f"{v['name'][:32]:32} {v['status']:9} {done:>11} "
              f"{_duration(v['wall_s']) if v.get('wall_s') else '-':>7} "
              f"{len([a for a in v.get('attempts') or [] if a.get('started')]):>8} "
              f"{f'{1e3 * last:.1f}' if last is not None else '-':>10}")
    print(f"wedge record: {out / RESULT}")
    comp = r.get("comparison") or {}
    if comp.get("sheet"):
        print(f"contact sheet: {out / comp['sheet']}")
    if comp.get("front_plot"):
        print(f"front plot: {out / comp['front_plot']}")


def _cli_status(args) -> int:
    r = status(args.folder)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    out = Path(args.folder)
    eng = r.get("engine") or {}
    print(f"wedge '{r.get('name')}' in {out.resolve()}: {r.get('status')}, {len(r['variants'])} variants"
          + (f", last run on {eng.get('scheduler')} with {len(eng.get('workers') or [])} worker(s)" if eng else ""))
    print(f"{'variant':32} {'status':9} {'bake.json':9} {'frames baked':>13} {'attempts':>8} {'wall':>7}  worker")
    for v in r["variants"]:
        fb = v.get("frames_baked")
        attempts = [a for a in v.get("attempts") or [] if a.get("started")]
        baked = f"{fb[0]}-{fb[1]} ({v['frames_done']})" if fb else "-"
        wall = _duration(v["wall_s"]) if v.get("wall_s") else "-"
        print(f"{v['name'][:32]:32} {v.get('status', '?'):9} {v.get('bake_status') or '-':9} {baked:>13} "
              f"{len(attempts):>8} {wall:>7}  {attempts[-1].get('worker', '') if attempts else ''}")
    return 0


def _cli_compare(args) -> int:
    from .measure import parse_vector
    from .render import parse_frame_list

    frames = parse_frame_list(args.frames) if args.frames else None
    direction = parse_vector(args.direction, "--direction") if args.direction is not None else None
    origin = parse_vector(args.origin, "--origin") if args.origin is not None else None
    out = Path(args.folder)
    comp = compare(out, frames, direction, origin)
    r = read_result(out)
    if args.json:
        print(json.dumps({"comparison": comp, "fronts": {v["name"]: v.get("front") for v in r["variants"]}},
                         indent=2))
        return 0
    _print_table(status(out), out.resolve())
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["child"]:
        sys.exit(_child(sys.argv[2:]))
    sys.exit("usage: python -m saucepan.wedge child PPID ARGS... (what a wedge's worker runs)")
