"""``saucepan render``: a bake's surface rendered in Blender with Cycles on the CPU, headless (docs/render.md)."""

from __future__ import annotations

import sys

from .args import duration_text, parse_frame_list, parse_resolution, whole_number


def render_summary(r, samples: int, resolution) -> str:
    per = sum(r.frame_seconds) / len(r.frame_seconds) if r.frame_seconds else float("nan")
    return (f"rendered {len(r.frames)} frame(s) with Blender {r.version} (Cycles on the CPU, {resolution[0]}x"
            f"{resolution[1]} px, {samples} samples, denoiser: {r.denoiser}) in {duration_text(r.seconds)}, "
            f"{per:.1f} s a frame")


def cmd_render(args) -> int:
    """A stop (SIGINT, SIGTERM) ends Blender and is one line and exit status 130 (render_bake.RenderStopped)."""
    from ..render import MAX_SAMPLES, RenderStopped, render_bake

    frames = parse_frame_list(args.frames) if args.frames is not None else None
    samples = whole_number(args.samples, "--samples", 1, MAX_SAMPLES, "samples per pixel")
    threads = whole_number(args.threads, "--threads", 1, 4096, "threads") if args.threads is not None else None
    resolution = parse_resolution(args.resolution)
    try:
        r = render_bake(args.bake, frames=frames, out=args.out, blender=args.blender, samples=samples,
                        resolution=resolution, transparent=args.transparent, threads=threads,
                        log=lambda text: print(text, file=sys.stderr, flush=True))
    except RenderStopped as e:
        print(f"saucepan: {e}", file=sys.stderr)
        return 130
    print(render_summary(r, samples, resolution))
    if r.sheet is not None:
        print(f"frames: {r.images[0].parent.resolve()}/frame_####.png")
        print(f"contact sheet: {r.sheet.resolve()}")
    else:
        print(f"wrote {r.images[0]}")
    return 0


def add_parser(sub) -> None:
    rn = sub.add_parser("render", help="render a bake's surface in Blender with Cycles on the CPU, headless: one PNG "
                                       "per frame and a contact sheet (docs/render.md)")
    rn.add_argument("bake", help="a bake folder (bake.json, surface_####.vdb)")
    rn.add_argument("--frames", metavar="LIST", help="frames to render: A, A:B (inclusive) or several separated by "
                                                   "commas, e.g. 1,50,100:110 (default: 6 evenly spread, the last "
                                                   "included)")
    rn.add_argument("--out", metavar="DIR|PNG", help="a folder for frame_####.png and contact_sheet.png (default: "
                                                     "DIR/render), or a .png for a single frame")
    rn.add_argument("--blender", help="the Blender program, 3.4 or newer, or a Python with Blender as the bpy module "
                                      "(default: $BLENDER, or blender on PATH)")
    rn.add_argument("--samples", default="32", help="Cycles samples per pixel (default 32)")
    rn.add_argument("--resolution", metavar="WxH", default="640x480", help="image size in pixels (default 640x480)")
    rn.add_argument("--transparent", action="store_true",
                    help="transparent background (RGBA: the alpha is the sauce; the ground and plates are held out)")
    rn.add_argument("--threads", help="CPU threads for Cycles (default: all cores)")
    rn.set_defaults(func=cmd_render)
