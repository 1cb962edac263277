"""Rigid motions as the scene format gives them and the solver applies them: a unit quaternion [w, x, y, z] and a
position [m], keyframed in time. Both the measurements (a turned plate's downhill axis) and the render (a moving
spoon's pose at each frame) read a collider's pose, so they share one rotation and one interpolation.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def rotate(q: Sequence[float], v: np.ndarray) -> np.ndarray:
    """Rotate @a v (a vector, or n by 3 of them) by the quaternion q = [w, x, y, z] (normalised here)."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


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
