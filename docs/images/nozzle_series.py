"""Draws a nozzle series side by side, as the paper's footage shows it (Fig. 1): each bake's sauce seen straight onto
the plate, downhill pointing down, at one time, with its front.

    .venv/bin/python docs/images/nozzle_series.py OUT.png --time 3 LABEL=BAKE_DIR ...

Each panel is a height map of the surface file (the inside voxels of ``surface``, projected onto the plate: how high
the sauce stands above each point of the plate), hill-shaded, coloured by the particles' mixture (the weighted mean
of the presets' display colours, from the points file). The dashed line is the front (``saucepan measure front``),
the circle the nozzle. Plate axes and origin are those ``saucepan measure front`` uses by default."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from saucepan import _core
from saucepan.bake import frame_path, read_manifest
from saucepan.materials import hex_rgb
from saucepan.measure import bake_axis, front_of_file

PIXEL = 0.00025  # [m] per pixel of the height map (the preview's voxel)


def plate_frame(axis):
    """Unit vectors (downhill u, across v, normal w) of the plate of a bake's axis."""
    u = axis.direction
    w = np.array([-u[2], 0.0, u[0]]) if abs(u[1]) < 1e-12 else np.cross(np.cross(u, [0, 0, 1]), u)
    w /= np.linalg.norm(w)
    return u, np.cross(w, u), w


def panel(bake: Path, frame: int, extent):
    """(rgb image, front [m], nozzle radius [m]) of one bake at @a frame, over @a extent = (u0, u1, v0, v1) [m]."""
    m = read_manifest(bake)
    axis = bake_axis(bake)
    u, v, w = plate_frame(axis)
    d = _core.read_level_set(str(frame_path(bake, "surface", frame)), "surface", inside_only=True)
    rel = d.positions - axis.origin
    pu, pv, pw = rel @ u, rel @ v, rel @ w
    u0, u1, v0, v1 = extent
    nu, nv = int(round((u1 - u0) / PIXEL)), int(round((v1 - v0) / PIXEL))
    iu = np.clip(((pu - u0) / PIXEL).astype(int), 0, nu - 1)
    iv = np.clip(((pv - v0) / PIXEL).astype(int), 0, nv - 1)
    height = np.zeros(nu * nv)
    np.maximum.at(height, iu * nv + iv, pw - d.values)  # the top of the sauce above the plate [m]
    height = height.reshape(nu, nv)
    # colour: the particles' mixtures, averaged per pixel
    pts = _core.read_points(str(frame_path(bake, "particles", frame)))
    colors = {mat["label"]: np.array(hex_rgb(mat.get("color", ""))) for mat in m.get("materials", [])}
    mix = pts.mixture / np.maximum(pts.mixture.sum(1, keepdims=True), 1e-12)
    rgb_p = sum(mix[:, j:j + 1] * colors.get(lab, np.array(hex_rgb(""))) for j, lab in enumerate(pts.labels))
    qrel = pts.positions - axis.origin
    ju = np.clip(((qrel @ u - u0) / PIXEL).astype(int), 0, nu - 1)
    jv = np.clip(((qrel @ v - v0) / PIXEL).astype(int), 0, nv - 1)
    k = ju * nv + jv
    count = np.bincount(k, minlength=nu * nv).astype(float)
    rgb = np.stack([np.bincount(k, rgb_p[:, c], minlength=nu * nv) for c in range(3)], 1)
    mean = rgb.sum(0) / max(count.sum(), 1)
    rgb = np.where(count[:, None] > 0, rgb / np.maximum(count[:, None], 1), mean).reshape(nu, nv, 3)
    from matplotlib.colors import LightSource

    shaded = LightSource(azdeg=315, altdeg=45).shade_rgb(np.clip(rgb, 0, 1), height / PIXEL, blend_mode="soft",
                                                         fraction=1.0)
    plate = np.array(hex_rgb("#9aa0a6"))  # brushed aluminium
    img = np.where((height > 0)[..., None], shaded, plate)
    fr = front_of_file(frame_path(bake, "surface", frame), axis.direction, axis.origin)
    return img, fr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out")
    ap.add_argument("bakes", nargs="+", metavar="LABEL=BAKE_DIR")
    ap.add_argument("--time", type=float, default=3.0, help="time shown [s] (default 3)")
    ap.add_argument("--down", type=float, default=0.040, help="plate shown downhill of the nozzle [m]")
    ap.add_argument("--up", type=float, default=0.008, help="plate shown uphill of the nozzle [m]")
    ap.add_argument("--across", type=float, default=0.030, help="plate width shown [m]")
    ap.add_argument("--title", default="")
    a = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [b.split("=", 1) for b in a.bakes]
    extent = (-a.up, a.down, -a.across / 2, a.across / 2)
    fig, axes = plt.subplots(1, len(items), figsize=(1.45 * len(items) + 0.2, 1.45 * (a.down + a.up) / a.across + 0.6),
                             squeeze=False)
    for ax, (label, path) in zip(axes[0], items):
        bake = Path(path)
        m = read_manifest(bake)
        s = m["settings"]
        frame = int(round(s["frame_start"] + a.time * s["fps"]))
        img, fr = panel(bake, frame, extent)
        ax.imshow(img, extent=(1e3 * extent[2], 1e3 * extent[3], 1e3 * extent[1], 1e3 * extent[0]),
                  interpolation="bilinear")
        ax.axhline(1e3 * fr, color="#ffd54a", lw=0.8, ls="--")
        ax.add_patch(plt.Circle((0, 0), 2.5, fill=False, color="white", lw=0.6))
        ax.set_title(f"{label}\n{1e3 * fr:.1f} mm", fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([0, 10, 20, 30, 40] if a.down >= 0.04 else [0, 10, 20, 30])
        ax.tick_params(labelsize=6)
    axes[0][0].set_ylabel("down the plate from under the nozzle [mm]", fontsize=6)
    fig.suptitle(a.title or f"t = {a.time:g} s", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=150)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
