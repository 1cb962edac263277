"""The validation framework: a section of a data file is a mapping from field name to :class:`Field` (its kind,
allowed range, unit, default and meaning). :func:`check_section` checks one object of a scene against its spec;
the ``check_*`` functions check one value and name the path of the field in every error; :func:`validate` checks
a preset file. Also the file helpers of the command line: reading a JSON file and the file a command is to
write."""

from __future__ import annotations

import json
import math
import os
import stat
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ..errors import InputError, bad_path_message, is_bad_path
from .limits import MAX_JSON_DEPTH, MIN_LENGTH

# --- fields ---------------------------------------------------------------------------------------------------

class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a field that must be given.
REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Field:
    """One field of a section.

    kind: "number", "int" (a whole number), "vec3" (a list of 3 numbers), "string", "bool", "list", "list[string]"
    or "any" (nested data that the section's own code checks).
    lo, hi: the allowed range of a number (hi closed; lo closed, or open with lo_open). In a scene, lo may name an
    earlier field of the same section whose value is the bound (an emitter's stop is >= its start). For a vec3, hi
    bounds each component from -hi to hi.
    unit: the SI unit that messages show ("" for none).
    default: the value when the field is absent, checked like a given one; REQUIRED: absent is an error. In a scene
    a callable default takes the values read so far and the section's context (e.g. the cell size), and a default
    of None makes the field optional: absent and null both mean "not given".
    choices: the allowed values of a string. check, allowed: a further test, and what it accepts in words.
    one_message: in a scene, report any failure as "must be <describe()>" instead of first the type, then the range
    (preset files always report so).
    """

    kind: str
    default: Any = REQUIRED
    lo: float | str | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""
    choices: tuple = ()
    check: Callable[[Any], bool] | None = None
    allowed: str = ""
    one_message: bool = False
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


_KIND_TEXT = {
    "number": "a finite number",
    "int": "a whole number",
    "vec3": "a list of 3 numbers",
    "string": "a string",
    "bool": "true or false",
    "list": "a list",
    "list[string]": "a list of strings",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _type_ok(kind: str, v: Any) -> bool:
    if kind == "number":
        return _is_number(v)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "vec3":
        return isinstance(v, (list, tuple)) and len(v) == 3 and all(_is_number(x) for x in v)
    if kind == "string":
        return isinstance(v, str)
    if kind == "bool":
        return isinstance(v, bool)
    if kind == "list":
        return isinstance(v, list)
    if kind == "list[string]":
        return isinstance(v, list) and all(isinstance(x, str) for x in v)
    if kind == "any":
        return True
    raise AssertionError(f"unknown field kind {kind!r}")


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"> {_num(lo)} and <= {_num(hi)}" if lo_open else f"from {_num(lo)} to {_num(hi)}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_num(lo)}"
    return f"<= {_num(hi)}"


def describe(f: Field, lo: float | None = None) -> str:
    """What a field allows, in words (``lo`` replaces a bound that names another field)."""
    lo = f.lo if lo is None else lo
    if f.choices:
        text = "one of " + ", ".join(c if c != "" else '""' for c in f.choices)  # "" shown, not left blank
    elif f.allowed:
        text = f.allowed
    elif f.kind in ("number", "int") and (lo is not None or f.hi is not None):
        text = f"{'a number' if f.kind == 'number' else 'a whole number'} {_range_text(lo, f.hi, f.lo_open)}"
    else:
        text = _KIND_TEXT[f.kind]
    return text + (f" [{f.unit}]" if f.unit else "")


def _accepts(f: Field, v: Any, lo: float | None) -> bool:
    if not _type_ok(f.kind, v) or (f.choices and v not in f.choices) or (f.check and not f.check(v)):
        return False
    if f.kind in ("number", "int"):
        if lo is not None and (v <= lo if f.lo_open else v < lo):
            return False
        if f.hi is not None and v > f.hi:
            return False
    if f.kind == "vec3" and f.hi is not None and any(abs(x) > f.hi for x in v):
        return False
    return True


# --- checks of one value, in a scene: each names the path of the field ----------------------------------------

def field_path(path: str, key: str | int) -> str:
    """The path of ``key`` inside ``path``: ``fills[0]``, ``fills[0].mixture``, or ``domain`` at the top."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def check_number(v: Any, path: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
                 unit: str = "") -> float:
    u = f" [{unit}]" if unit else ""
    if not _is_number(v):
        raise InputError(f"{path}: must be a finite number{u}, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise InputError(f"{path}: must be {'>' if lo_open else '>='} {lo:g}{u}, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(f"{path}: must be <= {hi:g}{u}, got {v!r}")
    return float(v)


def check_int(v: Any, path: str, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"{path}: must be a whole number, got {v!r}")
    if lo is not None and v < lo:
        raise InputError(f"{path}: must be >= {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(f"{path}: must be <= {hi}, got {v!r}")
    return v


def check_vec3(v: Any, path: str, unit: str = "", bound: float | None = None) -> tuple[float, float, float]:
    """A list of 3 finite numbers, each from -@a bound to @a bound if given."""
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise InputError(f"{path}: must be a list of 3 numbers{f' [{unit}]' if unit else ''}, got {v!r}")
    out = tuple(check_number(x, f"{path}[{i}]", unit=unit) for i, x in enumerate(v))
    if bound is not None:
        for i, x in enumerate(out):
            if abs(x) > bound:
                raise InputError(f"{path}[{i}]: must be from {-bound:g} to {bound:g}{f' [{unit}]' if unit else ''}, "
                                 f"got {v[i]!r}")
    return out  # type: ignore[return-value]


def check_nonzero(v: Sequence[float], path: str) -> Sequence[float]:
    if not math.hypot(*v) >= MIN_LENGTH:
        raise InputError(f"{path}: must not be zero (a length of at least {MIN_LENGTH:g}), got {list(v)!r}")
    return v


def check_choice(v: Any, path: str, allowed: Sequence[str]) -> str:
    if v not in allowed:
        raise InputError(f"{path}: must be one of {', '.join(allowed)}, got {v!r}")
    return v


_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"')  # a JSON string, escapes included


def json_depth(text: str) -> int:
    """How deeply the lists and objects of the JSON @a text nest (0 for a bare number or string), counted from its
    brackets outside strings: a scan in C and numpy, linear in the text's length and without recursion, so that it
    can run before json.loads, which recurses once per level."""
    import numpy as np

    step = np.zeros(256, np.int8)
    step[[ord("["), ord("{")]], step[[ord("]"), ord("}")]] = 1, -1
    b = step[np.frombuffer(_JSON_STRING.sub("", text).encode("utf-8", "surrogatepass"), dtype=np.uint8)]
    return int(np.cumsum(b[b != 0], dtype=np.int64).max(initial=0))


def loads_json(text: str, source: str, what: str) -> Any:
    """json.loads(@a text), refused with one line naming @a source (a file), @a what it is ("scene file") and the
    limit if it nests deeper than MAX_JSON_DEPTH (then nothing recurses on it); json.JSONDecodeError as json.loads."""
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise InputError(f"{source}: not a {what}: its JSON is nested too deeply ({depth} levels of lists and "
                         f"objects; at most {MAX_JSON_DEPTH})")
    try:
        return json.loads(text)
    except RecursionError:  # (not reached within MAX_JSON_DEPTH; kept for a caller's deep stack)
        raise InputError(f"{source}: not a {what}: its JSON is nested too deeply") from None


def read_json_file(path: Path, what: str) -> Any:
    """The parsed JSON of the file @a path, a @a what ("scene file", "preset file"); otherwise an InputError that
    names the file and says what is wrong (missing, a folder, not UTF-8, not JSON and where, nested too deeply)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what}") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read {what} ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a {what}: not UTF-8 text (byte {e.start}); a {what} is JSON") from None
    try:
        return loads_json(text, str(path), what)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}:{e.colno}: not valid JSON: {e.msg}") from None


def probe_writable(folder: Path) -> None:
    """OSError (as the file system says why) unless a file can be created in the existing @a folder: a hidden probe
    file of a fresh name, created and removed at once (a folder's mode does not tell: root, read-only mounts,
    /proc)."""
    import tempfile

    fd, name = tempfile.mkstemp(prefix=".saucepan-probe-", dir=folder)
    os.close(fd)
    os.unlink(name)


def check_output_file(path: Any, flag: str, suffixes: Sequence[str]) -> Path:
    """A file the command line is to write: not a folder, ending in one of @a suffixes, in a folder that exists
    (a typo in a path must not create folders silently) and can be written to (probe_writable): refused before the
    command's work, not after it. A path no file system holds (a name too long, a loop of symbolic links) is an
    InputError naming @a flag too."""
    if not str(path):
        raise InputError(f"{flag}: is empty; give a file path ending in {' or '.join(suffixes)}")
    p = Path(path)
    what = f"{flag} {p}"
    parent = p.parent if str(p.parent) else Path(".")
    try:
        if p.is_dir():
            raise InputError(f"{what}: is a folder; give a file path ending in {' or '.join(suffixes)}")
        if p.suffix.lower() not in suffixes:
            raise InputError(f"{what}: must be a {' or '.join(suffixes)} file")
        try:
            is_folder = stat.S_ISDIR(os.stat(parent).st_mode)
        except FileNotFoundError:
            raise InputError(f"{what}: the folder {parent} does not exist; create it first") from None
        except NotADirectoryError:
            is_folder = False
        if not is_folder:
            raise InputError(f"{what}: {parent} is not a folder; give a file path in a folder")
        probe_writable(parent)
    except OSError as e:
        if is_bad_path(e):
            raise InputError(bad_path_message(e, p, flag)) from None
        raise InputError(f"{what}: the folder {parent} is not writable ({e.strerror or e})") from None
    return p


def check_known(d: dict, path: str, allowed: Sequence[str]) -> None:
    """Unknown fields are errors: a misspelt field must not be silently ignored."""
    for k in d:
        if k not in allowed:
            raise InputError(f"{field_path(path, k)}: unknown field; allowed: {', '.join(allowed)}")


def check_object(d: Any, path: str, must_be: str = "an object") -> dict:
    if not isinstance(d, dict):
        raise InputError(f"{path or 'scene'}: must be {must_be}")
    return d


def check_value(f: Field, v: Any, path: str, lo: float | None = None) -> Any:
    """Check value ``v`` of field ``f`` (``lo`` replaces a bound that names another field)."""
    lo = f.lo if lo is None else lo
    if f.one_message and not _accepts(f, v, lo):
        raise InputError(f"{path}: must be {describe(f, lo)}, got {v!r}")
    given = v
    if f.kind == "number":
        v = check_number(v, path, lo, f.hi, f.lo_open, f.unit)
    elif f.kind == "int":
        v = check_int(v, path, lo, f.hi)
    elif f.kind == "vec3":
        v = check_vec3(v, path, f.unit, f.hi)
    elif f.choices:
        v = check_choice(v, path, f.choices)
    elif not _type_ok(f.kind, v):
        raise InputError(f"{path}: must be {_KIND_TEXT[f.kind]}, got {v!r}")
    if f.check and not f.check(v):
        raise InputError(f"{path}: must be {describe(f, lo)}, got {given!r}")
    return v


def check_field(d: dict, path: str, name: str, f: Field, got: dict | None = None) -> Any:
    """Read field ``name`` of object ``d`` (at ``path``) and check it; ``got`` holds the values read before it."""
    p = field_path(path, name)
    got = {} if got is None else got
    if name in d and not (d[name] is None and f.default is None):
        v = d[name]
    elif f.required:
        raise InputError(f"{p}: missing")
    else:
        v = f.default(got) if callable(f.default) else f.default
        if v is None:
            return None
    return check_value(f, v, p, got[f.lo] if isinstance(f.lo, str) else None)


def check_fields(d: dict, path: str, spec: Mapping[str, Field], context: dict | None = None) -> dict[str, Any]:
    """Check the fields of ``spec`` in object ``d``, in order; returns them with the defaults filled in."""
    got = dict(context or {})
    out: dict[str, Any] = {}
    for name, f in spec.items():
        got[name] = out[name] = check_field(d, path, name, f, got)
    return out


def check_section(d: Any, path: str, spec: Mapping[str, Field], must_be: str = "an object",
                  context: dict | None = None) -> dict[str, Any]:
    """Check object ``d`` against ``spec``: no unknown fields, the required ones given, every value allowed."""
    check_known(check_object(d, path, must_be), path, tuple(spec))
    return check_fields(d, path, spec, context)


# --- a preset file: every failure says "must be <describe()>" -------------------------------------------------

def validate(data: Any, schema: Mapping[str, Field], where: str, path: str = "") -> dict[str, Any]:
    """Validate a preset file's ``data`` against ``schema``; return it with defaults filled in.

    ``where`` names the file (or other source) for messages; ``path`` is the prefix of the field path. Every
    failure says "must be <describe()>"; unknown fields are errors.
    """
    prefix = f"{where}: " if where else ""
    if not isinstance(data, dict):
        raise InputError(f"{prefix}{path or 'top level'}: must be a JSON object, got {type(data).__name__}")
    out: dict[str, Any] = {}
    for key in data:
        if key not in schema:
            raise InputError(f"{prefix}{path}{key}: unknown field; allowed fields: {', '.join(sorted(schema))}")
    for name, f in schema.items():
        full = f"{path}{name}"
        if name not in data:
            if f.required:
                raise InputError(f"{prefix}{full}: missing; must be {describe(f)}")
            out[name] = f.default
            continue
        if not _accepts(f, data[name], f.lo):
            raise InputError(f"{prefix}{full}: must be {describe(f)}, got {data[name]!r}")
        out[name] = data[name]
    return out
