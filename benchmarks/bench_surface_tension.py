"""What surface tension costs: particle-substeps per second of the same state with and without it.

    .venv/bin/python benchmarks/bench_surface_tension.py [--gamma 0.07] [--cells 0.0005] [--steps 40] [--threads N]
    .venv/bin/python benchmarks/bench_surface_tension.py --scene presets/scenes/nozzle_honey50_mayo50.preview.json \
        [--gamma 0.05] [--seconds 1.0] [--state FILE] [--steps 200] [--threads N] [--only with|without]
        [--force csf|balanced]

Without --scene: a cube of thin Newtonian sauce (eta 0.2 Pa s, rho 1100 kg/m^3, 8 mm, the scene of docs/solver.md
"Surface tension") without gravity, stepped with the projection for --steps substeps of the same dt (the capillary
bound's at --gamma, so that both runs do the same work but the force), once with surface_tension --gamma [N/m] and
once with 0.

With --scene: that scene file with surface_tension --gamma (default 0.05 N/m) on every material (each preset of the
library and each inline material), advanced --seconds (default 1.0 s: the default scene's sauce is on the plate),
then from that one state (saved to --state FILE and read from it on later runs, so that timed whole-process runs
do not advance again) --steps substeps at one dt (stable_dt() of the state with the force), once with the force and once
with every gamma 0. The saved state holds no gamma, so both runs start from the same bits.

Both runs go in one process, a substep of each in turn (the order swapped every other substep) so that a busy
machine's drift meets both alike. It prints each run's particle-substeps per second and the ratio of their times
per substep (of the totals, of the medians, and the median and quartiles of the substep-by-substep ratios); run it
as two whole processes with --only with and --only without, run in turn, to compare them. The force's share is the
ratio's distance from 1. --force sets solver.surface_tension_force of the run with the force (default csf).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from saucepan.materials import Material  # noqa: E402
from saucepan.presets import Library, load_library  # noqa: E402
from saucepan.sim import Simulation  # noqa: E402


def drop(gamma: float, cell: float, threads: int | None, force: str = "csf") -> Simulation:
    m = Material(label="W", name="thin sauce", h=1.0, eta=0.2, sigma_y=0.0, density=1100.0, surface_tension=gamma)
    L = 0.024  # [m]
    scene = {"domain": {"min": [0, 0, 0], "max": [L, L, L], "cell_size": cell, "gravity": [0, 0, 0],
                        "walls": {"default": "slip"}},
             "materials": ["W"],
             "fills": [{"shape": "box", "min": [L / 3] * 3, "max": [2 * L / 3] * 3, "mixture": {"W": 1}}],
             "solver": {"surface_tension": "on", "surface_tension_force": force}}
    if threads:
        scene["solver"]["threads"] = threads
    return Simulation(scene, Library({"W": m}, {}))


def scene_with_gamma(data: dict, library: Library, gamma: float, threads: int | None,
                     wetting: str | None = None, force: str = "csf") -> Simulation:
    """The scene @a data with surface_tension @a gamma [N/m] on every material: the library's and inline ones;
    with @a wetting, that wetting on every domain wall and collider; @a force: solver.surface_tension_force."""
    d = copy.deepcopy(data)
    if wetting:
        walls = d["domain"].setdefault("walls", {})
        for w in ("default", "x-", "x+", "y-", "y+", "z-", "z+"):
            if w in walls or w == "default":
                spec = walls.get(w, "separate")
                walls[w] = dict(spec if isinstance(spec, dict) else {"boundary": spec}, wetting=wetting)
        for c in d.get("colliders", []):
            c["wetting"] = wetting
    d["materials"] = [dict(m, surface_tension=gamma) if isinstance(m, dict) else m for m in d.get("materials", [])]
    if not d["materials"]:
        del d["materials"]
    lib = Library({k: dataclasses.replace(m, surface_tension=gamma) for k, m in library.materials.items()},
                  library.aliases)
    d.setdefault("solver", {})["surface_tension"] = "on"  # the materials' gamma acts (solver.surface_tension)
    d["solver"]["surface_tension_force"] = force
    if threads:
        d["solver"]["threads"] = threads
    return Simulation(d, lib)


def scene_state(a) -> tuple[dict, Library, bytes]:
    """The scene's data, the library and the state after --seconds with the force (from --state when it holds the
    same scene, gamma and seconds)."""
    from saucepan.scene import load_scene

    scene = load_scene(a.scene)
    library = load_library()
    key = json.dumps({"scene": scene.digest(), "gamma": a.gamma, "seconds": a.seconds}, sort_keys=True).encode()
    if a.state and Path(a.state).is_file():
        blob = Path(a.state).read_bytes()
        head, _, state = blob.partition(b"\n")
        if head == key:
            return scene.data, library, state
    t0 = time.perf_counter()
    sim = scene_with_gamma(scene.data, library, a.gamma, a.threads)
    sim.advance(a.seconds)
    state = sim.core.save_state()
    print(f"advanced {a.scene} with surface tension {a.gamma:g} N/m to {a.seconds:g} s "
          f"({sim.num_particles:,} particles) in {time.perf_counter() - t0:.1f} s", flush=True)
    if a.state:
        Path(a.state).write_bytes(key + b"\n" + state)
        print(f"state saved to {a.state} ({hashlib.sha256(state).hexdigest()[:8]})", flush=True)
    return scene.data, library, state


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gamma", type=float, help="surface tension [N/m] (0.07 for the drop, 0.05 with --scene)")
    ap.add_argument("--cells", type=float, default=0.0005, help="the drop's cell size [m]")
    ap.add_argument("--steps", type=int, help="timed substeps (40 for the drop, 200 with --scene)")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--scene", help="a scene file: time it instead of the drop")
    ap.add_argument("--seconds", type=float, default=1.0, help="with --scene: advance this far first [s]")
    ap.add_argument("--state", help="with --scene: the advanced state's file (written once, then read)")
    ap.add_argument("--wetting", choices=["air", "neutral", "wet"],
                    help="with --scene: this wetting on every wall and collider in the timed runs (the state is the "
                         "scene's own)")
    ap.add_argument("--only", choices=["with", "without"], help="run one of the two (to time whole processes in turn)")
    ap.add_argument("--force", choices=["csf", "balanced"], default="csf", help="solver.surface_tension_force")
    a = ap.parse_args()
    if a.gamma is None:
        a.gamma = 0.05 if a.scene else 0.07
    if a.steps is None:
        a.steps = 200 if a.scene else 40
    if a.scene:
        data, library, state = scene_state(a)

        def make(gamma: float) -> Simulation:
            sim = scene_with_gamma(data, library, gamma, a.threads, a.wetting, a.force)
            sim.core.load_state(state)
            return sim
    else:
        def make(gamma: float) -> Simulation:
            return drop(gamma, a.cells, a.threads, a.force)
    dt = make(a.gamma).core.stable_dt()  # the capillary bound's, or the state's: one dt for both runs
    runs = [(label, gamma) for label, gamma in (("with", a.gamma), ("without", 0.0)) if a.only in (None, label)]
    sims = [make(gamma) for _, gamma in runs]
    for (label, gamma), sim in zip(runs, sims):  # the two runs differ by the force, or the figures mean nothing
        assert sim.core.has_surface_tension == (gamma > 0), (label, gamma)
    for sim in sims:
        for _ in range(3):  # warm-up: the grid's storage, the thread team
            sim.core.substep(dt)
    # both runs in one process: a substep of each in turn (the order swapped every other time), so that the
    # machine's drift meets both alike; each substep timed alone
    seconds: list[list[float]] = [[] for _ in sims]
    for step in range(a.steps):
        for k in range(len(sims)) if step % 2 == 0 else reversed(range(len(sims))):
            t0 = time.perf_counter()
            sims[k].core.substep(dt)
            seconds[k].append(time.perf_counter() - t0)
    for (label, gamma), sim, ts in zip(runs, sims, seconds):
        n, s = sim.num_particles, sum(ts)
        print(f"{label:7s} surface tension ({gamma:g} N/m): {n:,} particles, {a.steps} substeps of {dt:.3g} s in "
              f"{s:.2f} s: {n * a.steps / s / 1e6:.3f} M particle-substeps/s, median substep "
              f"{statistics.median(ts) * 1e3:.3f} ms", flush=True)
    if len(sims) == 2:
        pairs = sorted(w / o for w, o in zip(*seconds))
        print(f"ratio with / without, time per substep: {sum(seconds[0]) / sum(seconds[1]):.3f} (totals), "
              f"{statistics.median(seconds[0]) / statistics.median(seconds[1]):.3f} (medians); substep by substep "
              f"median {statistics.median(pairs):.3f}, quartiles {pairs[len(pairs) // 4]:.3f} to "
              f"{pairs[3 * len(pairs) // 4]:.3f}")

if __name__ == "__main__":
    main()
