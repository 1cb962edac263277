"""Draws the steak scene's sauce before and after the nozzles jittered their particles (docs/surfacing.md, "The
particles' arrangement"): for each bake, the frame rendered by ``saucepan render`` and the lower 70% of its particles
seen from above, coloured by height [mm].

    .venv/bin/saucepan bake presets/scenes/steak_cutlet50_bbq50.preview.json --out A --frames 1:41
    (the same with "jitter": 0 in emitters[0], into B), then saucepan render A --frames 41 --out A.png, and B
    .venv/bin/python docs/images/emission_jitter.py OUT.png --frame 41 "lattice=B:B.png" "jittered=A:A.png"
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from saucepan import _core  # noqa: E402
from saucepan.bake import frame_path  # noqa: E402
from saucepan.measure import arrangement  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--frame", type=int, required=True)
    ap.add_argument("panels", nargs="+", help="LABEL=BAKE_DIR:RENDER_PNG")
    a = ap.parse_args()
    fig, axes = plt.subplots(2, len(a.panels), figsize=(5.2 * len(a.panels), 9.6), squeeze=False)
    for col, spec in enumerate(a.panels):
        label, rest = spec.split("=", 1)
        bake, png = rest.split(":", 1)
        axes[0, col].imshow(plt.imread(png)[40:420, 120:520])
        axes[0, col].set_axis_off()
        r = arrangement(bake, [a.frame])[0]
        axes[0, col].set_title(f"{label}, frame {a.frame}: nearest neighbour median {r.nn_median:.2f} spacings,\n"
                               f"{100 * r.gap_over_1:.1f}% of the sauce farther than 1 spacing from a particle",
                               fontsize=9)
        x = _core.read_points(str(frame_path(bake, "particles", a.frame))).positions
        low = x[:, 2] < np.percentile(x[:, 2], 70)
        ax = axes[1, col]
        sc = ax.scatter(1e3 * x[low, 0], 1e3 * x[low, 1], c=1e3 * x[low, 2], s=0.6, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title("the lower 70% of the particles, from above", fontsize=9)
        fig.colorbar(sc, ax=ax, shrink=0.7, label="height z [mm]")
    fig.tight_layout()
    fig.savefig(a.out, dpi=72)


if __name__ == "__main__":
    main()
