"""The wedge folder and its record ``DIR/wedge.json`` (format ``saucepan.wedge-result/1``, written atomically by the
client only): the base scene's sha256, each variant's overrides, status, attempts (worker, times, the checkpoint it
resumed from), timings and bake folder, the Dask versions, and the comparison.

The folder: ``variants/NNN_<slug>.json`` (each variant's scene), ``NNN_<slug>/`` (its bake, with ``bake.log`` and
the lock ``.wedge.lock``), ``compare/`` and ``wedge.json``. Only what a wedge.json lists is ever deleted or replaced,
as a bake deletes only what its bake.json lists.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from .. import __version__
from ..cache.atomic import write_atomic
from ..cache.folder import MANIFEST, NoBake, clear_bake, open_bake, read_record
from ..errors import InputError
from .spec import Wedge

RESULT_FORMAT = "saucepan.wedge-result/1"
RESULT = "wedge.json"
VARIANTS = "variants"
COMPARE = "compare"
#: In each variant's bake folder: the lock a bake holds, its output, and the stop request of a wedge's Ctrl-C.
LOCK = ".wedge.lock"
LOG = "bake.log"
CANCEL = ".wedge-cancel"


def read_result(out: str | Path) -> dict | None:
    """DIR/wedge.json, or None if there is none; InputError if it is not one of ours."""
    return read_record(Path(out) / RESULT, RESULT_FORMAT, "wedge record",
                       "saucepan replaces only what a wedge.json lists, so use another folder")


def save_result(out: Path, result: dict) -> None:
    result["updated"] = time.time()
    write_atomic(out / RESULT, json.dumps(result, indent=1, allow_nan=False) + "\n")


def bake_manifest(bake_dir: Path) -> dict | None:
    """The bake.json of @a bake_dir, or None where there is no bake (no folder, no bake.json); InputError if it is
    not one of ours (then nothing says which files are its bake's)."""
    try:
        return open_bake(bake_dir)[1]
    except NoBake:
        return None


def bake_record(bake_dir: Path) -> dict | None:
    """A variant's bake.json as it is now, or None while it has none (not started; or unreadable, which its own
    saucepan bake --resume reports)."""
    try:
        return open_bake(bake_dir)[1]
    except InputError:
        return None


def completed(manifest: dict | None) -> list[int]:
    """The frames a bake.json says are finished, in order."""
    return sorted(int(f) for f in (manifest or {}).get("completed", []) if isinstance(f, int))


def frames_done(bake_dir: Path) -> list[int]:
    return completed(bake_record(bake_dir))


def status(out: str | Path) -> dict:
    """wedge.json with each variant's frames read from its bake.json now (a run may be going on, or have died)."""
    out = Path(out)
    r = read_result(out) if out.is_dir() else None
    if r is None:
        raise InputError(f"{out}: not a wedge folder (no {RESULT})")
    for v in r.get("variants") or []:
        m = bake_record(out / v.get("bake", "?"))
        done = completed(m)
        v["frames_done"] = len(done)
        v["frames_baked"] = [done[0], done[-1]] if done else None
        v["bake_status"] = (m or {}).get("status")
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
            _remove_if_empty(d)
        _unlink_listed(out, v.get("scene"), VARIANTS)
    _remove_if_empty(out / VARIANTS)
    comp = old.get("comparison") or {}
    for key in ("sheet", "front_plot"):
        _unlink_listed(out, comp.get(key), COMPARE)
    _remove_if_empty(out / COMPARE)
    (out / RESULT).unlink(missing_ok=True)


def _unlink_listed(out: Path, name, folder: str) -> None:
    """Delete ``out/NAME``, a file wedge.json lists, if NAME is a file right in @a folder: a damaged or hand-edited
    record names nothing else."""
    if isinstance(name, str) and name.startswith(f"{folder}/") and name.count("/") == 1:
        (out / name).unlink(missing_ok=True)


def _remove_if_empty(folder: Path) -> None:
    """Remove @a folder if nothing is left in it (a user's own files keep it)."""
    try:
        folder.rmdir()
    except OSError:
        pass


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
            started = [v["bake"] for v in old.get("variants") or [] if frames_done(out / v.get("bake", "?"))]
            if started:
                raise InputError(f"--out {out}: already holds this wedge's bakes ({len(started)} of "
                                 f"{len(wedge.variants)} variants started); pass --resume to continue it or "
                                 "--overwrite to bake it anew")
        if overwrite:
            _clear_wedge(out, old)
            old = None
    for v in wedge.variants:  # a bake folder of ours that holds another scene's bake
        d = out / v.name
        m = bake_manifest(d)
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
            write_atomic(p, data)


def dask_versions() -> dict:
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
            "status": "pending", "frames": None, "frames_done": len(frames_done(out / v.name)),
            "attempts": prev.get("attempts") or [], "retries": prev.get("retries", 0),
            "started": None, "finished": None, "wall_s": None, "error": None,
        })
    now = time.time()
    return {
        "format": RESULT_FORMAT,
        "saucepan_version": __version__,
        **{f"{k}_version": val for k, val in dask_versions().items()},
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
