"""Writes the example scenes of presets/scenes/ and the meshes they use (meshes/*.obj), from code: nothing is
downloaded. Run it after changing it (``.venv/bin/python presets/scenes/make_scenes.py``); a test checks that the
committed files are what it writes.

Every scene comes at two resolutions: ``<name>.preview.json`` (a few seconds of animation bake in minutes on 2
cores) and ``<name>.paper.json`` (the cell size and grid of the paper's Table 2). The paper's grids are y-up; ours
are z-up, so its (x, y, z) resolution is our (x, z, y). A frame is 1/50 s as in Table 2.

    nozzle_*     section 6.1-6.2 (Figs. 1, 9, 10, 11): a nozzle extrudes a mixture onto a 45 degree plate; the name
                 gives the mixing percentages (honey-mayo, pork cutlet sauce-mayo, honey-oyster sauce at 0, 25, 50,
                 75, 100 %, and points of the mustard-mayo-honey triangle)
    celery_*     section 6.3 (Fig. 12): a celery stick dipped into mustard, mayo and a half-and-half mixture
    cup_*        section 6.4 (Fig. 13): mayo and honey halves in a cup, stirred by a spoon (or left alone)
    steak_*      section 6.5 (Fig. 14): pork cutlet sauce, BBQ sauce and a mixture poured onto a steak
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from saucepan.meshio import write_obj

HERE = Path(__file__).resolve().parent
FPS = 50.0  # Table 2: a frame is 1/50 s
FORMAT = "saucepan.scene/1"


# --- meshes (metres, closed and outward-facing, so that OpenVDB's mesh-to-SDF sees an inside) --------------------

def _rings_to_mesh(rings: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """A closed tube through rings of equal vertex count (each ring counter-clockwise seen from +z), capped at both
    ends by fans around the ring centres."""
    n = len(rings[0])
    verts = list(np.concatenate(rings))
    tris = []
    for r in range(len(rings) - 1):
        a, b = r * n, (r + 1) * n
        for i in range(n):
            j = (i + 1) % n
            tris += [[a + i, a + j, b + j], [a + i, b + j, b + i]]
    c0 = len(verts)
    verts.append(rings[0].mean(0))
    c1 = len(verts)
    verts.append(rings[-1].mean(0))
    last = (len(rings) - 1) * n
    for i in range(n):
        j = (i + 1) % n
        tris.append([c0, j, i])
        tris.append([c1, last + i, last + j])
    return np.array(verts), np.array(tris)


def cup_mesh(inner_radius, wall, bottom, height, segments=64):
    """An open cup: a cylindrical shell with a floor; its axis is z, its outside bottom at z = 0, centred on 0."""
    ro, ri = inner_radius + wall, inner_radius
    th = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    # profile (r, z) going around the shell's cross-section: outside up, over the rim, inside down, floor inwards
    profile = [(0.0, 0.0), (ro, 0.0), (ro, height), (ri, height), (ri, bottom), (0.0, bottom)]
    verts, tris = [], []
    ring_index = []
    for r, z in profile:
        if r == 0.0:
            ring_index.append(len(verts))
            verts.append([0.0, 0.0, z])
        else:
            ring_index.append(len(verts))
            verts += [[r * ci, r * si, z] for ci, si in zip(c, s)]
    n = segments
    for k in range(len(profile) - 1):
        (ra, _), (rb, _) = profile[k], profile[k + 1]
        a, b = ring_index[k], ring_index[k + 1]
        for i in range(n):
            j = (i + 1) % n
            if ra == 0.0:
                tris.append([a, b + j, b + i])  # the outside floor, facing -z
            elif rb == 0.0:
                tris.append([a + i, a + j, b])  # the inside floor, facing +z
            else:
                tris += [[a + i, a + j, b + j], [a + i, b + j, b + i]]
    return np.array(verts), np.array(tris)


def celery_mesh(length=0.07, outer=0.007, inner=0.0045, opening=100.0, segments=24):
    """A celery stalk: an annular sector (a 'C', open by ``opening`` degrees) extruded along z from 0 to length."""
    half = math.radians(180 - opening / 2)
    th = np.linspace(-half, half, segments)
    outer_arc = np.stack([outer * np.cos(th), outer * np.sin(th)], 1)
    inner_arc = np.stack([inner * np.cos(th[::-1]), inner * np.sin(th[::-1])], 1)
    profile = np.concatenate([outer_arc, inner_arc])  # counter-clockwise
    m = len(profile)
    verts = [[x, y, 0.0] for x, y in profile] + [[x, y, length] for x, y in profile]
    tris = []
    for i in range(m):
        j = (i + 1) % m
        tris += [[i, j, m + j], [i, m + j, m + i]]
    # caps: the C is a strip of quads between matching outer and inner points
    for i in range(segments - 1):
        o0, o1 = i, i + 1
        i0, i1 = 2 * segments - 1 - i, 2 * segments - 2 - i
        tris += [[o0, i0, o1], [o1, i0, i1]]  # bottom, facing -z
        tris += [[m + o0, m + o1, m + i0], [m + o1, m + i1, m + i0]]  # top, facing +z
    return np.array(verts), np.array(tris)


def spoon_mesh(length=0.075, segments=24, stations=40):
    """A solid spoon standing on its tip at the origin, handle up +z: elliptical sections lofted along z, wide and
    flat at the bowl, narrow along the handle."""
    zs = np.linspace(0.0, length, stations)
    rings = []
    for z in zs:
        u = z / length
        if u < 0.3:  # the bowl: an ellipse growing then shrinking
            t = u / 0.3
            a = 0.0025 + 0.0045 * math.sin(math.pi * min(1.0, t * 1.25) ** 0.8)
            b = 0.0012 + 0.0012 * math.sin(math.pi * t)
        else:  # the neck and handle
            a, b = 0.0025 + 0.001 * (u - 0.3), 0.001
        th = np.linspace(0, 2 * np.pi, segments, endpoint=False)
        rings.append(np.stack([a * np.cos(th), b * np.sin(th), np.full(segments, z)], 1))
    return _rings_to_mesh(rings)


def steak_mesh(lx=0.036, ly=0.026, h=0.008, power=4.0, segments=64):
    """A steak: a superellipse slab (|x/a|^p + |y/b|^p = 1) from z = 0 to h, centred on 0 in x and y."""
    th = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    x = (lx / 2) * np.sign(c) * np.abs(c) ** (2 / power)
    y = (ly / 2) * np.sign(s) * np.abs(s) ** (2 / power)
    rings = [np.stack([x, y, np.full(segments, z)], 1) for z in (0.0, h)]
    return _rings_to_mesh(rings)


def half_cylinder_mesh(radius, z0, z1, side, segments=32):
    """Half of a cylinder about z: x >= 0 for side = +1, x <= 0 for side = -1 (a fill region)."""
    th = np.linspace(-np.pi / 2, np.pi / 2, segments) if side > 0 else np.linspace(np.pi / 2, 3 * np.pi / 2, segments)
    ring = np.stack([radius * np.cos(th), radius * np.sin(th)], 1)
    rings = [np.concatenate([ring, np.full((segments, 1), z)], 1) for z in (z0, z1)]
    return _rings_to_mesh(rings)


# --- scenes -------------------------------------------------------------------------------------------------

def _quat_z(deg):
    a = math.radians(deg) / 2
    return [round(math.cos(a), 9), 0.0, 0.0, round(math.sin(a), 9)]


def _quat_y(deg):
    a = math.radians(deg) / 2
    return [round(math.cos(a), 9), 0.0, round(math.sin(a), 9), 0.0]


def _grid(paper_cells, paper_dx, res):
    """Domain corner [m] and cell size [m]: Table 2's grid for 'paper', half as many cells, twice as wide, for
    'preview' (rounded up to whole cells)."""
    if res == "paper":
        return [round(n * paper_dx, 9) for n in paper_cells], paper_dx
    dx = 2 * paper_dx
    return [round(math.ceil(n / 2) * dx, 9) for n in paper_cells], dx


def _scene(name, description, res, grid, frames, blending="nonlinear", **parts):
    hi, cell = _grid(*grid, res)
    lo = [0.0, 0.0, 0.0]
    d = {
        "format": FORMAT,
        "name": f"{name} ({res})",
        "description": description,
        "units": "SI",
        "time": {"fps": FPS, "frame_start": 1, "frame_end": frames},
        "domain": {"min": lo, "max": hi, "cell_size": cell, "walls": {"default": "separate", "z-": "sticky"}},
        "blending": blending,
        "solver": {"moduli_scale": 0.1},  # Fig. 7: moduli x0.1 flow alike and allow 3x longer substeps
    }
    d.update(parts)
    d["output"] = {"surface": True, "points": True, "checkpoint_every": 10}
    return d


def _pct_name(parts):
    return "_".join(f"{word}{pct}" for word, pct in parts)


NOZZLE_GRID = ((110, 60, 76), 0.0005)  # Table 2: 0.05 cm, 110 x 76 x 60 cells (y-up)


def nozzle(parts, labels, res):
    """parts: [(word, percent)], labels: the preset label of each word."""
    slope = math.radians(45)
    impact = [0.012, 0.015, 0.018]
    mixture = {labels[w]: p for w, p in parts}
    what = ", ".join(f"{p}% {w}" for w, p in parts)
    return _scene(
        f"nozzle: {what}",
        f"Section 6.1-6.2 nozzle experiment: {what} (mass) extruded through a 5 mm nozzle at 0.15 m/s for 0.75 s "
        "onto a sticky 45 degree plate; compare the fronts of the series (Figs. 1, 9-11).",
        res, NOZZLE_GRID, 101,
        emitters=[{"center": [0.012, 0.015, 0.034], "direction": [0, 0, -1], "radius": 0.0025, "speed": 0.15,
                   "start": 0.0, "stop": 0.75, "mixture": mixture}],
        colliders=[{"shape": "plane", "point": impact, "normal": [round(math.sin(slope), 9), 0.0,
                                                                   round(math.cos(slope), 9)],
                    "boundary": "sticky"}],
    )


CELERY_GRID = ((66, 66, 36), 0.0012)  # Table 2: 0.12 cm, 66 x 36 x 66 cells


def celery(mixture, blending, what, res):
    c = [0.0396, 0.0396]
    tilt = _quat_y(20)
    return _scene(
        f"celery dip: {what}",
        f"Section 6.3 (Fig. 12): a celery stalk dipped into {what} in a dish and pulled out again.",
        res, CELERY_GRID, 101, blending=blending,
        fills=[{"shape": "cylinder", "a": c + [0.0036], "b": c + [0.0156], "radius": 0.024, "mixture": mixture}],
        colliders=[
            {"shape": "mesh", "file": "meshes/dish.obj", "boundary": "sticky",
             "motion": {"times": [0.0], "positions": [c + [0.0]], "rotations": [[1, 0, 0, 0]]}},
            {"shape": "mesh", "file": "meshes/celery.obj", "boundary": "sticky",
             "motion": {"times": [0.0, 0.6, 0.9, 1.8], "rotations": [tilt] * 4,
                        "positions": [[0.034, 0.0396, 0.020], [0.034, 0.0396, 0.007], [0.036, 0.0396, 0.007],
                                      [0.040, 0.0396, 0.030]]}},
        ],
    )


CUP_GRID = ((63, 63, 55), 0.0012)  # Table 2: 0.12 cm, 63 x 55 x 63 cells


def cup(spoon, blending, res):
    c = [0.0378, 0.0378]
    colliders = [{"shape": "mesh", "file": "meshes/cup.obj", "boundary": "sticky",
                  "motion": {"times": [0.0], "positions": [c + [0.0]], "rotations": [[1, 0, 0, 0]]}}]
    if spoon:
        # lower the spoon into the sauce in 0.4 s, then stir two turns of radius 13 mm, one per second
        times, positions, rotations = [0.0, 0.4], [[c[0] + 0.013, c[1], 0.030], [c[0] + 0.013, c[1], 0.0055]], \
            [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
        for k in range(1, 41):
            a = 2 * math.pi * k / 20
            times.append(round(0.4 + k * 0.05, 6))
            positions.append([round(c[0] + 0.013 * math.cos(a), 7), round(c[1] + 0.013 * math.sin(a), 7), 0.0055])
            rotations.append(_quat_z(math.degrees(a)))  # the bowl's flat face pushes the sauce round
        colliders.append({"shape": "mesh", "file": "meshes/spoon.obj", "boundary": "slip",
                          "motion": {"times": times, "positions": positions, "rotations": rotations}})
    what = ("stirred by a spoon" if spoon else "left alone") + (f", {blending} blending" if spoon else "")
    return _scene(
        f"cup: mayo and honey {what}",
        "Section 6.4 (Fig. 13): mayo (My, the white half) and honey (Ho, the brown half) side by side in a cup, "
        + ("stirred by a spoon." if spoon else "without interaction: the fluid flows slowly."),
        res, CUP_GRID, 126 if spoon else 101, blending=blending,
        materials=["My", "Ho"],
        fills=[{"shape": "mesh", "file": "meshes/cup_fill_left.obj", "mixture": {"My": 1}},
               {"shape": "mesh", "file": "meshes/cup_fill_right.obj", "mixture": {"Ho": 1}}],
        colliders=colliders,
    )


STEAK_GRID = ((100, 100, 84), 0.0005)  # Table 2: 0.05 cm, 100 x 84 x 100 cells


def steak(mixture, blending, what, res):
    return _scene(
        f"steak: {what}",
        f"Section 6.5 (Fig. 14): {what} poured from 3.5 cm onto a steak.",
        res, STEAK_GRID, 101, blending=blending,
        materials=["To", "Bb"],
        emitters=[{"center": [0.025, 0.025, 0.038], "direction": [0, 0, -1], "radius": 0.0025, "speed": 0.15,
                   "start": 0.0, "stop": 1.0, "mixture": mixture}],
        colliders=[{"shape": "mesh", "file": "meshes/steak.obj", "boundary": "sticky",
                    "motion": {"times": [0.0], "positions": [[0.025, 0.025, 0.0]],
                               "rotations": [_quat_z(15)]}}],
    )


def scenes() -> dict[str, dict]:
    out = {}
    for res in ("preview", "paper"):
        for a, b, la, lb in (("honey", "mayo", "Ho", "My"), ("cutlet", "mayo", "To", "My"),
                             ("honey", "oyster", "Ho", "Oy")):
            for p in (0, 25, 50, 75, 100):
                parts = [(a, p), (b, 100 - p)]
                out[f"nozzle_{_pct_name(parts)}.{res}"] = nozzle(parts, {a: la, b: lb}, res)
        tri = {"mustard": "Ms", "mayo": "My", "honey": "Ho"}
        for parts in ([("mustard", 100), ("mayo", 0), ("honey", 0)], [("mustard", 50), ("mayo", 50), ("honey", 0)],
                      [("mustard", 50), ("mayo", 0), ("honey", 50)], [("mustard", 33), ("mayo", 33), ("honey", 33)]):
            out[f"nozzle_{_pct_name(parts)}.{res}"] = nozzle(parts, tri, res)
        for key, mix, blending, what in (
                ("celery_mustard", {"Ms": 1, "My": 0}, "nonlinear", "mustard"),
                ("celery_mayo", {"Ms": 0, "My": 1}, "nonlinear", "mayo"),
                ("celery_mustard50_mayo50_linear", {"Ms": 1, "My": 1}, "linear",
                 "a half-and-half mustard-mayo mixture, linear blending"),
                ("celery_mustard50_mayo50", {"Ms": 1, "My": 1}, "nonlinear",
                 "a half-and-half mustard-mayo mixture, nonlinear blending")):
            out[f"{key}.{res}"] = celery(mix, blending, what, res)
        out[f"cup_spoon_mayo_honey.{res}"] = cup(True, "nonlinear", res)
        out[f"cup_spoon_mayo_honey_linear.{res}"] = cup(True, "linear", res)
        out[f"cup_mayo_honey.{res}"] = cup(False, "nonlinear", res)
        for key, mix, blending, what in (
                ("steak_cutlet", {"To": 1, "Bb": 0}, "nonlinear", "pork cutlet sauce"),
                ("steak_bbq", {"To": 0, "Bb": 1}, "nonlinear", "BBQ sauce"),
                ("steak_cutlet50_bbq50_linear", {"To": 1, "Bb": 1}, "linear",
                 "a half-and-half cutlet-BBQ mixture, linear blending"),
                ("steak_cutlet50_bbq50", {"To": 1, "Bb": 1}, "nonlinear",
                 "a half-and-half cutlet-BBQ mixture, nonlinear blending")):
            out[f"{key}.{res}"] = steak(mix, blending, what, res)
    return out


def meshes() -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    return {
        "cup": (*cup_mesh(0.028, 0.003, 0.003, 0.05), "a cup: inner radius 28 mm, wall 3 mm, 50 mm tall"),
        "dish": (*cup_mesh(0.026, 0.003, 0.003, 0.018), "a dish: inner radius 26 mm, wall 3 mm, 18 mm tall"),
        "celery": (*celery_mesh(), "a celery stalk: C section, radii 7 and 4.5 mm, 70 mm long"),
        "spoon": (*spoon_mesh(), "a solid spoon, 75 mm, tip at the origin"),
        "steak": (*steak_mesh(), "a steak: superellipse slab 36 x 26 x 8 mm"),
        "cup_fill_left": (*(lambda v, t: (v + [0.0378, 0.0378, 0.0], t))(
            *half_cylinder_mesh(0.0272, 0.0036, 0.0156, -1)), "the cup's mayo half (x < axis), world position"),
        "cup_fill_right": (*(lambda v, t: (v + [0.0378, 0.0378, 0.0], t))(
            *half_cylinder_mesh(0.0272, 0.0036, 0.0156, +1)), "the cup's honey half (x > axis), world position"),
    }


def write_all(folder: Path) -> list[Path]:
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    written = []
    for name, (v, t, comment) in meshes().items():
        p = folder / "meshes" / f"{name}.obj"
        write_obj(p, v, t, [comment, "units: metres; generated by presets/scenes/make_scenes.py"])
        written.append(p)
    for name, d in scenes().items():
        p = folder / f"{name}.json"
        p.write_text(json.dumps(d, indent=1) + "\n", encoding="utf-8")
        written.append(p)
    return written


if __name__ == "__main__":
    files = write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
    print(f"wrote {len(files)} files")
