"""The spec of a wedge: which variants of which scene. ``--vary PATH=V1,V2`` options multiply (cartesian) or, with
``--zip``, pair up; a wedge file (format ``saucepan.wedge/1``) gives a base scene and either value lists or explicit
per-variant overrides. PATH is a field path in the scene's own error-message style (``emitters[0].mixture.Ho``,
``blending``, ``domain.cell_size``). Every variant is validated as a scene before anything is written, so a bad spec
is one line naming the field, exit status 2, and nothing baked.

Nothing here touches a folder or Dask: a :class:`Wedge` is what :mod:`.record` writes and :mod:`.engine` bakes.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, NamedTuple, Sequence

from ..errors import InputError
from ..schema import MAX_FRAMES, Field, check_section, check_simulation, field_path, read_json_file

WEDGE_FORMAT = "saucepan.wedge/1"
#: More variants than this need --max-variants (a typo in a value list must not start 10,000 bakes).
MAX_VARIANTS = 1000
#: The largest --max-variants. Every variant is validated as a scene and written (fsynced) before the first bake,
#: and wedge.json, rewritten at each event, holds them all: 2000 variants of a small scene are planned in about 10 s
#: on a busy 2-core machine, so a refusal or a start comes well inside 30 s (20,000 took minutes).
MAX_VARIANTS_LIMIT = 2000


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


def label(overrides: dict) -> str:
    """A variant's overrides as people read them in a message: ``blending="linear", emitters[0].speed=0.2``."""
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items()) or "the base scene"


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
        return label(self.overrides)

    @property
    def frame_range(self) -> tuple[int, int]:
        """The frames its own scene bakes (time.frame_start to time.frame_end, the scene's defaults 1 and +49)."""
        t = self.raw.get("time") or {}
        fs = t.get("frame_start", 1)
        return fs, t.get("frame_end", fs + 49)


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
    if isinstance(value, float):  # %g where it is exact (0.05), else every digit: distinct values, distinct names
        return f"{key}{value:g}" if float(f"{value:g}") == value else f"{key}{value!r}"
    if isinstance(value, int):
        return f"{key}{value}"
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


class _Base(NamedTuple):
    """The base scene file every variant starts from."""

    path: Path
    raw: dict
    digest: str       # Scene.digest()
    file_sha256: str  # of the file's bytes
    name: str


def _load_base(path: Path, where: str) -> _Base:
    from ..scene import load_scene

    if not path.is_file():
        raise InputError(f"{where}: no such scene file: {path}")
    scene = load_scene(path)
    return _Base(path, copy.deepcopy(scene.raw), scene.digest(), hashlib.sha256(path.read_bytes()).hexdigest(),
                 scene.name)


def _absolute_meshes(raw: dict, base_dir: Path) -> None:
    """Mesh files named relative to the base scene, made absolute: the variant files live in DIR/variants/."""
    for group in ("fills", "colliders"):
        items = raw.get(group)
        for item in items if isinstance(items, list) else []:
            if isinstance(item, dict) and isinstance(item.get("file"), str) and item["file"] \
                    and not Path(item["file"]).is_absolute():
                item["file"] = str((base_dir / item["file"]).resolve())


def _make_variant(index: int, name: str, base: _Base, overrides: dict, where: str, library) -> Variant:
    from ..scene import parse_scene

    raw = copy.deepcopy(base.raw)
    folder = f"{index:03d}_{slug(name)}"
    try:
        for path, value in overrides.items():
            set_path(raw, parse_path(path, path), value)
        _absolute_meshes(raw, base.path.parent)
        raw.setdefault("name", base.name)
        if "name" not in overrides:
            raw["name"] = f"{base.name} [wedge variant {folder}]"
        scene = parse_scene(raw, base.path.parent, folder)
        check_simulation(scene.data, library)
    except InputError as e:
        raise InputError(f"{where} {label(overrides)} (variant {folder}): {e}") from None
    return Variant(index=index, name=folder, overrides=dict(overrides), raw=raw, digest=scene.digest())


def _variants(base: _Base, rows: Iterable[tuple[dict, str | None, str]], library) -> list[Variant]:
    """The variants of @a rows, each (overrides, name or None, where its errors are), validated one after the other
    as the rows come (a generator's later rows are not read past a bad variant). A variant without a name is named
    by its values (``Ho50_linear``)."""
    variants, seen = [], {}
    for i, (over, name, where) in enumerate(rows):
        text = name or "_".join(_slug_part(p, v) for p, v in over.items())
        key = slug(text)
        if key in seen:  # the same variant twice (a value given twice), or two names that make one folder name
            j, other = seen[key]
            at = where if name else f"{where} {label(over)}"
            raise InputError(f"{at}: variant {i:03d} has the name {key!r} of variant {j:03d} ({other}) already; "
                             + ("give each variant a name of its own" if name else "give each value once"))
        seen[key] = (i, label(over))
        variants.append(_make_variant(i, text, base, over, where, library))
    return variants


def _check_frames(frames: tuple[int, int] | None, variants: list[Variant], where: str) -> None:
    if frames is None:
        return
    first, last = frames
    for v in variants:
        fs = v.frame_range[0]
        if first < fs:
            raise InputError(f"{where}: variant {v.name} starts at frame {fs} (time.frame_start), got {first}")
        if last - fs + 1 > MAX_FRAMES:
            raise InputError(f"{where}: a bake spans at most {MAX_FRAMES} frames from the scene's first frame ({fs}), "
                             f"so the last frame is at most {fs + MAX_FRAMES - 1}, got {last}")


def wedge_from_scene(scene: str | Path, vary: Sequence[str], zipped: bool = False,
                     max_variants: int | None = None, frames: tuple[int, int] | None = None,
                     library=None) -> Wedge:
    """The wedge of ``saucepan wedge SCENE --vary ... [--zip]``; every variant validated."""
    from ..presets import load_library

    library = library or load_library()
    base = _load_base(Path(scene), "wedge")
    if not vary:
        raise InputError("--vary: give at least one --vary PATH=V1,V2,... (or a wedge file, docs/wedge.md)")
    pairs = [parse_vary(v) for v in vary]
    seen = set()
    for path, _ in pairs:
        if path in seen:
            raise InputError(f"--vary {path}: given twice; give each field once")
        seen.add(path)
    combos = _combinations(pairs, zipped, max_variants or MAX_VARIANTS, "--vary")
    variants = _variants(base, ((over, None, "--vary") for over in combos), library)
    _check_frames(frames, variants, "--frames")
    joined = (" + " if zipped else " x ").join(p for p, _ in pairs)
    return Wedge(name=f"{base.name}: {joined}", description="", source="command line", base_path=base.path.resolve(),
                 base_digest=base.digest, base_file_sha256=base.file_sha256, mode="zip" if zipped else "cartesian",
                 vary=pairs, variants=variants, frames=frames)


_FRAME_RANGE = re.compile(r"\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?")  # "A:B" or "A", as saucepan bake --frames


def _frames_field(v: Any, where: str) -> tuple[int, int] | None:
    """A wedge file's frames: [A, B], "A:B" or "A" (whole frame numbers, inclusive, A <= B), or None."""
    if v is None:
        return None
    if isinstance(v, str):
        m = _FRAME_RANGE.fullmatch(v)
        a, b = (int(m.group(1)), int(m.group(2) or m.group(1))) if m else (0, -1)
        if b < a:
            raise InputError(f"{where}: must be [A, B] or \"A:B\" (inclusive, whole frame numbers), got {v!r}")
        return a, b
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            and v[0] <= v[1]):
        raise InputError(f"{where}: must be [A, B] (inclusive, whole frame numbers, A <= B), got {v!r}")
    return v[0], v[1]


def _vary_field(items: Any) -> list[tuple[str, list]]:
    """A wedge file's vary: [{"path": PATH, "values": [...]}] as [(PATH, values)], each path once."""
    if not isinstance(items, list) or not items:
        raise InputError(f"vary: must be a non-empty list of {{\"path\": PATH, \"values\": [...]}}, got {items!r}")
    pairs, seen = [], set()
    for i, item in enumerate(items):
        at = f"vary[{i}]"
        v = check_section(item, at, {"path": Field("string"), "values": Field("any")})
        path = format_path(parse_path(v["path"], f"{at}.path"))
        if path in seen:
            raise InputError(f"{at}.path: {path} is varied twice; give each field once")
        seen.add(path)
        if not isinstance(v["values"], list) or not v["values"]:
            raise InputError(f"{at}.values: the value list of {path} must be a non-empty list, got {v['values']!r}")
        pairs.append((path, v["values"]))
    return pairs


def _explicit_rows(items: Any, limit: int) -> Iterable[tuple[dict, str | None, str]]:
    """A wedge file's variants: [{"name": NAME, "set": {PATH: VALUE}}] as _variants' rows, each checked as it is
    read."""
    if not isinstance(items, list) or not items:
        raise InputError(f"variants: must be a non-empty list of {{\"name\": NAME, \"set\": {{PATH: VALUE}}}}, "
                         f"got {items!r}")
    if len(items) > limit:
        raise InputError(f"variants: the wedge has {len(items)} variants, more than {limit}; pass "
                         f"--max-variants {len(items)} to bake them all")

    def rows():
        for i, item in enumerate(items):
            at = f"variants[{i}]"
            v = check_section(item, at, {"name": Field("string", default=None), "set": Field("any")})
            if not isinstance(v["set"], dict) or not v["set"]:
                raise InputError(f"{at}.set: must be an object of field paths and values, e.g. "
                                 f"{{\"blending\": \"linear\"}}, got {v['set']!r}")
            yield {format_path(parse_path(k, f"{at}.set.{k}")): val for k, val in v["set"].items()}, v["name"], at

    return rows()


def load_wedge(path: str | Path, max_variants: int | None = None, frames: tuple[int, int] | None = None,
               library=None) -> Wedge:
    """A wedge file (``saucepan.wedge/1``); @a frames (``--frames``) replaces its own. Every variant validated."""
    from ..presets import load_library

    library = library or load_library()
    p = Path(path)
    raw = read_json_file(p, "wedge file")
    try:
        if not isinstance(raw, dict):
            raise InputError("a wedge file must be a JSON object")
        w = check_section(raw, "", WEDGE, context={"file_stem": p.stem})
        if (w["vary"] is None) == (w["variants"] is None):
            raise InputError("vary, variants: give one of them: value lists (vary) or explicit variants (variants)")
        base_path = Path(w["base"])
        base_path = base_path if base_path.is_absolute() else p.parent / base_path
        if not base_path.is_file():
            raise InputError(f"base: no such scene file: {base_path}")
        base = _load_base(base_path, "base")
        limit = max_variants or MAX_VARIANTS
        if w["vary"] is not None:
            pairs = _vary_field(w["vary"])
            combos = _combinations(pairs, w["zip"], limit, "vary")
            variants = _variants(base, ((over, None, "vary") for over in combos), library)
            mode = "zip" if w["zip"] else "cartesian"
        else:
            if w["zip"]:
                raise InputError("zip: pairs value lists (vary); explicit variants need none")
            pairs = []
            variants = _variants(base, _explicit_rows(w["variants"], limit), library)
            mode = "variants"
        own = _frames_field(w["frames"], "frames")
        _check_frames(frames or own, variants, "--frames" if frames else "frames")
    except InputError as e:
        raise InputError(f"{p}: {e}") from None
    return Wedge(name=w["name"], description=w["description"], source=str(p), base_path=base.path.resolve(),
                 base_digest=base.digest, base_file_sha256=base.file_sha256, mode=mode, vary=pairs,
                 variants=variants, frames=frames or own)


def is_wedge_file(path: str | Path) -> bool:
    """Whether @a path is a wedge file (its JSON names a format saucepan.wedge/N) rather than a scene."""
    try:
        with open(path, encoding="utf-8") as f:
            head = f.read(4096)
    except (OSError, UnicodeDecodeError):
        return False
    return re.search(r'"format"\s*:\s*"saucepan\.wedge/', head) is not None
