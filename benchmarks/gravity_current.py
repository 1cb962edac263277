"""A viscous gravity current against thin-film (lubrication) theory solved from the same start.

    .venv/bin/python benchmarks/gravity_current.py [--cells 2,1] [--times 1,2,3] [--threads N]
                                                   [--run NAME:FIELD=VALUE,...] [--theory-only] [--slip C,...]

A block of Newtonian sauce with honey's viscosity and density (Table 1's Ho: eta = 17.4 Pa s, rho = 1430 kg/m^3,
h = 1 and no yield stress, so that the theory is exact), 20 mm long and 20 mm high, released against a wall (a
slip wall at x = 0, a plane of symmetry) on a sticky floor, periodic across (y), spreads as a viscous gravity
current. Lubrication theory (Huppert 1982) for the film height h(x, t) [m] on a no-slip floor:

    dh/dt = d/dx ( rho g h^3 / (3 eta) dh/dx ),   dh/dx = 0 at the wall,

solved here by finite volumes (900 cells over the domain, 0.1 mm each, explicit steps at half the diffusive limit, a
precursor film of 1e-6 of the block's height) from the same block. Its front is where h first falls below 1e-3 of
the block's height (the film ends as (x_f - x)^(1/3): the threshold moves it by under 0.1 mm). At late times it
approaches Huppert's similarity solution x_f = 1.411 (rho g A^3 t / (3 eta))^(1/5), A the area per unit width,
which it also prints.

The MPM runs step ``saucepan.sim.Simulation`` to each time and take the front as the farthest particle's x plus
its half-width (dx/4); the film's mean thickness is A over the front, in cells. ``--run NAME:FIELD=VALUE,...``
adds a run with those solver fields (default runs: ``projection`` as shipped, ``explicit`` at moduli_scale 0.1 and
``explicit moduli 1``). docs/solver.md quotes the figures (issue 29: the front within 3% once the film is 4 cells
thick, and the explicit path not locking with moduli_scale 1).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

RHO, ETA, G = 1430.0, 17.4, 9.81  # [kg/m^3], [Pa s], [m/s^2]
L0, H0 = 0.02, 0.02               # the block's length and height [m]
LX, LZ = 0.09, 0.03               # the domain's length and height [m]
RUNS = {"projection": {}, "explicit": {"integrator": "explicit", "moduli_scale": 0.1},
        "explicit moduli 1": {"integrator": "explicit", "moduli_scale": 1.0}}


def theory(times, n=900, slip=0.0):
    """The lubrication solution's front [m] at each of @a times [s], from the block; with a Navier slip length
    @a slip [m] on the floor the flux is rho g (h^3 + 3 slip h^2) / (3 eta) dh/dx."""
    dx = LX / n
    x = (np.arange(n) + 0.5) * dx
    h = np.where(x < L0, H0, 1e-6 * H0)
    k = RHO * G / (3 * ETA)
    t, out = 0.0, []
    for T in sorted(times):
        while t < T:
            hf = 0.5 * (h[1:] + h[:-1])
            D = k * (hf ** 3 + 3 * slip * hf ** 2)
            dt = min(0.5 * 0.5 * dx * dx / D.max(), T - t)
            q = -D * (h[1:] - h[:-1]) / dx  # flux at the inner faces [m^2/s]; none through the ends
            h[:-1] -= dt * q / dx
            h[1:] += dt * q / dx
            t += dt
        out.append(float(x[np.nonzero(h > 1e-3 * H0)[0].max()] + 0.5 * dx))
    return out


def huppert(t):
    """Huppert's (1982) similarity front [m] for a 2D current of area A = L0 H0 per unit width."""
    A = L0 * H0
    return 1.411 * (RHO * G * A ** 3 * t / (3 * ETA)) ** 0.2


def mpm(dx, times, solver, threads):
    from saucepan.materials import Material
    from saucepan.presets import Library
    from saucepan.sim import Simulation

    m = Material(label="N", name="Newtonian honey", h=1.0, eta=ETA, sigma_y=0.0, density=RHO)
    ly = 8 * dx  # the fewest cells a periodic axis takes
    sim = Simulation({
        "domain": {"min": [0, 0, 0], "max": [LX, ly, LZ], "cell_size": dx, "gravity": [0, 0, -G],
                   "walls": {"default": "separate", "x-": "slip", "y-": "periodic", "y+": "periodic",
                             "z-": "sticky"}},
        "materials": ["N"],
        "fills": [{"shape": "box", "min": [0, 0, 0], "max": [L0, ly, H0], "mixture": {"N": 1}}],
        "solver": {**solver, **({"threads": threads} if threads else {})}},
        Library({"N": m}, {}))
    out = []
    for T in sorted(times):
        t0 = time.perf_counter()
        sim.advance(T - sim.time)
        out.append((float(sim.positions[:, 0].max() + dx / 4), sim.core.substeps, time.perf_counter() - t0,
                    float(np.mean(sim.J))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default="2,1", help="cell sizes [mm] (default 2,1)")
    ap.add_argument("--times", default="1,2,3", help="times [s] (default 1,2,3)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--run", action="append", default=[], metavar="NAME:FIELD=VALUE,...")
    ap.add_argument("--only", default=None, help="comma-separated run names to do (default all)")
    ap.add_argument("--theory-only", action="store_true")
    ap.add_argument("--slip", default="", metavar="C1,C2,...",
                    help="also print the theory with a Navier slip length of C cells on the floor, for each cell size "
                         "(the MPM front's excess against the no-slip theory read as a slip length)")
    a = ap.parse_args(argv)
    times = [float(x) for x in a.times.split(",")]
    th = theory(times)
    print("lubrication theory, front [mm]: " + ", ".join(f"{t:g} s {1e3 * f:.2f}" for t, f in zip(times, th)) +
          "; Huppert's similarity front: " + ", ".join(f"{1e3 * huppert(t):.2f}" for t in times), flush=True)
    for c in (float(x) for x in filter(None, a.slip.split(","))):
        for mm in (float(x) for x in a.cells.split(",")):
            fs = theory(times, slip=c * mm / 1e3)
            print(f"  with slip {c:g} cells of {mm:g} mm: " +
                  ", ".join(f"{t:g} s {1e3 * f:.2f} mm ({f / f0 - 1:+.1%})" for t, f, f0 in zip(times, fs, th)), flush=True)
    if a.theory_only:
        return 0
    from bench_integrators import solver_fields  # this folder is on the path of the script run

    runs = dict(RUNS)
    for spec in a.run:
        name, _, fields = spec.partition(":")
        runs[name] = solver_fields(filter(None, fields.split(",")))
    if a.only:
        runs = {k: v for k, v in runs.items() if k in a.only.split(",")}
    for mm in (float(c) for c in a.cells.split(",")):
        dx = mm / 1e3
        for name, solver in runs.items():
            rows = mpm(dx, times, solver, a.threads)
            cells = ", ".join(f"{t:g} s {1e3 * f:.2f} mm ({f / fth - 1:+.1%}, film {L0 * H0 / f / dx:.1f} cells)"
                              for t, (f, _, _, _), fth in zip(times, rows, th))
            print(f"{mm:g} mm cells, {name:18}: {cells}; {rows[-1][1]} substeps, "
                  f"{sum(r[2] for r in rows):.0f} s, mean J {rows[-1][3]:.4f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
