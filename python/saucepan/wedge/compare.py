"""The comparison of a wedge's variants (:func:`compare`, ``saucepan wedge compare DIR``): a contact sheet with one row
per variant at the same frames (saucepan preview's panels), and each variant's front along a direction over time
(:func:`saucepan.measure.measure_front`), into wedge.json and a matplotlib plot. Both pictures are written atomically:
a reader sees the old picture or the new one."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

from ..cache.folder import NoBake, frame_path, open_bake
from ..errors import InputError
from ..measure import check_axis
from .record import COMPARE, COMPARE_FILES, compare_owned, no_link, read_result, save_result, status

#: The contact sheet's frames, evenly spread over those every variant finished.
COMPARE_FRAMES = 6
#: The pictures' resolution [dots per inch].
DPI = 100


def _even(frames: list[int], count: int) -> list[int]:
    if len(frames) <= count:
        return list(frames)
    return [frames[round(i * (len(frames) - 1) / (count - 1))] for i in range(count)] if count > 1 else [frames[-1]]


def _baked(out: Path, variants: list[dict]) -> list[tuple[dict, Path, dict]]:
    """(variant, its bake folder, its bake.json) of each of wedge.json's @a variants that has a finished frame; a
    variant not started has no bake folder (or no bake.json) yet."""
    rows = []
    for v in variants:
        try:
            d, m = open_bake(out / v["bake"])
        except NoBake:
            continue
        if m.get("completed"):
            rows.append((v, d, m))
    return rows


def compare(out: str | Path, frames: Sequence[int] | None = None, direction=None, origin=None,
            count: int = COMPARE_FRAMES, log: Callable[[str], None] = lambda s: None) -> dict:
    """The comparison of a wedge's variants: ``DIR/compare/contact_sheet.png`` (one row per variant, the same
    frames: @a frames, or @a count evenly spread over those every variant finished), and each variant's front along
    @a direction from @a origin [m] over time (default: downhill on its scene's first plane collider, from under its
    first emitter) into wedge.json and ``DIR/compare/front.png``. Returns wedge.json's ``comparison``."""
    out = Path(out)
    check_axis(direction, origin)
    r = status(out)
    owned = _check_compare_folder(out, r)
    rows = _baked(out, r["variants"])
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
    # wedge.json lists the files first, so that a stop while they are drawn leaves nothing it does not own
    files = sorted(owned | {f"{COMPARE}/{n}" for n in COMPARE_FILES})
    raw = read_result(out)
    raw["comparison"] = {**(raw.get("comparison") or {}), "files": files}
    save_result(out, raw)
    (out / COMPARE).mkdir(exist_ok=True)
    sheet = _sheet(out, r, rows, chosen, log) if chosen else None
    if sheet is None:  # an older sheet of ours would show frames this comparison did not draw
        (out / COMPARE / COMPARE_FILES[0]).unlink(missing_ok=True)
    fronts = _fronts(out, r, rows, direction, origin, log)
    comparison = {"frames": chosen, "sheet": f"{COMPARE}/{sheet.name}" if sheet else None,
                  "front_plot": f"{COMPARE}/{COMPARE_FILES[1]}", "variants": [v["name"] for v, _, _ in rows],
                  "files": files, "made": time.time()}
    raw = read_result(out)
    raw["comparison"] = comparison
    for v in raw["variants"]:
        if v["name"] in fronts:
            v["front"] = fronts[v["name"]]
    save_result(out, raw)
    return comparison


def _check_compare_folder(out: Path, r: dict) -> set[str]:
    """The comparison's files wedge.json lists (compare/NAME); InputError if compare/ or one of its files is a
    link, or a file compare would write is there but not listed (a user's picture is never replaced)."""
    owned = compare_owned(r.get("comparison"))
    folder = no_link(out, COMPARE)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: is a file, where the wedge's comparison folder goes; move it away")
    for name in COMPARE_FILES:
        p = no_link(out, f"{COMPARE}/{name}")
        if p.exists() and f"{COMPARE}/{name}" not in owned:
            raise InputError(f"{p}: is not the comparison's own picture (wedge.json does not list it); compare does "
                             "not replace it: move it away, then compare again")
    return owned


def _pyplot():
    """matplotlib's pyplot on the Agg backend: the pictures are files, drawn without a display."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, what: str, log) -> Path:
    """Write @a fig to @a path (atomically, plotting.save_png) and close it, whatever happens; log "what: path"."""
    from ..plotting import save_png

    save_png(fig, path, f"{what} {path}", DPI)
    log(f"{what}: {path}")
    return path


def _sheet(out: Path, r: dict, rows: list, chosen: list[int], log) -> Path:
    """The contact sheet: a row per variant, a column per frame of @a chosen (saucepan preview's panels)."""
    from ..preview import draw_frame

    plt = _pyplot()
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
    return _save(fig, out / COMPARE / "contact_sheet.png", "contact sheet", log)


def _fronts(out: Path, r: dict, rows: list, direction, origin, log) -> dict:
    """Each variant's front over time, plotted into DIR/compare/front.png; returns {variant: its wedge.json
    front} (source, axis, per frame time [s] and front [m])."""
    from ..measure import measure_front

    plt = _pyplot()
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
    _save(fig, out / COMPARE / "front.png", "front plot", log)
    return fronts
