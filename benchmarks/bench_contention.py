"""A bake on a shared machine: alone, beside a busy process, and two side by side, as ratios measured in one run.

    .venv/bin/python benchmarks/bench_contention.py [--scene PATH] [--frames 1:4] [--threads N] [--rounds 3]
                                                    [--env NAME=VALUE ...]

Each round bakes the scene's frames (by default the cup preview, 16k particles from the start, frames 1-4) as
``saucepan bake`` processes, one case after another:
- **alone**;
- **beside a busy process**: one single-thread process spinning on the CPU for the whole bake (as a second
  program, a compile or a Blender render thread would);
- **side by side**: two such bakes started together; the pair's time is the later one's.
- **one thread alone**: the same bake with ``--threads 1``, the yardstick of the two floors below.
It prints each case's wall time per round and, per round, its ratio to that round's alone time, then the medians.
Two floors follow from the cores. Two bakes on as many cores as one bake's threads get a core's worth each, so the
pair takes at least the one-thread time, and pair/alone is at least the bake's speedup on its threads (the
one-thread column over the alone one). Beside a busy process a bake whose threads meet at barriers every fraction
of a millisecond runs at about its one-thread speed, whatever its thread count or wait policy: "busy / 1 thread"
says how close.
A round's cases run within a minute of each other, so the ratios hold when the machine's speed drifts. Targets
(issue 15): beside a busy process and side by side at most 1.5 times alone; run one after the other, a pair would
take 2 times. ``--env`` sets variables of the bakes (e.g. ``OMP_WAIT_POLICY=passive`` to compare).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "presets" / "scenes" / "cup_mayo_honey.preview.json"
SAUCEPAN = [sys.executable, "-m", "saucepan"]


def bake_cmd(scene: str, out: Path, frames: str, threads: int | None) -> list[str]:
    cmd = SAUCEPAN + ["bake", scene, "--out", str(out), "--frames", frames]
    return cmd + (["--threads", str(threads)] if threads else [])


def timed(cmds: list[list[str]], env: dict) -> float:
    """Start @a cmds together; the wall time [s] until the last one ends."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env) for c in cmds]
    for p in procs:
        _, err = p.communicate()
        if p.returncode:
            raise SystemExit(f"bake failed ({p.returncode}): {err.decode()[-500:]}")
    return time.perf_counter() - t0


def busy() -> subprocess.Popen:
    """One thread spinning on the CPU until killed."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(DEFAULT))
    ap.add_argument("--frames", default="1:4")
    ap.add_argument("--threads", type=int, default=None, help="--threads of each bake (default: the bake's own)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE")
    a = ap.parse_args(argv)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.update(kv.split("=", 1) for kv in a.env)
    print(f"scene {Path(a.scene).name}, frames {a.frames}, threads {a.threads or 'default'}, "
          f"{os.cpu_count()} CPUs, env {' '.join(a.env) or '-'}")
    print(f"{'round':>5} {'alone [s]':>10} {'busy [s]':>9} {'pair [s]':>9} {'1 thread [s]':>12} {'busy/alone':>10} "
          f"{'pair/alone':>10} {'1 thread/alone':>14} {'busy/1 thread':>13}")
    ratios = {"busy": [], "pair": [], "one": [], "busy_one": []}
    with tempfile.TemporaryDirectory(prefix="saucepan-contention-") as tmp:
        outs = [Path(tmp) / f"b{i}" for i in range(3)]
        cmd = lambda i: bake_cmd(a.scene, outs[i], a.frames, a.threads) + ["--overwrite"]
        timed([cmd(0)], env)  # warm-up: the page cache, the presets, the first import
        for r in range(1, a.rounds + 1):
            alone = timed([cmd(0)], env)
            hog = busy()
            try:
                time.sleep(0.2)
                beside = timed([cmd(0)], env)
            finally:
                hog.kill()
                hog.wait()
            pair = timed([cmd(1), cmd(2)], env)
            one = timed([bake_cmd(a.scene, outs[0], a.frames, 1) + ["--overwrite"]], env)
            ratios["busy"].append(beside / alone)
            ratios["pair"].append(pair / alone)
            ratios["one"].append(one / alone)
            ratios["busy_one"].append(beside / one)
            print(f"{r:5d} {alone:10.2f} {beside:9.2f} {pair:9.2f} {one:12.2f} {beside / alone:10.2f} "
                  f"{pair / alone:10.2f} {one / alone:14.2f} {beside / one:13.2f}")
            sys.stdout.flush()
    med = {k: statistics.median(v) for k, v in ratios.items()}
    print(f"median: beside a busy process {med['busy']:.2f} x alone, two side by side {med['pair']:.2f} x alone "
          f"(one after the other: 2.00); one thread alone {med['one']:.2f} x alone (the pair's floor), beside a busy "
          f"process {med['busy_one']:.2f} x one thread alone")
    return 0


if __name__ == "__main__":
    sys.exit(main())
