"""Writes the wedge files of presets/wedges/ (format saucepan.wedge/1, docs/wedge.md): the paper's nozzle series as
wedges of one base scene each, at preview and paper resolution. Run it after changing it
(``.venv/bin/python presets/wedges/make_wedges.py``); a test checks that the committed files are what it writes, and
that each variant's scene is the shipped scene of the same name in presets/scenes/ (where one is shipped).

    fig1_honey_mayo       Fig. 1: honey and mayo at 0, 25, 50, 75, 100 % honey, and 50:50 with linear blending
                          (Fig. 1b) and random particle labels (Fig. 1c)
    fig9_cutlet_mayo      Fig. 9: pork cutlet sauce and mayo, the same seven
    fig10_honey_oyster    Fig. 10: honey and oyster sauce, the same seven
    fig11_mustard_mayo_honey  Fig. 11: the mustard-mayo-honey triangle: its corners, the midpoints of its edges and
                          its centre (33:33:33)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FORMAT = "saucepan.wedge/1"
RESOLUTIONS = ("preview", "paper")


def _pair(fig, a, b, la, lb, what, res):
    """A two-sauce series (Figs. 1, 9, 10): a:b at 0/25/50/75/100 % of a, and 50:50 linear and labels."""
    variants = []
    for p in (0, 25, 50, 75, 100):
        variants.append({"name": f"{a}{p}_{b}{100 - p}",
                         "set": {f"emitters[0].mixture.{la}": p, f"emitters[0].mixture.{lb}": 100 - p}})
    for blending in ("linear", "labels"):
        variants.append({"name": f"{a}50_{b}50_{blending}",
                         "set": {f"emitters[0].mixture.{la}": 50, f"emitters[0].mixture.{lb}": 50,
                                 "blending": blending}})
    return {
        "format": FORMAT,
        "name": f"Fig. {fig}: {what} ({res})",
        "description": (f"The nozzle series of Fig. {fig} (sections 6.1-6.2): {what} at 0, 25, 50, 75 and 100 % "
                        f"{a} (mass), and 50:50 with linear blending and with random particle labels (standard "
                        "MPM). Every variant is the shipped scene of its name in presets/scenes/."),
        "base": f"../scenes/nozzle_{a}50_{b}50.{res}.json",
        "variants": variants,
    }


def _triangle(res):
    points = [(100, 0, 0), (0, 100, 0), (0, 0, 100), (50, 50, 0), (50, 0, 50), (0, 50, 50), (33, 33, 33)]
    variants = [{"name": f"mustard{m}_mayo{y}_honey{h}",
                 "set": {"emitters[0].mixture.Ms": m, "emitters[0].mixture.My": y, "emitters[0].mixture.Ho": h}}
                for m, y, h in points]
    return {
        "format": FORMAT,
        "name": f"Fig. 11: the mustard-mayo-honey triangle ({res})",
        "description": ("The nozzle series of Fig. 11 (section 6.2): mixtures of mustard, mayo and honey at the "
                        "triangle's corners (each sauce alone), the midpoints of its edges (50:50 pairs) and its "
                        "centre (33:33:33), by mass. The 100:0:0, 50:50:0, 50:0:50 and 33:33:33 variants are the "
                        "shipped scenes of their names in presets/scenes/."),
        "base": f"../scenes/nozzle_mustard33_mayo33_honey33.{res}.json",
        "variants": variants,
    }


def wedges() -> dict[str, dict]:
    out = {}
    for res in RESOLUTIONS:
        out[f"fig1_honey_mayo.{res}"] = _pair(1, "honey", "mayo", "Ho", "My", "honey and mayo", res)
        out[f"fig9_cutlet_mayo.{res}"] = _pair(9, "cutlet", "mayo", "To", "My", "pork cutlet sauce and mayo", res)
        out[f"fig10_honey_oyster.{res}"] = _pair(10, "honey", "oyster", "Ho", "Oy", "honey and oyster sauce", res)
        out[f"fig11_mustard_mayo_honey.{res}"] = _triangle(res)
    return out


def write_all(folder: Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, d in wedges().items():
        p = folder / f"{name}.json"
        p.write_text(json.dumps(d, indent=1) + "\n", encoding="utf-8")
        written.append(p)
    return written


if __name__ == "__main__":
    files = write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
    print(f"wrote {len(files)} files")
