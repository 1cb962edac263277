"""Surfacing speed and quality: particles to surface_####.vdb, timed, with the normal deviation and the volume.

    .venv/bin/python benchmarks/bench_surfacing.py [--points particles_####.vdb] [--particles N] [--threads N]
                                                   [--repeat K]

Without --points it surfaces a synthetic sauce at the paper nozzle's resolution (0.25 mm particle spacing, 0.125 mm
voxels): a 5 mm stream 4 mm tall over an 8 mm thick puddle, jittered lattice particles, N of them (default
140,000, what the paper scene holds late in its bake). With --points it surfaces that file's particles at the spacing
given by --spacing. It prints per run the build and write times [s], then the median, the particles per second,
the normal deviation (median and 90th percentile [degrees], see docs/surfacing.md) and the volume ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

import numpy as np

from saucepan import _core
from saucepan.meshio import read_ply_with_properties


def synthetic(n: int, spacing: float, seed: int = 1) -> np.ndarray:
    """@a n jittered lattice particles [m]: a stream (radius 2.5 mm) standing on a puddle (an oblate half-ellipsoid)."""
    rng = np.random.default_rng(seed)
    stream_h, r = 0.004, 0.0025  # [m]
    stream_n = int(np.pi * r * r * stream_h / spacing ** 3)
    puddle_n = max(n - stream_n, 0)
    # puddle: semi-axes a, a, c with c = 8 mm / 2 ... scaled to hold puddle_n particles
    c = 0.004
    a = np.sqrt(puddle_n * spacing ** 3 / (2 / 3 * np.pi * c))
    g = np.arange(-a, a, spacing)
    gz = np.arange(0, c, spacing)
    p = np.stack(np.meshgrid(g, g, gz, indexing="ij"), -1).reshape(-1, 3)
    p = p[(p[:, 0] ** 2 + p[:, 1] ** 2) / a ** 2 + p[:, 2] ** 2 / c ** 2 <= 1][:puddle_n]
    gs = np.arange(-r, r, spacing)
    s = np.stack(np.meshgrid(gs, gs, np.arange(c, c + stream_h, spacing), indexing="ij"), -1).reshape(-1, 3)
    s = s[s[:, 0] ** 2 + s[:, 1] ** 2 <= r * r]
    x = np.vstack([p, s])[:n]
    x += rng.uniform(-0.25, 0.25, x.shape) * spacing
    return x + 0.02


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", help="a particles_####.vdb file to surface instead of the synthetic sauce")
    ap.add_argument("--spacing", type=float, default=0.00025, help="particle spacing [m] (default 0.00025)")
    ap.add_argument("--particles", type=int, default=140_000, help="synthetic particles (default 140000)")
    ap.add_argument("--threads", type=int, default=0, help="threads (default: OpenMP's and TBB's own)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    if args.threads:
        os.environ["OMP_NUM_THREADS"] = str(args.threads)
    s = args.spacing
    if args.points:
        d = _core.read_points(args.points)
        x, v, mix, labels = d.positions, d.velocities, d.mixture, d.labels
    else:
        x = synthetic(args.particles, s)
        v = np.zeros_like(x)
        mix = np.tile(np.float32([0.5, 0.5]), (len(x), 1))
        labels = ["Ho", "My"]
    build, write = [], []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "surface_0001.vdb")
        for i in range(args.repeat):
            r = _core.write_surface(path, x, v, mix, labels, s / 2, s, 1.2 * s)
            build.append(r.surfacing_s)
            write.append(r.write_s)
            print(f"run {i + 1}: build {r.surfacing_s:.3f} s, write {r.write_s:.3f} s, "
                  f"{r.active_voxels} active voxels, level {r.level:.3f}")
        m = _core.normal_deviation(path, "surface", 4 * s)
        # the enclosed volume a second way: the closed mesh of the zero crossing (volumeToMesh, adaptivity 0),
        # by the divergence theorem, sum over triangles of a . (b x c) / 6
        ply = os.path.join(tmp, "mesh.ply")
        _core.write_mesh(path, ply, 0.0, labels=labels)
        verts, tris, _ = read_ply_with_properties(Path(ply))
        a, bb, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
        mesh_volume = float(np.einsum("ij,ij->i", a, np.cross(bb, c)).sum() / 6)
    b, w = statistics.median(build), statistics.median(write)
    print(f"{len(x)} particles, {_core.openmp_max_threads()} threads: median build {b:.3f} s + write {w:.3f} s = "
          f"{b + w:.3f} s per frame, {len(x) / (b + w):,.0f} particles/s")
    print(f"normals: median {m.median:.1f}, 90th percentile {m.p90:.1f} degrees (within {4 * s * 1e3:g} mm); "
          f"volume {m.volume / (len(x) * s ** 3):.3f} of the particles' (OpenVDB levelSetVolume), "
          f"{mesh_volume / (len(x) * s ** 3):.3f} (its mesh)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
