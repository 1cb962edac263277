"""The shot, framed here with numpy in metres: a perspective camera (50 mm lens on a 36 mm sensor) looking 25
degrees down at the sauce from a 3/4 view (25 degrees round from the front), or 60 degrees down, over the rim, when
a collider walls the sauce in (a cup). It frames the union of the rendered frames' surfaces (their inside voxels,
read with ``_core.read_level_set``) and the colliders' part of the domain, so that every frame is seen from the same
place. A sun from above the camera's left, a soft grey world and a neutral ground at the domain's floor light it.
docs/render.md has the numbers."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import _core
from ..cache.folder import frame_path
from ..errors import InputError
from .frames import ranges
from .solids import baked_scene, clip_plane_to_box, encloses, scene_planes, scene_solids, solid_bounds

LENS_MM, SENSOR_MM = 50.0, 36.0
ELEVATION_DEG = 25.0            # the camera looks this far down [degrees]
AZIMUTH_DEG = 25.0              # ... from this far round the front (-y) towards +x or -x [degrees]
ENCLOSED_ELEVATION_DEG = 60.0  # ... or this far, when a collider walls the sauce in (a cup) [degrees]
GROUND_GREY, PLATE_GREY, COLLIDER_GREY = 0.3, 0.7, 0.8  # their albedos [-]
SUN_STRENGTH = 2.5              # [W/m^2]
WORLD_GREY, WORLD_STRENGTH = 0.5, 0.6
FILL = 0.85                     # the sauce's box fills this fraction of the frame's width or height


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


def view_direction(planes: Sequence[dict], elevation_deg: float = ELEVATION_DEG) -> np.ndarray:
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
            raise InputError(f"{bake_dir}: the frames {ranges(frames)} hold no surface, and bake.json names no "
                             "domain to frame instead")
        box = (np.asarray(dlo, float), np.asarray(dhi, float))
    lo, hi = box
    sc = baked_scene(m)
    planes = scene_planes(sc)
    plates = [poly for p in planes if dlo and dhi for poly in [clip_plane_to_box(p["point"], p["normal"], dlo, dhi)]
              if poly]
    solids = scene_solids(sc, frames)
    enclosed = any(encloses(s, lo, hi) for s in solids)  # in a cup: look down into it, over its rim
    d = view_direction(planes, ENCLOSED_ELEVATION_DEG if enclosed else ELEVATION_DEG)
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
