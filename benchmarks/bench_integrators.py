"""Both integrators side by side on the shipped scenes, in one run: substeps, seconds per frame, pressure iterations,
the pressure solve's share and the volume drift, and their ratios.

    .venv/bin/python benchmarks/bench_integrators.py [--scene PATH[:A:B] ...] [--threads N] [--every 5]
                                                     [--explicit-set FIELD=VALUE ...] [--projection-set FIELD=VALUE ...]

By default three scenes: the default scene (presets/scenes/nozzle_honey50_mayo50.preview.json, frames 1-31), the
paper nozzle (nozzle_honey50_mayo50.paper.json, 1-11) and the cup (cup_mayo_honey.preview.json, 1-6); ``--scene
PATH:A:B`` names others (frames A to B). Each scene is loaded as ``saucepan bake`` does and stepped twice from the
start, as a bake steps (one ``advance`` of 1/fps per frame), without surfacing or writing, which are the same for
both:
- ``projection``: the scene as shipped (the default integrator: the projection, every mu by the shear modulus
  rule, the paper's moduli), plus ``--projection-set`` fields;
- ``explicit``: the scene with solver.integrator "explicit" and, by default, moduli_scale 0.1, the setting the
  scenes had while explicit was the default (with moduli_scale 1 its substep is 3.2 times shorter and it locks on
  sticky floors: docs/solver.md), plus ``--explicit-set`` fields.

Per frame it records the substeps, the stepping's wall seconds, the particles, the pressure solve's CG iterations
and seconds (_core.Simulation.pressure_iterations_total, pressure_seconds) and the volume ratio
sum J_p V0_p / sum V0_p [-] (1 at the start: every particle is emitted or seeded at J = 1). It prints every
--every-th frame and the last, the means over the range, each run's largest volume deviation, and the ratios
explicit / projection. docs/solver.md quotes its figures.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "presets" / "scenes"
DEFAULT_SCENES = [f"{SCENES / 'nozzle_honey50_mayo50.preview.json'}:1:31",
                  f"{SCENES / 'nozzle_honey50_mayo50.paper.json'}:1:11",
                  f"{SCENES / 'cup_mayo_honey.preview.json'}:1:6"]
EXPLICIT_DEFAULTS = {"moduli_scale": 0.1}  # the explicit scenes' setting before the projection became the default


def run(scene, integrator: str, last: int, threads: int | None, extra: dict) -> dict[int, dict]:
    """Step the scene with @a integrator (and the solver fields @a extra) to frame @a last; per frame its
    figures."""
    from saucepan.sim import Simulation

    data = copy.deepcopy(scene.data)
    data.setdefault("solver", {})["integrator"] = integrator
    data["solver"].update(extra)
    if threads:
        data["solver"]["threads"] = threads
    sim = Simulation(data)
    out = {}
    for f in range(scene.frame_start + 1, last + 1):  # the first frame is the initial state
        s0, i0, p0 = sim.core.substeps, sim.core.pressure_iterations_total, sim.core.pressure_seconds
        t0 = time.perf_counter()
        sim.advance(1.0 / scene.fps)
        wall = time.perf_counter() - t0
        n = int(sim.core.num_particles)
        ratio = float(np.mean(sim.J)) if n else 1.0  # every particle has V0 = (dx/2)^3: the mean of J
        out[f] = {"substeps": sim.core.substeps - s0, "seconds": wall, "particles": n, "volume": ratio,
                  "iterations": sim.core.pressure_iterations_total - i0,
                  "pressure_s": sim.core.pressure_seconds - p0}
    return out


def report(path: str, first: int, last: int, runs: dict, every: int) -> None:
    ex, pr = runs["explicit"], runs["projection"]
    frames = [f for f in sorted(ex) if f >= first]
    shown = [f for f in frames if f % every == 0 or f == frames[-1]]
    print(f"\n{Path(path).name}, frames {first}-{last}")
    print(f"{'frame':>5} {'particles':>9} | {'explicit':^25} | {'projection':^41} | {'explicit / proj.':^17}")
    print(f"{'':>5} {'':>9} | {'substeps':>8} {'[s]':>7} {'volume':>8} | {'substeps':>8} {'[s]':>7} "
          f"{'CG it.':>6} {'solve':>6} {'volume':>8} | {'substeps':>8} {'seconds':>8}")
    for f in shown:
        e, p = ex[f], pr[f]
        print(f"{f:5d} {e['particles']:9d} | {e['substeps']:8d} {e['seconds']:7.3f} {e['volume']:8.5f} | "
              f"{p['substeps']:8d} {p['seconds']:7.3f} {p['iterations'] / max(p['substeps'], 1):6.1f} "
              f"{p['pressure_s'] / max(p['seconds'], 1e-12):6.0%} {p['volume']:8.5f} | "
              f"{e['substeps'] / max(p['substeps'], 1):8.2f} {e['seconds'] / max(p['seconds'], 1e-12):8.2f}")
    total = lambda r, key: sum(r[f][key] for f in frames)
    for integ, r in runs.items():
        dev = max(abs(r[f]["volume"] - 1) for f in r)
        sub = total(r, "substeps")
        cg = (f"; {total(r, 'iterations') / max(sub, 1):.1f} CG iterations a substep, the solve "
              f"{total(r, 'pressure_s') / max(total(r, 'seconds'), 1e-12):.0%} of the stepping"
              if integ == "projection" else "")
        print(f"{integ:>10}: {sub / len(frames):7.1f} substeps and {total(r, 'seconds') / len(frames):.3f} s per frame "
              f"(mean of frames {frames[0]}-{frames[-1]}){cg}; largest |sum J V0 / sum V0 - 1| {dev:.2e} "
              f"(frames 2-{last})")
    print(f"explicit / projection: substeps {total(ex, 'substeps') / total(pr, 'substeps'):.2f}, seconds "
          f"{total(ex, 'seconds') / total(pr, 'seconds'):.2f} (over the range)")
    sys.stdout.flush()


def solver_fields(pairs) -> dict:
    """Solver fields from FIELD=VALUE strings (a number where VALUE reads as one), as the benchmarks' --set flags
    give them."""
    out = {}
    for kv in pairs:
        k, v = kv.split("=", 1)
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v
    return out


def main(argv=None) -> int:
    from saucepan.scene import load_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", action="append", default=None, metavar="PATH[:A:B]",
                    help="a scene and the frames to report (stepped from the start; default 1:31); repeatable")
    ap.add_argument("--threads", type=int, default=None, help="threads of each run (default: all cores)")
    ap.add_argument("--every", type=int, default=5, help="print every N-th frame (default 5)")
    ap.add_argument("--explicit-set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a solver field of the explicit run (default moduli_scale=0.1)")
    ap.add_argument("--projection-set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a solver field of the projection run")
    a = ap.parse_args(argv)
    extra = {"explicit": {**EXPLICIT_DEFAULTS, **solver_fields(a.explicit_set)},
             "projection": solver_fields(a.projection_set)}
    print(f"threads {a.threads or 'default'}, {os.cpu_count()} CPUs; explicit with {extra['explicit']}, projection "
          f"as shipped" + (f" with {extra['projection']}" if extra["projection"] else ""))
    for spec in a.scene or DEFAULT_SCENES:
        path, _, frames = spec.partition(":")
        first, last = (int(x) for x in (frames or "1:31").split(":"))
        scene = load_scene(path)
        runs = {integ: run(scene, integ, last, a.threads, extra[integ]) for integ in ("explicit", "projection")}
        report(path, first, last, runs, a.every)
    return 0


if __name__ == "__main__":
    sys.exit(main())
