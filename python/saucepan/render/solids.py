"""The scene's colliders as the render draws them: its plane colliders at rest as plates clipped to the domain, and
its solid ones (boxes, spheres, cylinders, meshes: a cup, a spoon, a steak) as triangle meshes posed at every
rendered frame where the solver had them. They come from the scene file bake.json names, if it is still there and
unchanged."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..geometry import pose_at, rotate


def baked_scene(m: dict):
    """The scene the bake was made from, if its file is there and still the one baked (else None)."""
    from ..scene import load_scene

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


def scene_planes(sc) -> list[dict]:
    """The scene's plane colliders at rest: drawn as plates clipped to the domain."""
    return [c for c in (sc.data.get("colliders", []) if sc else []) if c.get("shape") == "plane" and "motion" not in c]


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
    pts = [rotate(q, np.asarray(s["vertices"], float)) + np.asarray(p, float)
           for s in solids for p, q in s["poses"]]
    if not pts:
        return None
    allp = np.vstack(pts)
    return allp.min(0), allp.max(0)


def encloses(solid: dict, lo, hi) -> bool:
    """Whether a solid walls the sauce in from the side (a cup): its box, over its poses, holds the sauce's box
    across and rises at least to the sauce's top."""
    b = solid_bounds([solid])
    return b is not None and bool(np.all(b[0][:2] <= lo[:2]) and np.all(b[1][:2] >= hi[:2]) and b[1][2] >= hi[2])
