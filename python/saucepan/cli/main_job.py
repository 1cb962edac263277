"""``saucepan main``: the main job. Bake the default scene (honey-mayo 50:50 from the nozzle, preview resolution),
measure its front, draw its contact sheet and render it in Blender."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from .args import library
from .bake import ProgressPrinter, bake_summary, run_baker
from .render import render_summary

DEFAULT_SCENE = "nozzle_honey50_mayo50.preview.json"
MAIN_RENDER = {"samples": 32, "resolution": (640, 480), "count": 6}  # saucepan main's render: about 2 minutes


def cmd_main(args) -> int:
    """The main job: bake the default scene (preview resolution), draw its contact sheet and render it."""
    from ..bake import STOP_SECONDS, Baker, read_manifest
    from ..blender import find_blender
    from ..presets import builtin_dir
    from ..preview import contact_sheet
    from ..render.record import check_render_folder
    from ..scene import load_scene

    scene = load_scene(builtin_dir() / "scenes" / DEFAULT_SCENE)
    out = Path(args.out)
    try:
        old = read_manifest(out) if out.is_dir() else None
    except (InputError, OSError):  # not one of ours, or no path a folder can have: the folder's check says which
        old = None
    # out/main is the main job's own folder: a bake of an older default scene there is replaced, not refused
    stale = old is not None and old.get("scene", {}).get("sha256") != scene.digest()
    printer = ProgressPrinter()
    baker = Baker(scene, out, resume=not stale, overwrite=stale, threads=args.threads, library=library(args),
                  progress=printer, log=printer.log, stop_seconds=STOP_SECONDS)  # --threads: refused here
    # every refusal before the first line (a refusal is the only line) and the minutes of baking: --out, and a
    # --blender given (a Blender that is not there at all still bakes, and says why it did not render)
    baker.check_folder()
    if args.blender is not None:
        find_blender(args.blender)
    check_render_folder(out / "render")  # a user's frame_0001.png there: refused now, not after the bake
    printer.log(f"baking {DEFAULT_SCENE} into {out}")
    result, stopped = run_baker(baker, printer)  # as saucepan bake: a stop is 130
    if stopped is not None:
        return stopped
    print(bake_summary(result))
    print(front_summary(out))
    sheet = contact_sheet(out, out / "contact_sheet.png")
    print(f"cache: {out.resolve()}")
    print(f"contact sheet: {sheet.resolve()}")
    return main_render(out, args.blender, printer)


def main_render(out: Path, blender: str | None, printer) -> int:
    """The main job's last step: render the bake (saucepan render's default frames). Without a Blender the bake
    still stands: say why there is no render and succeed; a Blender that fails is an error, a stop is exit status
    130 with one line (Blender ended, the bake and the last render intact)."""
    from ..blender import find_blender
    from ..render import RenderStopped, render_bake

    try:
        find_blender(blender)
    except InputError as e:
        print(f"render: not rendered, the bake above is complete: {e}. Install Blender 3.4+ (Debian: apt-get "
              f"install blender), then: saucepan render {out}")
        return 0
    printer.log(f"rendering {out} with Blender (Cycles, CPU), unless its last render is up to date")
    try:
        r = render_bake(out, out=out / "render", blender=blender, samples=MAIN_RENDER["samples"],
                        resolution=MAIN_RENDER["resolution"], count=MAIN_RENDER["count"], log=printer.log,
                        reuse=True)
    except InputError as e:
        print(f"saucepan: error: render: {e}; the bake above is complete", file=sys.stderr)
        return 1
    except RenderStopped as e:
        print(f"saucepan: {e}; the bake above is complete", file=sys.stderr)
        return 130
    if r.reused:
        print(f"render: up to date, not rendered again: the bake's surfaces and the render's settings are those of "
              f"the last render ({len(r.frames)} frame(s), Blender {r.version})")
    else:
        print(render_summary(r, MAIN_RENDER["samples"], MAIN_RENDER["resolution"]))
    print(f"render: {r.sheet.resolve()}")
    return 0


def front_summary(out: Path) -> str:
    """How far the sauce of a nozzle bake flowed: its front at the last frame (``saucepan measure front``)."""
    from ..measure import measure_front

    try:
        axis, rows = measure_front(out)
    except InputError as e:  # e.g. a scene without a plate: the bake itself is fine
        return f"front: not measured ({e})"
    f, t, fr = rows[-1]
    d = axis.direction
    return (f"front at frame {f} (t = {t:.2f} s): {1e3 * fr:.1f} mm down the plate from under the nozzle, along "
            f"({d[0]:.3g}, {d[1]:.3g}, {d[2]:.3g}); per frame: saucepan measure front {out}")


def add_parser(sub) -> None:
    mj = sub.add_parser("main", help=f"the main job: bake {DEFAULT_SCENE}, draw its contact sheet and render it")
    mj.add_argument("--out", default="out/main", help="output folder (default out/main)")
    mj.add_argument("--threads", type=int, help="OpenMP threads (default: all cores)")
    mj.add_argument("--blender", help="the Blender that renders the bake at the end (default: $BLENDER, or blender on "
                                      "PATH; without one the job bakes and says why it did not render; one "
                                      "given that is no program is refused before the bake)")
    mj.set_defaults(func=cmd_main)
