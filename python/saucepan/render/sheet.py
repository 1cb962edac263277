"""The contact sheet of a render: the rendered frames in a grid, each titled with its frame number and time, saved
as every figure is (saucepan.plotting.save_png: whole or not at all)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..errors import InputError
from ..plotting import save_png


def render_sheet(images: Sequence[Path], frames: Sequence[int], out: Path, m: dict, columns: int = 3,
                 what: str = "") -> Path:
    """The rendered frames in a grid, each titled with its frame number and time; InputError naming @a what (who
    wrote the images: the Blender) and the image if one is not a readable picture."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    st = m.get("settings") or {}
    fps, fs = float(st.get("fps", 50.0)), int(st.get("frame_start", 1))
    pics = []
    for p in images:
        try:
            pics.append(mpimg.imread(str(p)))
        except (OSError, ValueError, SyntaxError) as e:  # Pillow's errors for a damaged or truncated PNG
            raise InputError(f"{what + ': ' if what else ''}{Path(p).name} is not a readable image ({e}); nothing "
                             "was replaced") from None
    h, w = pics[0].shape[:2]
    cols = min(columns, len(pics))
    rows = (len(pics) + cols - 1) // cols
    scale = min(1.0, 400 / w)  # each panel at most 400 px wide
    pw, ph, label, top, gap, dpi = round(w * scale), round(h * scale), 18, 26, 4, 100  # [px]
    width, height = cols * (pw + gap) - gap, top + rows * (ph + label)
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    for i, (img, f) in enumerate(zip(pics, frames)):
        r, c = divmod(i, cols)
        y0 = height - top - (r + 1) * (ph + label)  # the panel's bottom [px from the figure's bottom]
        ax = fig.add_axes([c * (pw + gap) / width, y0 / height, pw / width, ph / height])
        ax.imshow(img, interpolation="antialiased")
        ax.set_axis_off()
        fig.text((c * (pw + gap) + pw / 2) / width, (y0 + ph + 4) / height, f"frame {f}   t = {(f - fs) / fps:.2f} s",
                 ha="center", va="bottom", fontsize=8)
    name = (m.get("scene") or {}).get("name", "")
    fig.text(0.5, 1 - 6 / height, f"{name}: Cycles render", ha="center", va="top", fontsize=9)
    return save_png(fig, out, f"--out {out}", dpi=dpi)
