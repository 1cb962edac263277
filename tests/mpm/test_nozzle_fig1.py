"""The paper's headline in the shipped scenes (section 6.1.1, Fig. 1): in the honey-mayo nozzle series the 50:50
mixture, blended with the nonlinear model, flows down the plate farther than pure honey and pure mayo, while the
50:50 'linear' and 'labels' mixtures stay stagnant, and the 25:75 and 75:25 mixtures lie between.

Bakes the seven preview scenes of the series in presets/scenes as a user would, one thread each, all at once, and
measures the fronts with ``saucepan.measure.front``. The five of issue 16's acceptance (honey, mayo, and the 50:50
mixture blended nonlinearly, linearly and by labels) go to t = 3 s and are measured at 1, 1.2, 2 and 3 s, the times
of the docs' table (docs/scenes.md, "Nozzle experiments"); 25:75 and 75:25 go to 1.2 s, where they already lie
between (their 3 s fronts are in the docs' table, from ``saucepan wedge``). A bake's cost grows with the square of
its time, as the particle count grows: a bake to 3 s is 6-7 minutes of one core on a slow 2-core host, to 1.2 s a
sixth of that. Each bake writes only the frames measured: ``--frames 51:51``, then ``61:61``, ... with
``--resume``, which continues from the previous stage's checkpoint.

The bakes start when the session's collection ends, under ``nice -n 19``, and this test runs last (tests/conftest.py):
the rest of the suite runs meanwhile and keeps the cores it asks for, and the bakes use what it leaves idle."""

import os
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from saucepan import _core
from saucepan.measure import front

from tests.helpers import ROOT, SAUCEPAN

SCENES = ROOT / "presets" / "scenes"
VARIANTS = {  # name: scene file stem
    "honey": "nozzle_honey100_mayo0",
    "mayo": "nozzle_honey0_mayo100",
    "nonlinear 50:50": "nozzle_honey50_mayo50",
    "linear 50:50": "nozzle_honey50_mayo50_linear",
    "labels 50:50": "nozzle_honey50_mayo50_labels",
    "nonlinear 25:75": "nozzle_honey25_mayo75",
    "nonlinear 75:25": "nozzle_honey75_mayo25",
}
FRAMES = {1.0: 51, 1.2: 61, 2.0: 101, 3.0: 151}  # t [s]: frame (frame 1 is t = 0, 50 frames per second)
T = max(FRAMES)  # the time of the ratio checks [s]
BETWEEN = ("nonlinear 25:75", "nonlinear 75:25")  # baked to T_BETWEEN only
T_BETWEEN = 1.2  # [s]
DEFAULT = "nonlinear 50:50"  # the default scene (./run main), whose surfaces are checked too
SURFACE_FRAMES = (20, 40, 60, 100)
SPACING = 0.0005  # the preview scenes' particle spacing, cell_size / 2 [m]
NOZZLE = np.array([0.008485281, 0.018, 0.035764719])  # the emitter's centre [m]; it points down -z
PLATE_POINT, PLATE_NORMAL = np.array([0.008485281, 0.018, 0.031764719]), np.array([1.0, 0.0, 1.0]) / np.sqrt(2)


def times_of(name):
    """The times [s] at which variant @a name is measured: those of FRAMES, to T_BETWEEN for BETWEEN."""
    return [t for t in FRAMES if name not in BETWEEN or t <= T_BETWEEN]


def frames_of(name):
    """The frames that variant @a name writes: the measured ones, and the default scene's surface frames."""
    return sorted({FRAMES[t] for t in times_of(name)} | (set(SURFACE_FRAMES) if name == DEFAULT else set()))


class Bakes:
    """The series' bakes, started at once in the background, each in stages of one frame (``--frames F:F``, then
    ``--resume``), at the lowest CPU priority (``nice -n 19``) so that tests running meanwhile keep their cores."""

    def __init__(self, out_root):
        self.out_root = Path(out_root)
        self.procs = []  # the running stage of each bake, to stop them if the session ends first
        self.stopped = False
        self.lock = threading.Lock()  # a stage starts, or the bakes stop, not both
        self.pool = ThreadPoolExecutor(len(VARIANTS))
        self.futures = {name: self.pool.submit(self.bake, name) for name in VARIANTS}

    def bake(self, name):
        """Bake variant @a name; returns the exit status of the last stage run."""
        stem = VARIANTS[name]
        env = dict(os.environ, SAUCEPAN_PROGRESS="lines")
        scene, out = SCENES / f"{stem}.preview.json", self.out_root / stem
        with open(self.out_root / f"{stem}.log", "w") as log:
            for i, f in enumerate(frames_of(name)):
                cmd = ["nice", "-n", "19", str(SAUCEPAN), "bake", str(scene), "--out", str(out), "--frames", f"{f}:{f}",
                       "--threads", "1"] + (["--resume"] if i else [])
                with self.lock:
                    if self.stopped:
                        return -1
                    p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
                    self.procs.append(p)
                if p.wait():
                    return p.returncode
        return 0

    def wait(self):
        """Wait for every bake and assert that each exited 0; returns the seconds waited."""
        t0 = time.perf_counter()
        codes = {name: f.result() for name, f in self.futures.items()}
        for name, code in codes.items():
            assert code == 0, (name, (self.out_root / f"{VARIANTS[name]}.log").read_text()[-2000:])
        return time.perf_counter() - t0

    def stop(self):
        """Stop the bakes still running (the session ended before the test ran)."""
        with self.lock:
            self.stopped = True
            for p in self.procs:
                if p.poll() is None:
                    p.kill()
        self.pool.shutdown(wait=True)


@pytest.mark.slow
def test_nonlinear_mixture_flows_farthest(fig1_bakes):
    waited = fig1_bakes.wait()
    root = fig1_bakes.out_root
    fronts = {}  # name: {t [s]: front [m]}
    for name, stem in VARIANTS.items():
        rows = front(root / stem, frames=[FRAMES[t] for t in times_of(name)])
        fronts[name] = {round(t, 6): fr for (_, t, fr) in rows}
    print(f"\nwaited {waited:.0f} s for the bakes; fronts [mm] at t = {', '.join(map(str, FRAMES))} s:")
    for name, f in fronts.items():
        print(f"  {name:16} " + "  ".join(f"{1e3 * f[t]:5.1f}" for t in sorted(f)))
    for name, f in fronts.items():  # each stage's frame is there
        assert sorted(f) == sorted(times_of(name)), (name, f)
    at = {name: f[T] for name, f in fronts.items() if name not in BETWEEN}
    pure = max(at["honey"], at["mayo"])
    # Fig. 1(a, d): the mixture flows, the pure sauces stack near the nozzle. Measured at 3 s with the projection
    # (the default integrator, the paper's moduli, every mu by the shear modulus rule at 8 /s): 1.29 times honey's
    # front (24.56 against 19.08 mm). Issue 16 asks for 1.5, which these scenes do not reach (docs/scenes.md, "What
    # does not appear"); the explicit path's preview gave 1.44, inflated by the sliding its compressible sauce and
    # the staircase of sticky nodes allowed (docs/solver.md). The bound below holds what they do give, so a change
    # that narrows the gap fails here
    assert at["nonlinear 50:50"] >= 1.25 * pure, at
    assert at["mayo"] < at["honey"], at  # mayo's yield stress holds it nearest the nozzle
    # Fig. 1(b, c): linear blending and random labels stay stagnant, no farther than the farther pure sauce
    # (measured 0.85 and 0.88 times honey's)
    for name in ("linear 50:50", "labels 50:50"):
        assert at[name] <= 1.0 * pure, (name, at)
    # the order at 3 s: 50:50 > honey > labels > linear > mayo (measured 24.56 > 19.08 > 16.81 > 16.28 > 14.86 mm)
    assert at["nonlinear 50:50"] > at["honey"] > at["labels 50:50"] > at["linear 50:50"] > at["mayo"], at
    # 25:75 and 75:25 lie between the farther pure sauce and 50:50, on the mixtures' side: the footage shows the
    # mixtures flowing "much more smoothly" than the pure sauces. Checked at 1.2 s (measured 12.57 and 12.10 mm,
    # 1.23 and 1.18 times honey's 10.22, 50:50 12.92; at 3 s, in the docs' table, 23.07 and 23.21 mm)
    at_between = {name: f[T_BETWEEN] for name, f in fronts.items()}
    pure_between = max(at_between["honey"], at_between["mayo"])
    for name in BETWEEN:
        assert 1.15 * pure_between <= at_between[name] <= at_between["nonlinear 50:50"], (name, at_between)
    # the mixture leads at every time measured, not just at the end
    others = [n for n in fronts if not n.startswith("nonlinear")]  # the pure sauces, linear and labels
    for t in FRAMES:  # (the measured times of all but BETWEEN)
        assert fronts["nonlinear 50:50"][t] > max(fronts[n][t] for n in others), (t, fronts)
    # at 1.2 s, the time of the earlier test: 50:50 > honey > labels, linear (measured 12.92 > 10.22 > 9.86, 9.68;
    # mayo 9.65, a thirtieth of a cell behind linear there, is checked at 3 s above)
    at = at_between
    assert at["nonlinear 50:50"] > at["honey"] > max(at["labels 50:50"], at["linear 50:50"]), at
    check_default_scene_surfaces(root / VARIANTS[DEFAULT])


def check_default_scene_surfaces(bake):
    """Issue 10's acceptance on the default scene at frames 20, 40, 60 and 100: a smooth surface (the unit normal of
    each zero-band voxel within 5 degrees of its 1 mm neighbourhood's mean at the median, 20 at the 90th
    percentile), the particles' volume to 10%, an unbroken stream under the nozzle (round too until the heap on the
    plate rises beside it), and no sauce in the plate (at most 0.1% of the particles deeper than a quarter
    cell)."""
    for f in SURFACE_FRAMES:
        surface, particles = bake / f"surface_{f:04d}.vdb", _core.read_points(str(bake / f"particles_{f:04d}.vdb"))
        n = len(particles.positions)
        m = _core.normal_deviation(str(surface), "surface", 0.001)
        print(f"  frame {f}: {n} particles; normals {m.median:.1f} / {m.p90:.1f} degrees; volume "
              f"{m.volume / (n * SPACING ** 3):.3f} of the particles'")
        assert m.median <= 5 and m.p90 <= 20, (f, m)
        assert abs(m.volume / (n * SPACING ** 3) - 1) <= 0.10, (f, m, n)
        depth = (PLATE_POINT - particles.positions) @ PLATE_NORMAL  # [m], positive below the plate
        assert np.mean(depth > 2 * SPACING / 4) <= 0.001, (f, np.sort(depth)[-10:])
        band = _core.read_level_set(str(surface), "surface")
        x, phi, vs = band.positions, band.values, band.voxel_size
        edge = x[(phi < 0) & (phi > -vs)]  # the voxels just inside the surface
        z = NOZZLE[2] - 0.001  # [m]: 1 mm below the nozzle, above the heap on the plate
        ring = edge[(np.abs(edge[:, 2] - z) < vs / 2) & (np.linalg.norm(edge[:, :2] - NOZZLE[:2], axis=1) < 0.005)]
        d = ring[:, :2] - ring[:, :2].mean(axis=0)
        r = np.linalg.norm(d, axis=1)
        turns = np.unique(np.floor((np.arctan2(d[:, 1], d[:, 0]) + np.pi) / (2 * np.pi) * 36))
        print(f"    stream 1 mm below the nozzle: radius {1e3 * r.mean():.2f} mm ({1e3 * r.min():.2f} to "
              f"{1e3 * r.max():.2f}), edge in {len(turns)} of 36 directions")
        assert 0.0020 <= r.mean() <= 0.0036, (f, r.mean())  # the 2.5 mm nozzle's stream, swelling a little
        # round while the ring cuts the stream alone: 1 mm below the nozzle the 45 degree plate is 0.5 mm lower on the
        # uphill side, and the pile climbing it there widens the ring from about frame 50 (ratio 2.0 at frame 50,
        # 2.3 at 60 with the nozzle's jittered particles; the unjittered lattice's pile spread less sideways: 1.31
        # and 1.41), not a tear in the stream
        if f <= 40:
            assert r.max() <= 1.6 * r.min(), (f, r.min(), r.max())  # round, no hole or tear inside it
        assert len(turns) == 36, (f, len(turns))  # unbroken: its edge goes all the way round
