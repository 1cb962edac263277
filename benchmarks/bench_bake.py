"""Bake throughput: per frame, simulation vs surfacing vs writing, for an example scene.

    .venv/bin/python benchmarks/bench_bake.py [--scene PATH] [--frames A:B] [--threads N]

It bakes the frames into a temporary folder (from a checkpoint at frame A when the scene's first frames are not
wanted; by default frames 30-40 of the default scene, once the nozzle has emitted most of its sauce). It prints per
frame the particles, substeps and wall times, then the means, the simulation's particle-substeps per second, the
surfacing speed, the file sizes and the peak memory.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import resource
import sys
import tempfile
from pathlib import Path

from saucepan.bake import Baker, frame_path
from saucepan.cli.args import parse_frames

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "presets" / "scenes" / "nozzle_honey50_mayo50.preview.json"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(DEFAULT))
    ap.add_argument("--frames", default="30:40", help="frames timed, inclusive (the ones before are simulated)")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    first, last = parse_frames(a.frames)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bake"
        if first > 1:  # simulate up to the first timed frame without writing surfaces worth timing
            Baker(a.scene, out, frames=(first - 1, first - 1), threads=a.threads).run()
        res = Baker(a.scene, out, frames=(first, last), resume=True, threads=a.threads).run()
        recs = [res.manifest["frames"][str(f)] for f in res.frames]
        size = {k: sum(frame_path(out, k, f).stat().st_size for f in res.frames) / len(recs)
                for k in ("surface", "particles")}
    print(f"scene {Path(a.scene).name}, frames {first}-{last}, threads {res.manifest['settings']['threads']}")
    print(f"{'frame':>5} {'particles':>9} {'substeps':>8} {'sim [s]':>8} {'surf [s]':>8} {'write [s]':>9} "
          f"{'wall [s]':>8}")
    for r in recs:
        print(f"{r['frame']:5d} {r['particles']:9d} {r['substeps']:8d} {r['sim_s']:8.3f} {r['surfacing_s']:8.3f} "
              f"{r['write_s']:9.3f} {r['wall_s']:8.3f}")
    n = len(recs)
    mean = {k: sum(r[k] for r in recs) / n for k in ("sim_s", "surfacing_s", "write_s", "wall_s")}
    pss = sum(r["particles"] * r["substeps"] for r in recs) / sum(r["sim_s"] for r in recs)
    print(f"mean per frame: simulation {mean['sim_s']:.3f} s ({100 * mean['sim_s'] / mean['wall_s']:.0f}%), "
          f"surfacing {mean['surfacing_s']:.3f} s ({100 * mean['surfacing_s'] / mean['wall_s']:.0f}%), "
          f"writing {mean['write_s']:.3f} s ({100 * mean['write_s'] / mean['wall_s']:.0f}%), "
          f"wall {mean['wall_s']:.3f} s")
    print(f"simulation: {pss / 1e6:.2f} M particle-substeps/s; surfacing: "
          f"{sum(r['particles'] for r in recs) / sum(r['surfacing_s'] for r in recs) / 1e3:.0f} k particles/s")
    print(f"files per frame: surface {size['surface'] / 1e6:.2f} MB, particles {size['particles'] / 1e6:.2f} MB; "
          f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
