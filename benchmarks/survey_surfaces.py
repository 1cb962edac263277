"""The surfacing and the particle arrangement across the example scenes, at both resolutions.

    .venv/bin/python benchmarks/survey_surfaces.py [--out DIR] [--scenes NAME ...] [--resolutions preview paper]
                                                   [--seconds T] [--resume]

Bakes each scene (a file in presets/scenes/, without its .preview.json / .paper.json) from its first frame for T
seconds of scene time (default: each scene's own choice below, long enough for the sauce to have formed), then for
its last frame prints:
- particles, and the bake's mean wall time per frame [s] (from bake.json);
- the surface's normal deviation (median / 90th percentile [degrees], docs/surfacing.md: each zero-band normal
  against the mean normal within 1 mm) and its enclosed volume over the particles' (n spacing^3);
- the arrangement (saucepan.measure.arrangement_of_points): the median nearest-neighbour distance, its 5th
  percentile, and the largest gap in the sauce's region, all in particle spacings, and the share of the region
  farther than a spacing from every particle.

Default scenes: one per geometry (the mixtures change the flow, not what the surfacing meets). The bakes stay in
--out (default out/survey, beside out/main) and --resume continues them.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from saucepan import _core
from saucepan.bake import Baker, frame_path, read_manifest
from saucepan.measure import arrangement_of_points
from saucepan.presets import builtin_dir
from saucepan.scene import load_scene

#: scene -> seconds of scene time to bake (after it the sauce has formed: a stream on the plate, a stirred cup, ...)
SCENES = {
    "nozzle_honey50_mayo50": 1.2,
    "celery_mustard50_mayo50": 0.6,
    "cup_spoon_mayo_honey": 0.3,
    "steak_cutlet50_bbq50": 0.8,
}


def survey(name: str, resolution: str, seconds: float, out: Path, resume: bool) -> dict:
    scene = load_scene(builtin_dir() / "scenes" / f"{name}.{resolution}.json")
    last = scene.frame_start + max(1, round(seconds * scene.fps))
    bake_dir = out / f"{name}.{resolution}"
    Baker(scene, bake_dir, frames=(scene.frame_start, last), resume=resume, overwrite=not resume).run()
    records = (read_manifest(bake_dir) or {}).get("frames") or {}
    walls = [float(r.get("wall_s", 0.0)) for r in records.values() if isinstance(r, dict)]
    d = _core.read_points(str(frame_path(bake_dir, "particles", last)))
    pts = d.positions
    s = scene.surfacing
    spacing = s.particle_spacing
    # surfaced again here with the scene's settings, so that the figures are this build's even on a resumed bake
    with tempfile.TemporaryDirectory(prefix="saucepan-survey-") as tmp:
        surf = Path(tmp) / "surface.vdb"
        _core.write_surface(str(surf), pts, d.velocities, d.mixture, d.labels, s.voxel_size, spacing,
                            s.smoothing_radius, half_width=s.half_width, keep_volume=s.keep_volume)
        dev = _core.normal_deviation(str(surf), "surface", 0.001)
    a = arrangement_of_points(pts, spacing, last)
    return {"scene": name, "resolution": resolution, "frame": last, "time_s": (last - scene.frame_start) / scene.fps,
            "particles": len(pts), "s_per_frame": sum(walls) / max(1, len(walls)), "median_deg": dev.median, "p90_deg": dev.p90,
            "volume_ratio": dev.volume / (len(pts) * spacing ** 3), "nn_median": a.nn_median, "nn_p05": a.nn_p05,
            "gap_max": a.gap_max, "gap_p999": a.gap_p999, "gap_over_1": a.gap_over_1}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/survey")
    ap.add_argument("--scenes", nargs="*", default=list(SCENES))
    ap.add_argument("--resolutions", nargs="*", default=["preview", "paper"])
    ap.add_argument("--seconds", type=float, default=None, help="scene time to bake [s] (default: per scene)")
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args()
    out = Path(args.out)
    print(f"{'scene':<26} {'res':<7} {'frame':>5} {'t [s]':>5} {'particles':>9} {'s/frame':>7} "
          f"{'normals [deg]':>13} {'vol':>5} {'NN med/p5':>10} {'gap max/p99.9':>13} {'>1 sp':>6}", flush=True)
    for res in args.resolutions:
        for name in args.scenes:
            r = survey(name, res, args.seconds or SCENES.get(name, 0.6), out, args.resume)
            print(f"{r['scene']:<26} {r['resolution']:<7} {r['frame']:>5} {r['time_s']:>5.2f} {r['particles']:>9,} "
                  f"{r['s_per_frame']:>7.2f} {r['median_deg']:>6.1f}/{r['p90_deg']:<6.1f} {r['volume_ratio']:>5.2f} "
                  f"{r['nn_median']:>5.2f}/{r['nn_p05']:<4.2f} {r['gap_max']:>6.2f}/{r['gap_p999']:<6.2f} "
                  f"{100 * r['gap_over_1']:>5.2f}%", flush=True)


if __name__ == "__main__":
    main()
