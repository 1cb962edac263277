"""The sauce's volume over every shipped preview scene's whole bake: sum_p J_p V0 against the particles' rest volume.

    .venv/bin/python benchmarks/volume.py [--scenes GLOB] [--threads N] [--set FIELD=VALUE ...]

For each scene (default presets/scenes/*.preview.json) the simulation is stepped frame by frame over its whole frame
range, as `saucepan bake` steps it (no surfacing or writing), and after every frame it reads the volume ratio
sum_p J_p V0 / (N V0) = mean J [-] (emitters add particles at J = 1, so this is the volume the sauce holds over the
volume it was given) and the particles' 1st and 99th percentiles of J. It prints per scene the extremes over the
frames of the mean, the percentiles' extremes, and the seconds taken. Issue 29's acceptance: the mean within 1%
over every shipped preview scene's whole bake. ``--set`` overrides a solver field of every scene (e.g.
``--set integrator=explicit --set moduli_scale=0.1``). docs/solver.md quotes the table.
"""

from __future__ import annotations

import argparse
import glob
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def volume_over_bake(path: str, threads: int | None, extra: dict) -> tuple[float, float, float, float, float, int]:
    from saucepan.scene import load_scene

    scene = load_scene(path)
    scene.data.setdefault("solver", {}).update(extra)
    sim = scene.simulation()
    if threads:
        sim.core.threads = threads
    t0 = time.perf_counter()
    lo_mean, hi_mean, lo_p1, hi_p99 = np.inf, -np.inf, np.inf, -np.inf
    for frame in scene.frames:
        t = scene.time_of(frame)
        if t > sim.time:
            sim.advance(t - sim.time)
        if sim.num_particles == 0:
            continue
        J = np.asarray(sim.J)
        m = float(J.mean())
        lo_mean, hi_mean = min(lo_mean, m), max(hi_mean, m)
        p1, p99 = np.percentile(J, [1, 99])
        lo_p1, hi_p99 = min(lo_p1, float(p1)), max(hi_p99, float(p99))
    return lo_mean, hi_mean, lo_p1, hi_p99, time.perf_counter() - t0, sim.num_particles


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=str(ROOT / "presets" / "scenes" / "*.preview.json"))
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="a solver field of every scene")
    a = ap.parse_args(argv)
    from bench_integrators import solver_fields  # this folder is on the path of the script run

    extra = solver_fields(a.set)
    print("scene | mean J over the frames: min, max | J 1st percentile min, 99th max | particles | seconds" +
          (f" | solver {extra}" if extra else ""), flush=True)
    worst = 0.0
    for path in sorted(glob.glob(a.scenes)):
        lo, hi, p1, p99, sec, n = volume_over_bake(path, a.threads, extra)
        worst = max(worst, abs(lo - 1), abs(hi - 1))
        print(f"{Path(path).name} | {lo:.4f}, {hi:.4f} | {p1:.4f}, {p99:.4f} | {n} | {sec:.0f}", flush=True)
    print(f"worst mean J off 1: {worst:.2%} (target: within 1%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
