"""The sauce next to a nozzle scene's sticky plate, with solver.integrator "explicit" and "projection": how full
the cells are, how far the particles' J strays from 1 and how fast each layer moves, at one time, in one run.

    .venv/bin/python benchmarks/near_plate.py [--scene PATH] [--time 1.2] [--threads N] [--integrators explicit,projection]

Steps the scene (by default the 100% honey preview, presets/scenes/nozzle_honey100_mayo0.preview.json) to --time
[s] with each integrator, as a bake does, and prints per integrator:
- the front [mm]: the farthest particle down the plate from under the nozzle (the axis of `saucepan measure front`,
  saucepan.measure.scene_axis);
- J_p [-]: its 1st and 99th percentiles and its extremes (1 for an incompressible sauce);
- per layer of cells by the distance of the cell's centre from the plate [cells], over the tongue from under the
  nozzle to 8 mm down the plate: the cells' fill, sum_p J_p V0_p over the cell's room outside the plate (4^3
  sample points a cell; 1 is a cell full of sauce at rest), and the mean speed down the plate of the layer's
  particles [mm/s].

A sticky plate fixes the grid nodes inside it; the no-slip surface then lies up to a cell inside the plate, so a
film a few cells thick can slide. A bottom layer emptier than the ones above it (fill < 1) is sauce kept off the
fixed nodes: a slip layer. docs/solver.md quotes its figures.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "presets" / "scenes" / "nozzle_honey100_mayo0.preview.json"
LAYERS = ((-1.0, 0.5), (0.5, 1.5), (1.5, 2.5), (2.5, 3.5))  # cell centre above the plate [cells]
TONGUE = (0.0, 0.008)  # down the plate from under the nozzle [m]


def measure(scene, integrator: str, T: float, threads: int | None) -> dict:
    from saucepan.measure import scene_axis
    from saucepan.sim import Simulation

    data = copy.deepcopy(scene.data)
    data.setdefault("solver", {})["integrator"] = integrator
    if threads:
        data["solver"]["threads"] = threads
    axis = scene_axis(data)  # downhill on the plate, from under the nozzle, as `saucepan measure front`
    plate = next(i for i, c in enumerate(data["colliders"]) if c.get("shape") == "plane")
    dx = float(data["domain"]["cell_size"])
    sim = Simulation(data)
    t0 = time.perf_counter()
    sim.advance(T)
    seconds = time.perf_counter() - t0
    x, v, J = sim.positions, sim.velocities, np.asarray(sim.J)
    lo = np.asarray(data["domain"]["min"], float)
    cell = np.floor((x - lo) / dx).astype(np.int64)
    keys, inv = np.unique(cell, axis=0, return_inverse=True)
    inv = inv.ravel()
    volume = np.bincount(inv, weights=J * (dx / 2) ** 3)  # sum J_p V0_p per cell [m^3]
    sub = (np.arange(4) + 0.5) / 4
    samples = np.stack(np.meshgrid(sub, sub, sub, indexing="ij"), -1).reshape(-1, 3)  # in a cell [cells]
    pts = (lo + (keys[:, None, :] + samples[None]) * dx).reshape(-1, 3)  # 64 a cell [m]
    outside = sim.core.collider_distances(pts)[:, plate] > 0
    room = outside.reshape(len(keys), -1).mean(axis=1) * dx ** 3  # [m^3]
    fill = volume / np.maximum(room, 1e-30)
    centre = lo + (keys + 0.5) * dx
    height = sim.core.collider_distances(centre)[:, plate] / dx  # [cells]
    along = (centre - axis.origin) @ axis.direction  # [m]
    speed = v @ axis.direction  # [m/s]
    layers = []
    for a, b in LAYERS:
        cells = (height >= a) & (height < b) & (along >= TONGUE[0]) & (along < TONGUE[1])
        parts = cells[inv]
        layers.append({"cells": int(cells.sum()), "fill": float(fill[cells].mean()) if cells.any() else 0.0,
                       "speed": float(speed[parts].mean()) if parts.any() else 0.0})
    return {"front": float(((x - axis.origin) @ axis.direction).max()), "J": np.percentile(J, [0, 1, 99, 100]), "layers": layers,
            "particles": len(x), "substeps": int(sim.core.substeps), "seconds": seconds}


def main(argv=None) -> int:
    from saucepan.scene import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, default=DEFAULT)
    ap.add_argument("--time", type=float, default=1.2, help="scene time to step to [s]")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--integrators", default="explicit,projection")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene)
    print(f"{args.scene.name} at t = {args.time} s (cell {scene.data['domain']['cell_size'] * 1e3:g} mm)")
    for integrator in args.integrators.split(","):
        r = measure(scene, integrator, args.time, args.threads)
        j = r["J"]
        print(f"{integrator}: front {r['front'] * 1e3:.2f} mm, {r['particles']} particles, {r['substeps']} substeps "
              f"in {r['seconds']:.1f} s; J min {j[0]:.3f}, 1% {j[1]:.3f}, 99% {j[2]:.3f}, max {j[3]:.3f}")
        for (a, b), layer in zip(LAYERS, r["layers"]):
            print(f"  cells {a:+.1f}..{b:+.1f} above the plate: {layer['cells']:4d} cells, fill {layer['fill']:.2f}, "
                  f"speed down the plate {layer['speed'] * 1e3:6.2f} mm/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
