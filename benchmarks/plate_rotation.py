"""Does the flow depend on how the plate lies on the grid? The default scene with its plate (and nozzle) turned
about the vertical axis through the nozzle by 0, 20 and 45 degrees, the domain enlarged to hold the turned scene.

    .venv/bin/python benchmarks/plate_rotation.py [--scene PATH] [--angles 0,20,45] [--time 2.0] [--threads N]
                                                  [--set FIELD=VALUE ...] [--keep DIR]

Each variant is an ordinary scene file baked by ``saucepan bake`` (only its last frame written), and its front
measured by ``saucepan measure front`` along the turned plate's own downhill axis (saucepan.measure.scene_axis).
The grid stays where it was (the domain grows by whole cells from the same origin), so a turned plate cuts the
cells and nodes along other lines: a staircase of sticky nodes at 20 and 45 degrees where at 0 degrees it is a
row of them. It prints each front [mm] and its ratio to the 0-degree one. ``--set`` sets solver fields of every
variant (e.g. ``--set integrator=explicit --set moduli_scale=0.1`` for the explicit path). Issue 29's acceptance
asks the fronts at 2 s to agree within 3%; docs/solver.md quotes the figures.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "presets" / "scenes" / "nozzle_honey50_mayo50.preview.json"
SAUCEPAN = ROOT / ".venv" / "bin" / "saucepan"


def _turn_z(v, phi, about=(0.0, 0.0)):
    """@a v (x, y, z) turned by @a phi [rad] about the vertical axis through (@a about x, y)."""
    x, y = v[0] - about[0], v[1] - about[1]
    c, s = math.cos(phi), math.sin(phi)
    return [round(about[0] + c * x - s * y, 9), round(about[1] + s * x + c * y, 9), v[2]]


def turned(data: dict, degrees: float) -> dict:
    """The scene @a data with every emitter and plane collider turned by @a degrees about the vertical axis through
    the first emitter's centre, in a domain grown by whole cells (from the same origin) to hold the turned box."""
    d = copy.deepcopy(data)
    phi = math.radians(degrees)
    about = d["emitters"][0]["center"][:2]
    for e in d["emitters"]:
        e["center"] = _turn_z(e["center"], phi, about)
        e["direction"] = _turn_z(e.get("direction", [0, 0, -1]), phi)
    for c in d.get("colliders", []):
        if c["shape"] != "plane":
            raise SystemExit("plate_rotation: only plane colliders are turned")
        c["point"] = _turn_z(c["point"], phi, about)
        c["normal"] = _turn_z(c["normal"], phi)
    dom = d["domain"]
    lo, hi, dx = dom["min"], dom["max"], dom["cell_size"]
    corners = [_turn_z([x, y, 0.0], phi, about) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]
    for a in range(2):
        lo_a = min(p[a] for p in corners)
        hi_a = max(p[a] for p in corners)
        dom["min"][a] = round(lo[a] + math.floor((lo_a - lo[a]) / dx + 1e-9) * dx, 9)
        dom["max"][a] = round(lo[a] + math.ceil((hi_a - lo[a]) / dx - 1e-9) * dx, 9)
    d["name"] = f"{d.get('name', 'scene')}, plate turned {degrees:g} degrees"
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(DEFAULT))
    ap.add_argument("--angles", default="0,20,45", help="degrees about the vertical axis (default 0,20,45)")
    ap.add_argument("--time", type=float, default=2.0, help="the time of the fronts [s] (default 2)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="a solver field of every run")
    ap.add_argument("--keep", default=None, help="bake into this folder (default: a temporary one)")
    a = ap.parse_args(argv)
    from bench_integrators import solver_fields  # this folder is on the path of the script run

    data = json.loads(Path(a.scene).read_text())
    data.setdefault("solver", {}).update(solver_fields(a.set))
    fps = data["time"]["fps"]
    frame = data["time"]["frame_start"] + round(a.time * fps)
    data["time"]["frame_end"] = frame
    root = Path(a.keep or tempfile.mkdtemp(prefix="plate_rotation_"))
    root.mkdir(parents=True, exist_ok=True)
    print(f"{Path(a.scene).name} at t = {a.time:g} s (frame {frame}), solver {data.get('solver', {})}")
    fronts = {}
    for deg in (float(x) for x in a.angles.split(",")):
        scene = root / f"turned_{deg:g}.json"
        scene.write_text(json.dumps(turned(data, deg), indent=1) + "\n")
        out = root / f"turned_{deg:g}.bake"
        cmd = [str(SAUCEPAN), "bake", str(scene), "--out", str(out), "--frames", f"{frame}:{frame}", "--overwrite"]
        if a.threads:
            cmd += ["--threads", str(a.threads)]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        r = subprocess.run([str(SAUCEPAN), "measure", "front", str(out), "--json"], check=True,
                           capture_output=True, text=True)
        fronts[deg] = next(float(x["front_m"]) for x in json.loads(r.stdout)["frames"] if x["frame"] == frame)
        dom = json.loads(scene.read_text())["domain"]
        print(f"  {deg:4g} degrees: front {1e3 * fronts[deg]:6.2f} mm, {fronts[deg] / fronts[min(fronts)]:.3f} of "
              f"the first; domain {dom['min']} - {dom['max']} m; bake {wall:.0f} s", flush=True)
    spread = (max(fronts.values()) - min(fronts.values())) / min(fronts.values())
    print(f"spread of the fronts: {spread:.1%} of the shortest")
    return 0


if __name__ == "__main__":
    sys.exit(main())
