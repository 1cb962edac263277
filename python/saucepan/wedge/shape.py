"""The shape of a wedge.json (``saucepan.wedge-result/1``) as its readers use it: :func:`check_result` says which
field of a damaged or hand-edited record has the wrong type, in one line naming the file and the field, before
``wedge status``, ``compare`` or a run reads it (which would otherwise end in a KeyError or TypeError).

Only the fields a reader relies on are checked, and ``null`` is allowed wherever a run writes it. A bake folder or a
variant file must be a plain name in the wedge folder (``NNN_<slug>``, ``variants/NNN_<slug>.json``): a record
naming ``../elsewhere`` would make status read, and --overwrite delete, outside the folder.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ..errors import InputError

_NUMBER = (int, float)
_TEXT = (str,)
_NONE = (type(None),)

#: A plain file or folder name: no separator, not "." or "..", no leading dot (those are a wedge's own temporaries).
_PLAIN = re.compile(r"^[A-Za-z0-9_+-][A-Za-z0-9_.+-]*$")

#: Each record's fields: the types a reader accepts (bool is not a number here).
_TOP = {"name": _TEXT, "identity": _TEXT, "status": _TEXT, "variants": (list,), "runs": (list,) + _NONE,
        "engine": (dict,) + _NONE, "comparison": (dict,) + _NONE, "frames": (list,) + _NONE,
        "created": _NUMBER + _NONE, "description": _TEXT + _NONE, "spec": (dict,) + _NONE, "base": (dict,) + _NONE}
_VARIANT = {"name": _TEXT, "bake": _TEXT, "scene": _TEXT, "status": _TEXT, "attempts": (list,) + _NONE,
            "overrides": (dict,) + _NONE, "index": (int,) + _NONE, "frames": (list,) + _NONE,
            "frames_done": (int,) + _NONE, "retries": (int,) + _NONE, "started": _NUMBER + _NONE,
            "finished": _NUMBER + _NONE, "wall_s": _NUMBER + _NONE, "error": _TEXT + _NONE,
            "front": (dict,) + _NONE, "scene_sha256": _TEXT + _NONE}
_ATTEMPT = {"id": _TEXT + _NONE, "worker": _TEXT + _NONE, "host": _TEXT + _NONE, "outcome": _TEXT + _NONE,
            "started": _NUMBER + _NONE, "finished": _NUMBER + _NONE, "run": (int,) + _NONE,
            "error": _TEXT + _NONE}
_FRONT = {"last_m": _NUMBER + _NONE, "frames": (list,) + _NONE, "source": _TEXT + _NONE, "axis": (dict,) + _NONE,
          "error": _TEXT + _NONE}
_COMPARISON = {"sheet": _TEXT + _NONE, "front_plot": _TEXT + _NONE, "frames": (list,) + _NONE,
               "variants": (list,) + _NONE, "files": (list,) + _NONE}
_ENGINE = {"scheduler": _TEXT + _NONE, "workers": (list,) + _NONE, "address": _TEXT + _NONE}
_RUN = {"started": _NUMBER + _NONE, "finished": _NUMBER + _NONE, "wall_s": _NUMBER + _NONE}
#: The fields a run always writes (the others may be missing from an older record).
_REQUIRED_TOP = ("name", "variants")
_REQUIRED_VARIANT = ("name", "bake", "scene", "status")

_KIND = {int: "a whole number", float: "a number", str: "a text", list: "a list", dict: "an object",
         type(None): "null"}


def _kinds(types: tuple) -> str:
    names = []
    for t in types:
        name = _KIND[t]
        if name not in names and not (t is int and float in types):
            names.append(name)
    return " or ".join(names)


def _bad(path: Path, field: str, types: tuple, value: Any) -> InputError:
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    return InputError(f"{path}: not a wedge record saucepan can read: {field} must be {_kinds(types)}, got {shown}")


def _section(path: Path, rec: Any, at: str, fields: dict, required: tuple = ()) -> dict:
    if not isinstance(rec, dict):
        raise _bad(path, at, (dict,), rec)
    for name in required:
        if name not in rec:
            raise InputError(f"{path}: not a wedge record saucepan can read: {at + '.' if at else ''}{name} is "
                             "missing")
    for name, types in fields.items():
        if name in rec:
            v = rec[name]
            if isinstance(v, bool) or not isinstance(v, types):
                raise _bad(path, f"{at + '.' if at else ''}{name}", types, v)
    return rec


def check_result(path: Path, r: dict) -> dict:
    """@a r (the wedge.json at @a path, a JSON object of our format) if every field a reader uses has its type,
    else InputError naming the file and the first wrong field."""
    _section(path, r, "", _TOP, _REQUIRED_TOP)
    for i, v in enumerate(r["variants"]):
        at = f"variants[{i}]"
        _section(path, v, at, _VARIANT, _REQUIRED_VARIANT)
        if not _PLAIN.match(v["bake"]):
            raise InputError(f"{path}: not a wedge record saucepan can read: {at}.bake must be a folder name in the "
                             f"wedge folder (NNN_<slug>), got {v['bake']!r}")
        name = v["scene"][len("variants/"):] if v["scene"].startswith("variants/") else ""
        if not _PLAIN.match(name):
            raise InputError(f"{path}: not a wedge record saucepan can read: {at}.scene must be a file in the wedge's "
                             f"variants/ folder (variants/NNN_<slug>.json), got {v['scene']!r}")
        for j, a in enumerate(v.get("attempts") or []):
            _section(path, a, f"{at}.attempts[{j}]", _ATTEMPT)
        if v.get("front") is not None:
            _section(path, v["front"], f"{at}.front", _FRONT)
        if v.get("frames") is not None:
            _frame_pair(path, v["frames"], f"{at}.frames")
    for j, run in enumerate(r.get("runs") or []):
        _section(path, run, f"runs[{j}]", _RUN)
    if r.get("engine") is not None:
        _section(path, r["engine"], "engine", _ENGINE)
    if r.get("comparison") is not None:
        c = _section(path, r["comparison"], "comparison", _COMPARISON)
        for key in ("sheet", "front_plot"):
            if c.get(key) is not None and not _in_compare(c[key]):
                raise InputError(f"{path}: not a wedge record saucepan can read: comparison.{key} must be a file in "
                                 f"the wedge's compare/ folder, got {c[key]!r}")
    if r.get("frames") is not None:
        _frame_pair(path, r["frames"], "frames")
    return r


def _in_compare(name: str) -> bool:
    return name.startswith("compare/") and bool(_PLAIN.match(name[len("compare/"):]))


def _frame_pair(path: Path, v: Any, at: str) -> None:
    """[A, B] of whole frame numbers, or [null, null] (a variant's range before its bake has said it)."""
    if not (isinstance(v, list) and len(v) == 2 and all(x is None or (isinstance(x, int) and not isinstance(x, bool))
                                                        for x in v)):
        raise InputError(f"{path}: not a wedge record saucepan can read: {at} must be [A, B] (whole frame numbers), "
                         f"got {v!r}")
