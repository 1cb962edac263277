"""A rendered look at a bake: ``saucepan render DIR`` renders frames of the bake's surface in Blender with Cycles on
the CPU, headless, and draws a contact sheet of them.

This module never imports ``bpy``: it frames the shot here (numpy, metres), writes a job file and runs Blender as a
program on the add-on's script ``render_bake.py`` (in ``addon/``), which loads the bake through the add-on's own
import (``importer.import_cache``: the Volume sequence, the Volume to Mesh surface, the mixture material). The add-on
is copied, with its saucepan_paths.json, into a temporary BLENDER_USER_SCRIPTS, and Blender runs with
``--factory-startup`` and a temporary BLENDER_USER_CONFIG: the user's own Blender set-up is neither read nor changed.

The shot: a perspective camera (50 mm lens on a 36 mm sensor) looking 25 degrees down at the sauce from a 3/4 view
(25 degrees round from the front). It frames the union of the rendered frames' surfaces (their inside voxels, read
with ``_core.read_level_set``), so that every frame is seen from the same place. A sun from above the camera's
left, a soft grey world, a neutral ground at the domain's floor, the scene's plane colliders as light plates
clipped to the domain, and its solid colliders (boxes, spheres, cylinders, meshes: a cup, a spoon, a steak) in a
light grey, each posed at every frame as the solver had it (all from the scene file bake.json names, if it is still
there and unchanged). The shot then frames the colliders' part of the domain too. When a collider walls the sauce in,
as a cup does, the camera looks 60 degrees down, over the rim. docs/render.md has the numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import _core
from .bake import _write_atomic, frame_path, parse_frames, read_manifest
from .errors import InputError

SCRIPT = "render_bake.py"       # in the add-on's folder
DEFAULT_COUNT = 6               # frames rendered without --frames: evenly spread, the last included
DEFAULT_SAMPLES = 32            # Cycles samples per pixel
DEFAULT_RESOLUTION = (640, 480)  # [px]
MAX_SAMPLES = 65536
MIN_SIDE, MAX_SIDE = 16, 8192   # [px]
LENS_MM, SENSOR_MM = 50.0, 36.0
ELEVATION_DEG = 25.0            # the camera looks this far down [degrees]
AZIMUTH_DEG = 25.0              # ... from this far round the front (-y) towards +x or -x [degrees]
ENCLOSED_ELEVATION_DEG = 60.0  # ... or this far, when a collider walls the sauce in (a cup) [degrees]
GROUND_GREY, PLATE_GREY, COLLIDER_GREY = 0.3, 0.7, 0.8  # their albedos [-]
SUN_STRENGTH = 2.5              # [W/m^2]
WORLD_GREY, WORLD_STRENGTH = 0.5, 0.6
FILL = 0.85                     # the sauce's box fills this fraction of the frame's width or height


@dataclass
class RenderResult:
    frames: list[int]
    images: list[Path]
    sheet: Path | None
    seconds: float                       # wall time of the whole render, Blender's start included [s]
    frame_seconds: list[float] = field(default_factory=list)  # per frame, as Blender timed it [s]
    blender: str = ""                    # the program
    version: str = ""                    # its version
    denoiser: str = ""
    log: Path | None = None              # Blender's output
    reused: bool = False                 # render_bake(reuse=True) found these images up to date and ran no Blender


# ------------------------------------------------------------------------------------------------ command-line values

def parse_frame_list(text: str) -> list[int]:
    """``A``, ``A:B`` (inclusive, as ``saucepan bake --frames``) or several of them separated by commas, in order,
    each frame once."""
    frames: list[int] = []
    parts = [p for p in (text or "").split(",")]
    if not text or not text.strip() or any(not p.strip() for p in parts):
        raise InputError(f"--frames: must be frame numbers or ranges A:B (inclusive) separated by commas, e.g. "
                         f"1,50,100:110, got {text!r}")
    for p in parts:
        try:
            a, b = parse_frames(p)
        except InputError:
            raise InputError(f"--frames: {p.strip()!r} is not a frame A or a range A:B (inclusive, A <= B) of "
                             f"whole numbers; give e.g. 1,50,100:110, got {text!r}") from None
        if b - a >= 100_000:
            raise InputError(f"--frames: the range {p.strip()} has {b - a + 1} frames; at most 100000")
        frames += [f for f in range(a, b + 1) if f not in frames]
    return frames


def parse_resolution(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m or not all(MIN_SIDE <= int(g) <= MAX_SIDE for g in m.groups()):
        raise InputError(f"--resolution: must be WIDTHxHEIGHT in pixels, each {MIN_SIDE} to {MAX_SIDE}, e.g. "
                         f"640x480, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def check_samples(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise InputError(f"--samples: must be a whole number of samples per pixel from 1 to {MAX_SAMPLES}, got {n}")
    return n


def _ranges(frames: Sequence[int]) -> str:
    """1-5, 8, 10-12"""
    out, fs = [], sorted(frames)
    i = 0
    while i < len(fs):
        j = i
        while j + 1 < len(fs) and fs[j + 1] == fs[j] + 1:
            j += 1
        out.append(f"{fs[i]}-{fs[j]}" if j > i else f"{fs[i]}")
        i = j + 1
    return ", ".join(out)


def default_frames(available: Sequence[int], count: int = DEFAULT_COUNT) -> list[int]:
    """``count`` frames spread evenly over ``available`` (sorted), the first and the last included."""
    fs = sorted(available)
    if len(fs) <= count:
        return fs
    if count == 1:
        return [fs[-1]]
    return sorted({fs[round(i * (len(fs) - 1) / (count - 1))] for i in range(count)})


# --------------------------------------------------------------------------------------------------- the bake's frames

def _bake(bake_dir: Path) -> tuple[dict, list[int]]:
    if not bake_dir.is_dir():
        raise InputError(f"{bake_dir}: no such bake folder")
    m = read_manifest(bake_dir)
    if m is None:
        raise InputError(f"{bake_dir}: not a bake folder (no bake.json); give a folder that saucepan bake wrote")
    frames = sorted(f for f in m.get("completed", []) if isinstance(f, int)
                    and frame_path(bake_dir, "surface", f).is_file())
    if not frames:
        raise InputError(f"{bake_dir}: holds no finished frame with a surface file (surface_####.vdb; the scene's "
                         "output.surface must be true)")
    return m, frames


def _with_sauce(m: dict, frames: Sequence[int]) -> list[int]:
    """The frames whose record says they hold particles (all of them if the records do not say)."""
    recs = m.get("frames", {}) if isinstance(m.get("frames"), dict) else {}
    kept = [f for f in frames if not isinstance(recs.get(str(f)), dict) or recs[str(f)].get("particles", 1) != 0]
    return kept or list(frames)


def sauce_bounds(bake_dir: Path, frames: Sequence[int]) -> tuple[np.ndarray, np.ndarray] | None:
    """The box [m] around the inside voxels of the frames' surfaces, or None if every one is empty."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for f in frames:
        path = frame_path(bake_dir, "surface", f)
        try:
            d = _core.read_level_set(str(path), "surface", True)
        except (_core.Error, OSError, ValueError) as e:
            raise InputError(f"{path}: cannot read its level set 'surface' ({e})") from None
        x = np.asarray(d.positions, dtype=float).reshape(-1, 3)
        if len(x):
            v = float(d.voxel_size)
            lo, hi = np.minimum(lo, x.min(0) - v), np.maximum(hi, x.max(0) + v)
    return (lo, hi) if np.all(np.isfinite(lo)) else None


def _baked_scene(m: dict):
    """The scene the bake was made from, if its file is there and still the one baked (else None)."""
    from .scene import load_scene

    path = (m.get("scene") or {}).get("path")
    if not isinstance(path, str) or not Path(path).is_file():
        return None
    try:
        sc = load_scene(path)
        if sc.digest() != m["scene"].get("sha256"):
            return None
    except (InputError, OSError, ValueError, KeyError):
        return None
    return sc


def _scene_planes(sc) -> list[dict]:
    """The scene's plane colliders at rest: drawn as plates clipped to the domain."""
    return [c for c in (sc.data.get("colliders", []) if sc else []) if c.get("shape") == "plane" and "motion" not in c]


def solid_mesh(c: dict, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A collider's solid as a triangle mesh in its own frame: vertices (n by 3) [m], triangles (m by 3). Boxes,
    spheres (a UV sphere), capped cylinders and meshes; what the solver's signed distance is the inside of."""
    kind = c["shape"]
    if kind == "mesh":
        return np.asarray(c["vertices"], float).reshape(-1, 3), np.asarray(c["triangles"], int).reshape(-1, 3)
    if kind == "box":
        lo, hi = np.asarray(c["min"], float), np.asarray(c["max"], float)
        v = np.array([[(lo, hi)[(i >> k) & 1][k] for k in range(3)] for i in range(8)])
        quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
        return v, np.array([t for a, b, cc, d in quads for t in ((a, b, cc), (a, cc, d))])
    u = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(u), np.sin(u)], 1)
    if kind == "sphere":
        rows = segments // 2
        th = np.linspace(0, np.pi, rows + 1)[1:-1]  # the rings between the poles
        r, ctr = float(c["radius"]), np.asarray(c["center"], float)
        v = [ctr + r * np.array([0, 0, 1.0]), ctr - r * np.array([0, 0, 1.0])]
        v += [ctr + r * np.array([np.sin(t) * x, np.sin(t) * y, np.cos(t)]) for t in th for x, y in ring]
        k, tris = segments, []
        idx = lambda i, j: 2 + i * k + j % k
        tris += [(0, idx(0, j), idx(0, j + 1)) for j in range(k)]
        tris += [(1, idx(len(th) - 1, j + 1), idx(len(th) - 1, j)) for j in range(k)]
        for i in range(len(th) - 1):
            for j in range(k):
                tris += [(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)), (idx(i, j), idx(i + 1, j + 1), idx(i, j + 1))]
        return np.array(v), np.array(tris)
    if kind == "cylinder":
        a, b, r = np.asarray(c["a"], float), np.asarray(c["b"], float), float(c["radius"])
        axis = (b - a) / np.linalg.norm(b - a)
        e1 = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        circle = r * (ring[:, :1] * e1 + ring[:, 1:] * e2)
        k = segments
        v = np.vstack([a + circle, b + circle, [a, b]])
        tris = []
        for j in range(k):
            jn = (j + 1) % k
            tris += [(j, jn, k + jn), (j, k + jn, k + j), (2 * k, jn, j), (2 * k + 1, k + j, k + jn)]
        return v, np.array(tris)
    raise ValueError(f"no solid for a collider of shape {kind!r}")


def pose_at(motion: dict, t: float) -> tuple[list[float], list[float]]:
    """A rigid motion's pose at time @a t [s]: position [m] and unit quaternion [w, x, y, z], as the solver
    interpolates its keyframes (linear in position, slerp along the shorter arc, held outside the keys)."""
    times = np.asarray(motion["times"], float)
    pos = np.asarray(motion.get("positions", [[0.0, 0.0, 0.0]] * len(times)), float)  # the scene's defaults
    rot = np.asarray(motion.get("rotations", [[1.0, 0.0, 0.0, 0.0]] * len(times)), float)
    rot = rot / np.linalg.norm(rot, axis=1, keepdims=True)
    if len(times) == 1 or t <= times[0]:
        return pos[0].tolist(), rot[0].tolist()
    if t >= times[-1]:
        return pos[-1].tolist(), rot[-1].tolist()
    i = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
    s = (t - times[i]) / (times[i + 1] - times[i])
    q0, q1 = rot[i], rot[i + 1]
    d = float(q0 @ q1)
    if d < 0:
        q1, d = -q1, -d
    if d > 1 - 1e-12:
        q = (1 - s) * q0 + s * q1
    else:
        w = math.acos(d)
        q = (math.sin((1 - s) * w) * q0 + math.sin(s * w) * q1) / math.sin(w)
    return ((1 - s) * pos[i] + s * pos[i + 1]).tolist(), (q / np.linalg.norm(q)).tolist()


def _rotate(q, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return v @ R.T


def scene_solids(sc, frames: Sequence[int]) -> list[dict]:
    """The scene's solid colliders (everything but planes at rest) for the render: each one's mesh in its own frame
    [m] and its pose at each of @a frames (position [m], quaternion [w, x, y, z]), so that a moving spoon is drawn
    where the solver had it."""
    out = []
    motion0 = {"times": [0.0], "positions": [[0, 0, 0]], "rotations": [[1, 0, 0, 0]]}
    for i, c in enumerate(sc.data.get("colliders", []) if sc else []):
        if c.get("shape") == "plane":
            continue  # a plane is the plates' (a moving plane is not drawn: it has no extent to show)
        v, t = solid_mesh(c)
        poses = [list(pose_at(c.get("motion") or motion0, sc.time_of(f))) for f in frames]
        out.append({"name": f"Saucepan collider {i + 1} ({c['shape']})", "vertices": v.tolist(),
                    "triangles": t.tolist(), "poses": poses, "smooth": c["shape"] in ("sphere", "cylinder")})
    return out


def solid_bounds(solids: Sequence[dict]) -> tuple[np.ndarray, np.ndarray] | None:
    """The box [m] the solids fill over all their poses."""
    pts = [_rotate(q, np.asarray(s["vertices"], float)) + np.asarray(p, float)
           for s in solids for p, q in s["poses"]]
    if not pts:
        return None
    allp = np.vstack(pts)
    return allp.min(0), allp.max(0)


def _encloses(solid: dict, lo, hi) -> bool:
    """Whether a solid walls the sauce in from the side (a cup): its box, over its poses, holds the sauce's box
    across and rises at least to the sauce's top."""
    b = solid_bounds([solid])
    return b is not None and bool(np.all(b[0][:2] <= lo[:2]) and np.all(b[1][:2] >= hi[:2]) and b[1][2] >= hi[2])


def clip_plane_to_box(point, normal, lo, hi) -> list[list[float]]:
    """The polygon [m] where the plane through ``point`` with ``normal`` cuts the box [lo, hi], in order round its
    normal (empty if it misses the box)."""
    p0, n = np.asarray(point, float), np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[(lo, hi)[(i >> k) & 1][k] for k in range(3)] for i in range(8)])
    s = (corners - p0) @ n
    pts = []
    for i in range(8):
        for k in range(3):
            j = i | (1 << k)
            if j == i:
                continue
            if (s[i] <= 0 < s[j]) or (s[j] <= 0 < s[i]) or (s[i] == 0 and s[j] == 0):
                t = s[i] / (s[i] - s[j]) if s[i] != s[j] else 0.0
                pts.append(corners[i] + t * (corners[j] - corners[i]))
    if len(pts) < 3:
        return []
    pts = np.unique(np.round(np.array(pts), 12), axis=0)
    c = pts.mean(0)
    u = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    if len(pts) < 3:  # the plane only touches the box at an edge or a corner
        return []
    ang = np.arctan2((pts - c) @ w, (pts - c) @ u)
    return pts[np.argsort(ang)].tolist()


def _view_direction(planes: Sequence[dict], elevation_deg: float = ELEVATION_DEG) -> np.ndarray:
    """From the sauce towards the camera: 25 degrees up (or @a elevation_deg), 25 degrees round from the front
    (-y); of the four such views, the one that sees the plates' tops best (the first one, front right, without
    plates)."""
    el, az = math.radians(elevation_deg), math.radians(AZIMUTH_DEG)
    views = [np.array([sx * math.sin(az) * math.cos(el), sy * math.cos(az) * math.cos(el), math.sin(el)])
             for sy in (-1, 1) for sx in (1, -1)]
    if not planes:
        return views[0]
    normals = [np.asarray(p["normal"], float) / np.linalg.norm(p["normal"]) for p in planes]
    return max(views, key=lambda d: min(float(n @ d) for n in normals))


def frame_camera(lo, hi, direction, aspect: float, lens: float = LENS_MM, sensor: float = SENSOR_MM,
                 fill: float = FILL) -> dict:
    """A camera looking along -``direction`` at the box [lo, hi] [m] from as close as keeps all of its corners
    within ``fill`` of the frame (width / height = ``aspect``)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    target = (lo + hi) / 2
    fwd = -d
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    tx = sensor / 2 / lens * fill           # tan of half the horizontal field, times the fill
    ty = tx / aspect
    corners = np.array([[(lo, hi)[(i >> k) & 1][k] for k in range(3)] for i in range(8)]) - target
    size = float(np.linalg.norm(hi - lo)) or 1e-3
    # a corner at offset c seen from distance D: depth D + c.fwd, |c.right| <= tx * depth, |c.up| <= ty * depth
    need = np.maximum(np.abs(corners @ right) / tx, np.abs(corners @ up) / ty) - corners @ fwd
    dist = max(float(need.max()), 0.5 * size)
    loc = target + dist * d
    return {"location": loc.tolist(), "target": target.tolist(), "lens": lens, "sensor": sensor,
            "clip": [dist / 100, dist * 100], "distance": dist}


def plan(bake_dir: Path, m: dict, frames: Sequence[int], resolution: tuple[int, int], transparent: bool) -> dict:
    """Everything of the job but the paths: the camera, the light, the backdrop [m]."""
    dom = (m.get("settings") or {}).get("domain") or {}
    dlo, dhi = dom.get("min"), dom.get("max")
    box = sauce_bounds(bake_dir, frames)
    if box is None:  # nothing to see in any frame: frame the domain
        if not (dlo and dhi):
            raise InputError(f"{bake_dir}: the frames {_ranges(frames)} hold no surface, and bake.json names no "
                             "domain to frame instead")
        box = (np.asarray(dlo, float), np.asarray(dhi, float))
    lo, hi = box
    sc = _baked_scene(m)
    planes = _scene_planes(sc)
    plates = [poly for p in planes if dlo and dhi for poly in [clip_plane_to_box(p["point"], p["normal"], dlo, dhi)]
              if poly]
    solids = scene_solids(sc, frames)
    enclosed = any(_encloses(s, lo, hi) for s in solids)  # in a cup: look down into it, over its rim
    d = _view_direction(planes, ENCLOSED_ELEVATION_DEG if enclosed else ELEVATION_DEG)
    sb = solid_bounds(solids)
    if sb is not None and dlo and dhi:  # frame the sauce and what it lies on or in (the colliders, in the domain)
        slo, shi = np.maximum(sb[0], dlo), np.minimum(sb[1], dhi)
        if np.all(slo < shi):
            lo, hi = np.minimum(lo, slo), np.maximum(hi, shi)
    cam = frame_camera(lo, hi, d, resolution[0] / resolution[1])
    size = float(np.linalg.norm(hi - lo))
    # the sun: above the camera's left shoulder, 55 degrees up
    az = math.atan2(d[1], d[0]) - math.radians(50)
    el = math.radians(55)
    sun = [math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)]
    ground_z = float(dlo[2]) if dlo else float(lo[2])
    centre = ((lo + hi) / 2)[:2].tolist()
    return {"camera": cam, "sun": {"direction": sun, "strength": SUN_STRENGTH, "angle": math.radians(8)},
            "world": {"grey": WORLD_GREY, "strength": WORLD_STRENGTH},
            "ground": {"z": min(ground_z, float(lo[2])), "size": 200 * max(size, 1e-3), "center": centre,
                       "grey": GROUND_GREY},
            "plates": {"polygons": plates, "grey": PLATE_GREY},
            "colliders": {"solids": solids, "grey": COLLIDER_GREY}, "resolution": list(resolution),
            "transparent": bool(transparent), "view_transform": "Standard"}


# ------------------------------------------------------------------------------------------------------- Blender

def _outputs(out: Path | None, bake_dir: Path, frames: Sequence[int], sheet: bool) -> tuple[list[Path], Path | None]:
    """The frames' PNGs and the contact sheet's (None for a single .png)."""
    if out is None:
        out = bake_dir / "render"
        try:
            out.mkdir(exist_ok=True)
        except OSError as e:
            raise InputError(f"--out {out}: cannot create the folder ({e.strerror or e}); give --out") from None
    out = Path(out)
    if out.suffix.lower() == ".png" and not out.is_dir():
        if len(frames) != 1:
            raise InputError(f"--out {out}: a .png holds one frame, but there are {len(frames)} to render "
                             f"({_ranges(frames)}); give a folder, or one frame with --frames")
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise InputError(f"--out {out}: the folder {parent} does not exist; create it first")
        return [out], None
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder; give a folder, or a .png for one frame")
    if not out.is_dir():
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise InputError(f"--out {out}: neither a .png nor a folder, and its parent {parent} does not exist; "
                             "create it first")
        try:
            out.mkdir()
        except OSError as e:
            raise InputError(f"--out {out}: cannot create the folder ({e.strerror or e})") from None
    if not os.access(out, os.W_OK):
        raise InputError(f"--out {out}: the folder is not writable")
    return [out / f"frame_{f:04d}.png" for f in frames], (out / "contact_sheet.png" if sheet else None)


def blender_command(exe: str, job_file: Path) -> list[str]:
    """Blender runs the add-on's script on the job; a Python (``python...``) is taken to have Blender as the bpy
    module, and runs it as a plain script."""
    from .blender import addon_source

    script = str(addon_source() / SCRIPT)
    if Path(exe).name.startswith("python"):
        return [exe, script, "--", str(job_file)]
    return [exe, "-b", "--factory-startup", "--python-exit-code", "1", "--python", script, "--", str(job_file)]


def blender_env(tmp: Path) -> dict:
    """Blender's environment: its user scripts (with the add-on) and config in ``tmp``, nothing of the user's."""
    from .blender import ADDON_MODULE, copy_addon

    copy_addon(tmp / "scripts" / "addons" / ADDON_MODULE)
    e = dict(os.environ)
    e.update(BLENDER_USER_SCRIPTS=str(tmp / "scripts"), BLENDER_USER_CONFIG=str(tmp / "config"),
             BLENDER_USER_DATAFILES=str(tmp / "datafiles"), BLENDER_USER_EXTENSIONS=str(tmp / "extensions"))
    return e


def _run(cmd: list[str], env: dict, log_path: Path, exe: str, on_frame: Callable[[dict], None]) -> tuple[dict, int]:
    from collections import deque

    info: dict = {}
    error = ""
    lines: deque[str] = deque(maxlen=20)
    try:
        log = open(log_path, "w", encoding="utf-8")
    except OSError as e:
        raise InputError(f"--out {log_path.parent}: cannot write Blender's log there ({e.strerror or e})") from None
    with log:
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                    errors="replace")
        except OSError as e:
            raise InputError(f"--blender {exe}: cannot run it ({e.strerror or e})") from None
        with proc:  # closes the pipe however this ends
            try:
                for line in proc.stdout:
                    log.write(line)
                    lines.append(line.rstrip("\n"))
                    if line.startswith("SAUCEPAN_INFO "):
                        info = json.loads(line.split(" ", 1)[1])
                    elif line.startswith("SAUCEPAN_FRAME "):
                        on_frame(json.loads(line.split(" ", 1)[1]))
                    elif line.startswith("SAUCEPAN_ERROR "):
                        error = line.split(" ", 1)[1].strip()
                rc = proc.wait()
            except BaseException:  # Ctrl-C: Blender stops too
                proc.kill()
                raise
    if rc != 0 or error:
        if not error:
            tail = [ln for ln in lines if ln.strip()][-3:]
            error = " / ".join(tail) or f"exit status {rc}, no output"
        raise InputError(f"--blender {exe}: the render failed: {error} (Blender's output: {log_path})")
    return info, rc


def render_bake(bake_dir: str | Path, frames: Sequence[int] | None = None, out: str | Path | None = None,
                blender: str | None = None, samples: int = DEFAULT_SAMPLES,
                resolution: tuple[int, int] = DEFAULT_RESOLUTION, transparent: bool = False,
                threads: int | None = None, sheet: bool = True, log: Callable[[str], None] | None = None,
                count: int = DEFAULT_COUNT, reuse: bool = False) -> RenderResult:
    """Render ``frames`` of the bake in ``bake_dir`` (default: ``count`` evenly spread, the last included) to PNGs
    in the folder ``out`` (default ``bake_dir/render``; a .png path for one frame), and a contact sheet.

    A render into a folder records what it rendered in ``render.json`` there (:func:`render_key`). With ``reuse``,
    when that record matches and every image is there, nothing is rendered again: the result says ``reused``."""
    from .blender import find_blender

    t0 = time.perf_counter()
    bake_dir = Path(bake_dir)
    check_samples(samples)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise InputError(f"--threads: must be a whole number >= 1, got {threads}")
    w, h = parse_resolution(f"{resolution[0]}x{resolution[1]}")
    m, available = _bake(bake_dir)
    if frames is None:
        frames = default_frames(_with_sauce(m, available), count)
    else:
        frames = list(frames)
        missing = [f for f in frames if f not in set(available)]
        if missing:
            raise InputError(f"--frames: frame{'s' if len(missing) > 1 else ''} {_ranges(missing)} "
                             f"{'are' if len(missing) > 1 else 'is'} not in the bake {bake_dir}, which holds "
                             f"surface frames {_ranges(available)}")
    exe = find_blender(blender)
    images, sheet_path = _outputs(Path(out) if out is not None else None, bake_dir, frames, sheet)
    job = plan(bake_dir, m, frames, (w, h), transparent)
    from .blender import ADDON_MODULE

    job.update(addon=ADDON_MODULE, bake=str(bake_dir.resolve()), frames=list(frames),
               outputs=[str(p.resolve()) for p in images], samples=samples, threads=threads or 0)
    log_path = (sheet_path.parent if sheet_path else images[0].parent) / "blender.log"
    record = sheet_path.parent / RENDER_RECORD if sheet_path is not None else None
    key = render_key(job, exe, [frame_path(bake_dir, "surface", f) for f in frames])
    if reuse and record is not None and all(p.is_file() for p in [*images, sheet_path]):
        try:
            old = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        if isinstance(old, dict) and old.get("key") == key:
            return RenderResult(frames=list(frames), images=images, sheet=sheet_path,
                                seconds=time.perf_counter() - t0, frame_seconds=list(old.get("frame_seconds", [])),
                                blender=exe, version=str(old.get("version", "?")),
                                denoiser=str(old.get("denoiser", "?")), log=log_path, reused=True)
    if record is not None:  # a render that stops half way must not leave the old record behind
        record.unlink(missing_ok=True)
    done: list[dict] = []

    def on_frame(rec):
        done.append(rec)
        if log:
            log(f"rendered frame {rec['frame']} ({len(done)}/{len(frames)}) in {rec['seconds']:.1f} s: {rec['path']}")

    with tempfile.TemporaryDirectory(prefix="saucepan-render-") as tmp:
        tmp = Path(tmp)
        job_file = tmp / "job.json"
        job_file.write_text(json.dumps(job, indent=1), encoding="utf-8")
        info, _ = _run(blender_command(exe, job_file), blender_env(tmp), log_path, exe, on_frame)
    result = RenderResult(frames=list(frames), images=images, sheet=None, seconds=0.0,
                          frame_seconds=[r["seconds"] for r in done], blender=exe, version=info.get("blender", "?"),
                          denoiser=info.get("denoiser", "?"), log=log_path)
    if sheet_path is not None:
        result.sheet = render_sheet(images, frames, sheet_path, m)
    if record is not None:  # written whole or not at all: a render stopped here leaves no half record
        _write_atomic(record, (json.dumps({"key": key, "version": result.version, "denoiser": result.denoiser,
                                           "frame_seconds": result.frame_seconds}, indent=1) + "\n").encode())
    result.seconds = time.perf_counter() - t0
    return result


#: The record of a render into a folder, beside its images (render_bake).
RENDER_RECORD = "render.json"


def render_key(job: dict, exe: str, surfaces: Sequence[Path]) -> str:
    """What a render's images follow from, as a SHA-256: the job Blender is given (frames, camera, materials, image
    size, samples, outputs), the Blender program (its path, size and modification time), this package's version,
    and each surface file's size and modification time (a re-bake rewrites them)."""
    from . import __version__

    def stat(p: Path) -> list:
        try:
            st = Path(p).stat()
            return [str(p), st.st_size, st.st_mtime_ns]
        except OSError:
            return [str(p), None, None]

    blob = json.dumps({"job": job, "blender": stat(Path(exe).resolve()), "saucepan": __version__,
                       "surfaces": [stat(p) for p in surfaces]}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def render_sheet(images: Sequence[Path], frames: Sequence[int], out: Path, m: dict, columns: int = 3) -> Path:
    """The rendered frames in a grid, each titled with its frame number and time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    st = m.get("settings") or {}
    fps, fs = float(st.get("fps", 50.0)), int(st.get("frame_start", 1))
    pics = [mpimg.imread(str(p)) for p in images]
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
    try:
        fig.savefig(out, dpi=dpi)
    except OSError as e:
        raise InputError(f"--out {out}: cannot write the contact sheet ({e.strerror or e})") from None
    finally:
        plt.close(fig)
    return out
