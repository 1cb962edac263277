"""A contact sheet of a bake, drawn without a renderer: ``saucepan preview DIR --out sheet.png``.

Each panel is one frame seen from the side (looking along +y: x to the right, z up, metres), every particle a dot
coloured by its mixture (the weighted mean of the constituents' display colours, from bake.json). The particles
are read back from the frame's points file, so the sheet shows exactly what was cached.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _core
from .cache.folder import frame_path, open_bake
from .errors import InputError
from .materials import hex_rgb
from .plotting import save_png
from .schema import check_output_file


def contact_sheet(bake_dir: str | Path, out: str | Path, columns: int = 4, count: int = 8,
                  flag: str = "--out") -> Path:
    """Draw up to ``count`` frames of the bake in ``bake_dir``, evenly spread, to the PNG ``out``; errors about
    ``out`` name it as the command line's ``flag``."""
    check_output_file(out, flag, (".png",))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bake_dir, m = open_bake(bake_dir)
    out = Path(out)
    if columns < 1 or count < 1:
        raise InputError(f"--columns and --count: must be >= 1, got {columns} and {count}")
    frames = [f for f in m.get("completed", []) if frame_path(bake_dir, "particles", f).exists()]
    if not frames:
        raise InputError(f"{bake_dir}: holds no finished frame with a points file (output.points)")
    if len(frames) > count:
        frames = [frames[round(i * (len(frames) - 1) / (count - 1))] for i in range(count)] if count > 1 \
            else [frames[-1]]
    dom = m.get("settings", {}).get("domain", {})
    lo, hi = dom.get("min"), dom.get("max")

    rows = (len(frames) + columns - 1) // columns
    cols = min(columns, len(frames))
    aspect = (hi[2] - lo[2]) / (hi[0] - lo[0]) if lo and hi else 0.75
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * cols * aspect * rows / cols + 0.6),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, f in zip(axes.flat, frames):
        draw_frame(ax, bake_dir, m, f)
    names = ", ".join(f"{mat['label']} ({mat.get('name', '')})" for mat in m.get("materials", []))
    fig.suptitle(f"{m.get('scene', {}).get('name', bake_dir.name)}: side view (x right, z up); {names}",
                 fontsize=8)
    fig.tight_layout()
    return save_png(fig, out, f"{flag} {out}", dpi=110)


def frame_colors(manifest: dict, labels) -> np.ndarray:
    """The display colour (sRGB, 0-1) of each constituent @a labels names, from bake.json's materials."""
    colors = {mat["label"]: hex_rgb(mat.get("color", "")) for mat in manifest.get("materials", [])}
    return np.array([colors.get(label, hex_rgb("")) for label in labels], dtype=float).reshape(-1, 3)


def draw_frame(ax, bake_dir: str | Path, manifest: dict, frame: int, title: str | None = None) -> int:
    """Draw frame @a frame of the bake in @a bake_dir (its bake.json already read: @a manifest) on the matplotlib
    axes @a ax: the side view, every particle a dot of its mixture's colour; returns the particle count. The
    title is the frame, its time [s] and the particle count unless @a title is given."""
    d = _core.read_points(str(frame_path(Path(bake_dir), "particles", frame)))
    x = d.positions
    if len(x):
        w = d.mixture.sum(1, keepdims=True)
        rgb = np.clip(d.mixture @ frame_colors(manifest, d.labels) / np.where(w > 0, w, 1), 0, 1)
        order = np.argsort(x[:, 1])[::-1]  # far particles first, near ones on top
        ax.scatter(x[order, 0], x[order, 2], c=rgb[order], s=1.5, linewidths=0)
    settings = manifest.get("settings", {})
    dom = settings.get("domain", {})
    lo, hi = dom.get("min"), dom.get("max")
    if lo and hi:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[2], hi[2])
    ax.set_facecolor("#2b2b2b")  # light sauces (mayo) show on a dark ground
    ax.set_aspect("equal")
    ax.set_axis_on()
    ax.set_xticks([])
    ax.set_yticks([])
    fps, fs = settings.get("fps", 50.0), settings.get("frame_start", 1)
    ax.set_title(f"frame {frame}  t = {(frame - fs) / fps:.2f} s  ({len(x):,} particles)" if title is None else title,
                 fontsize=7)
    return len(x)
