"""The paper's headline in the shipped scenes (section 6.1.1, Fig. 1): in the honey-mayo nozzle series the 50:50
mixture, blended with the nonlinear model, flows down the plate farther than pure honey and pure mayo, while the
50:50 'linear' and 'labels' mixtures stay stagnant.

Bakes the preview scenes of presets/scenes as a user would (``saucepan bake --frames 1:151``, two at a time, one
thread each) and measures the fronts with ``saucepan.measure.front`` at t = 1, 2 and 3 s. The thresholds and the
measured table are in docs/scenes.md ("Nozzle experiments")."""

import os
import subprocess
import time

import pytest

from saucepan.measure import front

from tests.helpers import ROOT, SAUCEPAN

SCENES = ROOT / "presets" / "scenes"
VARIANTS = {  # name: scene file stem
    "honey": "nozzle_honey100_mayo0",
    "mayo": "nozzle_honey0_mayo100",
    "nonlinear 50:50": "nozzle_honey50_mayo50",
    "linear 50:50": "nozzle_honey50_mayo50_linear",
    "labels 50:50": "nozzle_honey50_mayo50_labels",
}
FRAMES = {1.0: 51, 1.2: 61, 2.0: 101, 3.0: 151}  # t [s]: frame (frame 1 is t = 0, 50 frames per second)


def bake_all(out_root, variants, parallel=2):
    """Bake the preview scenes of @a variants to frame 151, @a parallel at a time, one thread each."""
    env = dict(os.environ, SAUCEPAN_PROGRESS="lines")
    todo = list(variants.items())
    running = []
    while todo or running:
        while todo and len(running) < parallel:
            name, stem = todo.pop(0)
            log = open(out_root / f"{stem}.log", "w")
            cmd = [str(SAUCEPAN), "bake", str(SCENES / f"{stem}.preview.json"), "--out", str(out_root / stem),
                   "--frames", f"1:{max(FRAMES.values())}", "--threads", "1"]
            running.append((name, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env), log))
        time.sleep(1.0)
        for item in list(running):
            name, proc, log = item
            if proc.poll() is not None:
                log.close()
                running.remove(item)
                assert proc.returncode == 0, (name, (out_root / f"{variants[name]}.log").read_text()[-2000:])


@pytest.mark.slow
def test_nonlinear_mixture_flows_farthest(tmp_path):
    t0 = time.perf_counter()
    bake_all(tmp_path, VARIANTS)
    fronts = {}  # name: {t [s]: front [m]}
    for name, stem in VARIANTS.items():
        rows = front(tmp_path / stem, frames=list(FRAMES.values()))
        fronts[name] = {t: fr for (_, t, fr) in rows}
    print(f"\nbaked in {time.perf_counter() - t0:.0f} s; fronts [mm] at t = 1, 2, 3 s:")
    for name, f in fronts.items():
        print(f"  {name:16} " + "  ".join(f"{1e3 * f[t]:5.1f}" for t in sorted(f)))
    at3 = {name: f[3.0] for name, f in fronts.items()}
    pure = max(at3["honey"], at3["mayo"])
    # Fig. 1(a, d): the mixture flows, the pure sauces stack near the nozzle. Measured 1.36 (docs/scenes.md); the
    # 1.5 the footage suggests is more than a slow viscous film of these materials gives (the estimate there)
    assert at3["nonlinear 50:50"] >= 1.3 * pure, at3
    assert at3["mayo"] < at3["honey"], at3  # mayo's yield stress holds it nearest the nozzle
    # Fig. 1(b, c): linear blending and random labels stay stagnant, no farther than the farther pure sauce
    for name in ("linear 50:50", "labels 50:50"):
        assert at3[name] <= 1.15 * pure, (name, at3)
    # the mixture leads at every time shown, not just at the end
    for t in FRAMES:
        assert fronts["nonlinear 50:50"][t] > max(fronts[n][t] for n in fronts if n != "nonlinear 50:50"), \
            (t, fronts)
    # the order of the earlier 1.2 s test: 50:50 > honey > labels, linear > mayo (labels and linear lie 0.3 mm
    # apart, about a voxel, so their own order is not asserted)
    at = {name: f[1.2] for name, f in fronts.items()}
    assert at["nonlinear 50:50"] > at["honey"] > max(at["labels 50:50"], at["linear 50:50"]), at
    assert min(at["labels 50:50"], at["linear 50:50"]) > at["mayo"], at
