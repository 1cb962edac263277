"""Helpers shared by the tests (one copy, imported as ``tests.helpers``): paths, the installed command line, and
small builders for solver tests."""

import json
import os
import subprocess
import sys
from pathlib import Path

from saucepan.materials import Material
from saucepan.presets import Library
from saucepan.sim import Simulation

ROOT = Path(__file__).resolve().parent.parent  # the repository
VENV_BIN = Path(sys.executable).parent
SAUCEPAN = VENV_BIN / "saucepan"


def run_cli(*args, env=None, cwd=None):
    """Run the installed command line (.venv/bin/saucepan) as a user would."""
    e = dict(os.environ)
    if env:
        e.update(env)
    return subprocess.run([str(SAUCEPAN), *map(str, args)], capture_output=True, text=True, env=e, cwd=cwd,
                          timeout=120)


def write_scene(tmp_path, d, name="scene.json"):
    """Write scene @a d as JSON to @a tmp_path / @a name; returns the path."""
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


def material(label="M", h=1.0, eta=1.0, sigma_y=0.0, density=1000.0, kappa=1e6, mu=1e5):
    """A material with rheometer-space parameters: h [-], eta [Pa s^h], sigma_y [Pa], density [kg/m^3],
    kappa and mu [Pa]."""
    return Material(label=label, name=label, h=h, eta=eta, sigma_y=sigma_y, density=density, kappa=kappa, mu=mu)


def simulation(mats, domain, fills=(), **extra):
    """A simulation of materials @a mats (a private preset library) in @a domain, with @a fills."""
    lib = Library({m.label: m for m in mats}, {})
    scene = {"domain": domain, "materials": [m.label for m in mats], "fills": list(fills)}
    scene.update(extra)
    return Simulation(scene, lib)


def film_fill(p0, n, thickness, length_x, width):
    """A mesh fill (a closed box of 12 triangles) of a film @a thickness [m] thick on the plane through @a p0 [m]
    with unit normal @a n (no x part), @a length_x [m] along x (1.2 times each way, so that a periodic x is full) and
    @a width [m] each way across it: the films on tilted planes of tests/mpm."""
    import numpy as np

    n = np.asarray(n, float)
    t = np.cross(n, [1.0, 0.0, 0.0])  # in the plane, across the flow
    c0 = np.asarray(p0, float) + n * thickness / 2
    verts = [list(c0 + ((i & 1) * 2 - 1) * 1.2 * length_x * np.array([1.0, 0, 0]) + ((i >> 1 & 1) * 2 - 1) * width * t
                  + ((i >> 2 & 1) * 2 - 1) * thickness / 2 * n) for i in range(8)]
    tris = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2],
            [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return {"shape": "mesh", "vertices": verts, "triangles": tris, "jitter": 0.0}


def tiny_nozzle_scene(frame_end=40, checkpoint_every=2, mixture=None):
    """A nozzle scene small enough for wedge tests (tests/wedge/): 2 mm cells, a 4 mm nozzle 4 mm above a sticky 45
    degree plate, about 0.1 s of wall time a frame on one core; frames 1 to @a frame_end at 50 fps, a checkpoint
    every @a checkpoint_every frames; @a mixture the emitter's mass weights (default honey-mayo 50:50)."""
    return {"format": "saucepan.scene/1", "name": "tiny nozzle",
            "time": {"fps": 50.0, "frame_start": 1, "frame_end": frame_end},
            "domain": {"min": [0, 0, 0], "max": [0.024, 0.012, 0.02], "cell_size": 0.002,
                       "walls": {"default": "separate", "z-": "sticky"}},
            "solver": {"moduli_scale": 0.1},
            "emitters": [{"center": [0.006, 0.006, 0.014], "direction": [0, 0, -1], "radius": 0.002, "speed": 0.05,
                          "mixture": mixture or {"Ho": 50, "My": 50}}],
            "colliders": [{"shape": "plane", "point": [0.006, 0.006, 0.01], "normal": [0.707106781, 0, 0.707106781],
                           "boundary": "sticky"}],
            "output": {"checkpoint_every": checkpoint_every}}


def box_mesh(lo, size):
    """A closed cube of 12 triangles, corner @a lo [m] (on every axis), edge @a size [m]."""
    v = [[lo + size * (i & 1), lo + size * ((i >> 1) & 1), lo + size * ((i >> 2) & 1)] for i in range(8)]
    t = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2],
         [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return v, t


R, DX, CENTRE = 0.005, 0.002, [0.01, 0.01, 0.008]  # bake_scene's sphere radius [m], cell size [m], centre [m]


def bake_scene(frames=12, checkpoint_every=3, **extra):
    """The bake tests' scene: a sphere of honey-mayo dropped on a sticky floor while honey pours onto it."""
    d = {
        "format": "saucepan.scene/1", "name": "drop and pour", "units": "SI",
        "time": {"fps": 50, "frame_start": 1, "frame_end": frames},
        "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": DX, "walls": {"z-": "sticky"}},
        "solver": {"moduli_scale": 0.1},
        "fills": [{"shape": "sphere", "center": CENTRE, "radius": R, "mixture": {"Ho": 1, "My": 1}}],
        "emitters": [{"center": [0.01, 0.01, 0.018], "radius": 0.002, "speed": 0.2, "mixture": {"Ho": 1}}],
        "output": {"checkpoint_every": checkpoint_every},
    }
    d.update(extra)
    return d


def refused_in_process(capsys, *argv):
    """Run saucepan in-process; it must refuse: status 2 and exactly one line on stderr. Returns that line."""
    from saucepan.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("saucepan: error: "), err
    return lines[0]
