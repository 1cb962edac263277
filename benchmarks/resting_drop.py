"""A drop at rest under surface tension over a long run: does it stay where the sauce is?

    .venv/bin/python benchmarks/resting_drop.py [--radius 0.004] [--cells-per-radius 4] [--seconds 3]
                                                [--every 0.5] [--set FIELD=VALUE ...] [--threads N]

A Newtonian drop (eta = 0.5 Pa s, rho = 1000 kg/m^3, gamma = 0.07 N/m, as tests/mpm/test_surface_tension.py's)
of --radius [m] at rest without gravity in the middle of a 24 mm box of separating walls, the projection unless
--set says otherwise (e.g. --set surface_tension_force=balanced, --set integrator=explicit --set
moduli_scale=0.01). Every --every seconds it prints:
- the inside pressure against Laplace's 2 gamma / R (R from the particles' volume) and the particles' spread (the
  outermost particle per direction, the tests' measure);
- the surface a bake writes (``_core.write_surface`` at the scene defaults, polygonised by ``_core.write_mesh``):
  the spread of its vertices' distance from the centroid, the volume it encloses over the particles' and the
  level it was drawn at (the level that keeps the volume, at least 0.2);
- how the particles lie: the most in one cell (8 at rest), the median, 90th percentile and farthest distance
  from the centroid over R, and how many lie beyond 1.1 R and 1.5 R; every particle's J.
docs/solver.md, Surface tension, "Over longer runs", quotes it: the tests run the issue's 1 s, and past it the
continuum surface force gathers a small drop's particles slowly (a 4-cell drop's surface encloses 0.74 of its
volume at 3 s), the balanced one sheds a few of them. Before each free body's net force was taken off (docs/solver.md,
"Momentum") both drops ran into the box's walls within 1 s and failed there.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

RHO, ETA, GAMMA, L = 1000.0, 0.5, 0.07, 0.024  # [kg/m^3], [Pa s], [N/m], [m]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, default=0.004, help="[m]")
    ap.add_argument("--cells-per-radius", type=float, default=4.0)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--every", type=float, default=0.5, help="[s]")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="a solver field")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    from bench_integrators import solver_fields  # this folder is on the path of the script run
    from saucepan import _core
    from saucepan.materials import Material
    from saucepan.meshio import read_ply
    from saucepan.presets import Library
    from saucepan.sim import Simulation

    cells = max(1, round(L / (a.radius / a.cells_per_radius)))
    dx = L / cells  # a whole number of cells across the box
    solver = {"integrator": "projection", "surface_tension": "on", **solver_fields(a.set)}
    m = Material(label="W", name="W", h=1.0, eta=ETA, sigma_y=0.0, density=RHO, surface_tension=GAMMA)
    sim = Simulation({"domain": {"min": [0, 0, 0], "max": [L] * 3, "cell_size": dx, "gravity": [0, 0, 0],
                                 "walls": {"default": "separate"}},
                      "materials": ["W"],
                      "fills": [{"shape": "sphere", "center": [L / 2] * 3, "radius": a.radius, "mixture": {"W": 1}}],
                      "solver": solver}, Library({"W": m}, {}))
    if a.threads:
        sim.core.threads = a.threads
    n = sim.num_particles
    R = (3 * n * (dx / 2) ** 3 / (4 * math.pi)) ** (1 / 3)  # [m], V0 = (dx/2)^3 a particle
    print(f"R = {a.radius * 1e3:g} mm in {dx * 1e3:.4g} mm cells ({R / dx:.2f} cells a radius), {n:,} particles, "
          f"solver {solver}", flush=True)
    tmp = Path(tempfile.mkdtemp())
    steps = max(1, round(a.seconds / a.every))
    for k in range(steps):
        sim.advance(a.seconds * (k + 1) / steps - sim.core.time)
        x, v = np.asarray(sim.positions), np.asarray(sim.velocities)
        d = x - x.mean(axis=0)
        r = np.linalg.norm(d, axis=1)
        u = d / r[:, None]
        bins = (np.clip(((u[:, 2] + 1) * 3).astype(int), 0, 5) * 8 +
                ((np.arctan2(u[:, 1], u[:, 0]) + math.pi) / (2 * math.pi) * 8).astype(int) % 8)
        outer = np.array([r[bins == b].max() for b in range(48) if np.any(bins == b)])
        inside = sim.core.pressure_at(x)[r < 0.5 * R]
        laplace = (inside.mean() / (2 * GAMMA / R) - 1) if inside.size else float("nan")
        s = _core.write_surface(str(tmp / "s.vdb"), x, v, np.ones((n, 1), np.float32), ["W"], dx / 4, dx / 2,
                                1.2 * dx / 2)
        _core.write_mesh(str(tmp / "s.vdb"), str(tmp / "s.ply"))
        rv = np.linalg.norm(read_ply(tmp / "s.ply")[0] - x.mean(axis=0), axis=1)
        _, per_cell = np.unique(np.floor(x / dx).astype(np.int64), axis=0, return_counts=True)
        J = np.asarray(sim.core.J)
        q = r / R
        spread, surface = (outer.max() - outer.min()) / outer.mean(), (rv.max() - rv.min()) / rv.mean()
        print(f"t {sim.core.time:.2f} s: Laplace {laplace:+.1%}, particles' spread {spread:.1%} | surface: spread "
              f"{surface:.1%}, "
              f"volume {s.enclosed_volume / s.particle_volume:.3f} of the particles', level {s.level:.3f} | "
              f"most in a cell {per_cell.max()}, distance / R median {np.median(q):.3f} 90th "
              f"{np.percentile(q, 90):.3f} farthest {q.max():.3f}, beyond 1.1 R {(q > 1.1).sum()} 1.5 R "
              f"{(q > 1.5).sum()} | J {J.min():.4f}-{J.max():.4f} | max speed "
              f"{np.linalg.norm(v, axis=1).max() * 1e3:.1f} mm/s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
