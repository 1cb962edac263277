"""The wedge folder and its record ``DIR/wedge.json`` (format ``saucepan.wedge-result/1``, written atomically by the
client only): the base scene's sha256, each variant's overrides, status, attempts (worker, times, the checkpoint it
resumed from), timings and bake folder, the Dask versions, and the comparison.

The folder: ``variants/NNN_<slug>.json`` (each variant's scene), ``NNN_<slug>/`` (its bake, with ``bake.log`` and
the lock ``.wedge.lock``), ``compare/`` and ``wedge.json``. Only what a wedge.json lists is ever deleted or replaced,
as a bake deletes only what its bake.json lists.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

from .. import __version__
from ..cache.atomic import write_atomic
from ..cache.checkpoint import CHECKPOINTS
from ..cache.folder import MANIFEST, NoBake, clear_bake, listed_files, open_bake, read_record, unlisted_bake_names
from ..errors import InputError
from .shape import check_result
from .spec import Wedge

RESULT_FORMAT = "saucepan.wedge-result/1"
RESULT = "wedge.json"
VARIANTS = "variants"
COMPARE = "compare"
#: In each variant's bake folder: the lock a bake holds, its output, and the stop request of a wedge's Ctrl-C.
LOCK = ".wedge.lock"
LOG = "bake.log"
CANCEL = ".wedge-cancel"
#: The probe file a run writes in DIR for its workers to read (engine.Engine.check_folder), and deletes.
PROBE = ".saucepan-wedge-probe-"
#: The comparison's files in DIR/compare/ (compare.py writes them, wedge.json's comparison lists them).
COMPARE_FILES = ("contact_sheet.png", "front.png")
#: write_atomic's temporary name of a file NAME (cache.atomic.temporary_name), left behind by a kill -9.
_TEMPORARY = re.compile(r"^\.(.+)\.tmp-\d+-\d+(?:\.\w+)?$")


def read_result(out: str | Path) -> dict | None:
    """DIR/wedge.json, or None if there is none; InputError if it is not one of ours or a field a reader uses has
    the wrong type (shape.check_result: one line naming the file and the field)."""
    path = Path(out) / RESULT
    r = read_record(path, RESULT_FORMAT, "wedge record",
                    "saucepan replaces only what a wedge.json lists, so use another folder")
    return None if r is None else check_result(path, r)


def resolve_out(out: str | Path) -> Path:
    """--out as an absolute path with its links resolved (workers need the real path); InputError for a symlink
    loop or a path that cannot be resolved."""
    try:
        return Path(out).resolve()
    except (OSError, RuntimeError) as e:  # RuntimeError: Python < 3.13's "Symlink loop"
        raise InputError(f"--out {out}: cannot resolve this path ({e}); give a folder, not a loop of links") from None


def no_link(out: Path, rel: str) -> Path:
    """``out/rel`` if neither it nor a folder on the way inside @a out is a symbolic link: a wedge writes and
    deletes only in its own folder, never through a link that may lead to another bake. Else InputError."""
    p = out
    for part in Path(rel).parts:
        p = p / part
        if p.is_symlink():
            raise InputError(f"--out {out}: {p.relative_to(out)} is a symbolic link; a wedge never writes or deletes "
                             "through a link (it may lead to another bake): remove the link or use another folder")
    return p


#: A wedge.json of more variants than this is written compact: the indented writer is pure Python, 0.1-0.6 s a
#: save for 2000 variants, and the record is saved at every start and end of a bake.
INDENT_UP_TO = 200


def save_result(out: Path, result: dict) -> None:
    """Write wedge.json atomically (the client alone writes it)."""
    result["updated"] = time.time()
    indent = 1 if len(result.get("variants") or []) <= INDENT_UP_TO else None
    write_atomic(out / RESULT, json.dumps(result, indent=indent, allow_nan=False) + "\n")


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
    for v in r["variants"]:
        m = bake_record(out / v["bake"])
        done = completed(m)
        v["frames_done"] = len(done)
        v["frames_baked"] = [done[0], done[-1]] if done else None
        v["bake_status"] = (m or {}).get("status")
    return r


def _clear_wedge(out: Path, old: dict) -> None:
    """Delete what the wedge.json @a old lists: each variant's bake (clear_bake: only the files its bake.json
    lists), its log and lock, the variant files, the comparison, and then wedge.json."""
    for v in old["variants"]:  # (read_result checked that each bake is a plain name in DIR)
        d = no_link(out, v["bake"])
        if d.is_dir():
            clear_bake(d)
            for name in (LOG, LOCK, CANCEL):
                (d / name).unlink(missing_ok=True)
            _remove_if_empty(d)
        _unlink_listed(out, v.get("scene"), VARIANTS)
    _remove_if_empty(out / VARIANTS)
    comp = old.get("comparison") or {}
    for name in compare_owned(comp):
        _unlink_listed(out, name, COMPARE)
    _remove_if_empty(out / COMPARE)
    (out / RESULT).unlink(missing_ok=True)


def compare_owned(comparison: dict | None) -> set[str]:
    """The files (``compare/NAME``) a wedge.json's @a comparison says its compare wrote."""
    c = comparison or {}
    names = [c.get("sheet"), c.get("front_plot"), *(c.get("files") or [])]
    return {n for n in names if isinstance(n, str)}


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


def _ours_in_a_new_folder(name: str) -> bool:
    """What a run leaves in its folder before wedge.json exists, killed at the wrong moment: its probe files, its
    stop request, wedge.json's temporary."""
    return name.startswith(PROBE) or name.startswith(".saucepan-wedge-write-") or name == CANCEL \
        or _temporary_of(name) == RESULT


def _temporary_of(name: str) -> str | None:
    m = _TEMPORARY.match(name)
    return m.group(1) if m else None


def _check_new_folder(out: Path) -> None:
    """A folder without wedge.json: it must be empty (a wedge owns nothing in it yet, so it would write among a
    user's files: the source tree, another program's output)."""
    if (out / MANIFEST).exists():
        raise InputError(f"--out {out}: holds a bake ({MANIFEST}), not a wedge; give the wedge its own folder")
    strangers = sorted(p for p in out.iterdir() if not _ours_in_a_new_folder(p.name))
    if strangers:
        first = strangers[0].name + ("/" if strangers[0].is_dir() else "")
        raise InputError(f"--out {out}: holds {first}{f' and {len(strangers) - 1} more' if len(strangers) > 1 else ''}"
                         f", which no {RESULT} lists; a wedge goes into a new or empty folder, or one holding a wedge "
                         "(its wedge.json): use another folder")


def _check_owned(wedge: Wedge, out: Path, old: dict) -> None:
    """A folder holding the wedge.json @a old: refuse a link on any path this run writes or deletes, a file in
    variants/ that @a old does not list, a bake folder of this run that @a old does not list but that holds
    something, and a file in a bake folder that the bake would write over but no bake.json lists."""
    for rel in (RESULT, VARIANTS, COMPARE, CANCEL, *(f"{COMPARE}/{n}" for n in COMPARE_FILES)):
        no_link(out, rel)
    listed = {v["bake"] for v in old["variants"]}
    scenes = {v["scene"].split("/", 1)[1] for v in old["variants"]}
    for name in sorted(listed | {v.name for v in wedge.variants}):
        d = no_link(out, name)
        if not d.exists():
            continue
        if not d.is_dir():
            raise InputError(f"--out {out}: {name} is a file, where the wedge's bake folder {name}/ goes; move it "
                             "away or use another folder")
        for rel in (LOG, LOCK, CHECKPOINTS):
            no_link(out, f"{name}/{rel}")
        if name not in listed and any(d.iterdir()):
            raise InputError(f"--out {out}: {name}/ holds files and {RESULT} does not list it; a wedge bakes only "
                             "into folders of its own: move it away or use another folder")
        m = bake_manifest(d)
        strangers = unlisted_bake_names(d, set(listed_files(d, m)) if m is not None else set())
        if strangers:
            raise InputError(f"--out {out}: {strangers[0].relative_to(out)} is no bake's ({name}/{MANIFEST} does not "
                             "list it) and the bake would write over it: move it away or use another folder")
    vdir = out / VARIANTS
    if vdir.is_dir():
        for p in sorted(vdir.iterdir()):
            if p.name not in scenes and _temporary_of(p.name) not in scenes:
                raise InputError(f"--out {out}: {VARIANTS}/{p.name} is not one of the wedge's variant files ({RESULT} "
                                 "does not list it); move it away or use another folder")


def prepare_folder(wedge: Wedge, out: Path, resume: bool, overwrite: bool) -> dict | None:
    """Check @a out before anything is written (refusals leave it as it was); with @a overwrite clear the wedge it
    holds. Returns the wedge.json to resume, or None. InputError names the folder and the file in the way."""
    try:
        return _prepare(wedge, out, resume, overwrite)
    except OSError as e:
        raise InputError(f"--out {out}: cannot use this folder ({e.strerror or e})") from None


def _prepare(wedge: Wedge, out: Path, resume: bool, overwrite: bool) -> dict | None:
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    old = read_result(out) if out.is_dir() else None
    if old is None:
        if out.is_dir():
            _check_new_folder(out)
        return None
    same = old.get("identity") == wedge.identity
    if not same and not overwrite:
        raise InputError(f"--out {out}: holds another wedge ('{old['name']}', {len(old['variants'])} variants); "
                         "pass --overwrite to replace it or use another folder")
    if same and not resume and not overwrite:
        started = [v["bake"] for v in old["variants"] if frames_done(out / v["bake"])]
        if started:
            raise InputError(f"--out {out}: already holds this wedge's bakes ({len(started)} of "
                             f"{len(wedge.variants)} variants started); pass --resume to continue it or "
                             "--overwrite to bake it anew")
    _check_owned(wedge, out, old)  # every refusal before the first deletion
    if overwrite:
        _clear_wedge(out, old)
        old = None
    for v in wedge.variants:  # a bake folder of ours that holds another scene's bake
        d = out / v.name
        m = bake_manifest(d)
        scene = m.get("scene") if m is not None and isinstance(m.get("scene"), dict) else {}
        if m is not None and scene.get("sha256") != v.digest:
            if not overwrite:
                raise InputError(f"--out {out}: {v.name}/ holds the bake of another scene ('{scene.get('name', '?')}');"
                                 " pass --overwrite to replace it")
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
