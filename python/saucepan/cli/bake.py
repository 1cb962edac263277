"""``saucepan bake`` and ``saucepan preview``: a scene into a folder of OpenVDB frames, with a progress bar or log
lines, and a contact sheet of a bake."""

from __future__ import annotations

import os
import sys

from ..errors import USER_ERRORS
from ..schema import check_output_file
from .args import duration_text, library, parse_frames


class ProgressPrinter:
    """A progress bar on a terminal; one log line per frame otherwise (both on stderr). SAUCEPAN_PROGRESS=bar or
    =lines chooses either regardless."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        mode = os.environ.get("SAUCEPAN_PROGRESS", "")
        self.tty = mode == "bar" or (mode != "lines" and self.stream.isatty())
        self.dirty = False

    def __call__(self, p) -> None:
        r = p.record
        if self.tty:
            width = 24
            done = p.frames_done / max(1, p.frames_total)
            bar = "#" * int(done * width) + "-" * (width - int(done * width))
            parts = [f"frame {p.frame}/{p.last} [{bar}] {100 * done:3.0f}%"]
            if r:
                parts += [f"{p.substeps_per_s:,.0f} substeps/s", f"{r.particles:,} particles"]
            parts.append(f"ETA {duration_text(p.eta_s)}")
            self.stream.write("\r" + " | ".join(parts) + "\033[K")
            self.dirty = True
        elif r:
            bounds = r.dt_bounds_text()  # only when a bound other than the wave speed's set a substep
            bounds = f" ({bounds})" if bounds else ""
            self.stream.write(f"frame {p.frame} ({p.frames_done}/{p.frames_total}): {r.particles} particles, "
                              f"{r.substeps} substeps{bounds}, sim {r.sim_s:.2f} s, surfacing {r.surfacing_s:.2f} s, "
                              f"writing {r.write_s:.2f} s, ETA {duration_text(p.eta_s)}\n")
        else:
            self.stream.write(f"frame {p.frame}: simulated (already baked)\n")
        self.stream.flush()

    def end(self) -> None:
        if self.dirty:
            self.stream.write("\n")
            self.stream.flush()
            self.dirty = False

    def log(self, text: str) -> None:
        self.end()
        self.stream.write(text + "\n")
        self.stream.flush()


def bake_summary(result) -> str:
    recs = [result.manifest["frames"][str(f)] for f in result.frames]
    lines = [f"baked {len(result.frames)} frame(s) into {result.out}"]
    if result.skipped:
        lines.append(f"kept {len(result.skipped)} frame(s) baked before")
    if recs:
        tot = {k: sum(r[k] for r in recs) for k in ("sim_s", "surfacing_s", "write_s", "wall_s", "substeps")}
        n = len(recs)
        lines.append(f"per frame: simulation {tot['sim_s'] / n:.3f} s, surfacing {tot['surfacing_s'] / n:.3f} s, "
                     f"writing {tot['write_s'] / n:.3f} s, wall {tot['wall_s'] / n:.3f} s; "
                     f"{tot['substeps'] / n:.1f} substeps; {recs[-1]['particles']:,} particles at the end")
    return "\n".join(lines)


def run_baker(baker, printer, events=None):
    """Run @a baker: (its BakeResult, None), or after a stop (None, 130) with the stop's one line printed; a step
    that cannot stop in time ends with the process (exit status 130), since it must not outlive the bake."""
    from ..bake import BakeCancelled, end_process_now

    try:
        return baker.run(), None
    except BakeCancelled as e:
        printer.end()
        print(f"saucepan: {e}", file=sys.stderr)
        if baker.abandoned or baker.steps.running():  # a step still in the core must not outlive the process
            if events:
                events.close()
            end_process_now(130)
        return None, 130
    finally:
        printer.end()


def cmd_bake(args) -> int:
    from ..bake import STOP_SECONDS, Baker, JsonLines, interrupt_on_terminate, restore_signals

    events = JsonLines(args.progress_json) if args.progress_json is not None else None
    printer = ProgressPrinter()
    previous = interrupt_on_terminate()  # SIGTERM stops as Ctrl-C does from here on, while the scene is read too
    try:
        try:
            frames = parse_frames(args.frames) if args.frames else None
            if args.preview is not None:
                check_output_file(args.preview, "--preview", (".png",))  # before the bake, not after it
            baker = Baker(args.scene, args.out, frames=frames, resume=args.resume, overwrite=args.overwrite,
                          threads=args.threads, library=library(args), progress=printer, log=printer.log,
                          events=events, force=args.force, stop_seconds=STOP_SECONDS)
        except USER_ERRORS as e:  # the bake never started: the JSON reader hears why too
            if events:
                events({"event": "error", "message": str(e), "cancelled": False})
            raise
        result, stopped = run_baker(baker, printer, events)
        if stopped is not None:
            return stopped
    finally:
        restore_signals(previous)
        if events:
            events.close()
    print(bake_summary(result))
    if args.preview is not None:
        from ..preview import contact_sheet

        print(f"contact sheet: {contact_sheet(result.out, args.preview, flag='--preview')}")
    return 0


def cmd_preview(args) -> int:
    from ..preview import contact_sheet

    path = contact_sheet(args.bake, args.out, columns=args.columns, count=args.count)
    print(f"wrote {path}")
    return 0


def add_parser(sub) -> None:
    bk = sub.add_parser("bake", help="bake a scene file into OpenVDB frames (surface_####.vdb, particles_####.vdb)")
    bk.add_argument("scene", help="a scene file (saucepan.scene/1 JSON; see docs/scenes.md)")
    bk.add_argument("--out", help="output folder (default: <scene name>.bake in the current folder)")
    bk.add_argument("--frames", metavar="A:B", help="bake frames A to B, inclusive (default: the scene's range)")
    bk.add_argument("--resume", action="store_true", help="continue a stopped bake from its newest checkpoint")
    bk.add_argument("--overwrite", action="store_true", help="replace a bake (of this or another scene) in --out")
    bk.add_argument("--threads", type=int, help="OpenMP threads (default: the scene's solver.threads, or all cores)")
    bk.add_argument("--force", action="store_true",
                    help="bake even if the estimated peak memory exceeds the memory available")
    bk.add_argument("--preview", metavar="PNG", help="also draw a contact sheet of the bake to this file")
    bk.add_argument("--progress-json", metavar="FD|PATH",
                    help="also write the bake's events as JSON Lines (start, frame, finished, error) to this open "
                         "file descriptor or file, for programs (the Blender add-on reads them)")
    bk.set_defaults(func=cmd_bake)

    pv = sub.add_parser("preview", help="draw a contact sheet of a bake (particles coloured by mixture, side view)")
    pv.add_argument("bake", help="a bake folder")
    pv.add_argument("--out", required=True, help="output .png")
    pv.add_argument("--columns", type=int, default=4, help="frames per row (default 4)")
    pv.add_argument("--count", type=int, default=8, help="frames drawn, evenly spread (default 8)")
    pv.set_defaults(func=cmd_preview)
