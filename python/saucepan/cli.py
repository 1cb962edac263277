"""The ``saucepan`` command line.

Bad input exits with status 2 and one line naming what is wrong (``saucepan: error: ...``), never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Sequence

from . import __version__
from .blending import DEFAULT_MODEL, MODEL_HELP, blend, get_model, parse_mixture
from .errors import USER_ERRORS, InputError
from .schema import MAX_CONSTITUENTS, check_output_file, whole_number
from .materials import Material
from .presets import load_library, save_user_preset, user_dirs


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2
        raise InputError(f"{self.prog}: {message}")


def _library(args):
    lib = load_library(args.presets or ())
    for w in lib.warnings:
        print(f"saucepan: warning: {w}", file=sys.stderr)
    return lib


def _mixture(args):
    lib = _library(args)
    pairs = parse_mixture(args.mixture)
    mats = [lib.resolve(label) for label, _ in pairs]
    if len(mats) > MAX_CONSTITUENTS:
        raise InputError(f"blend: at most {MAX_CONSTITUENTS} constituents (as in a scene), got {len(mats)}")
    for i, m in enumerate(mats):
        j = next(j for j, o in enumerate(mats) if o.label == m.label)
        if j != i:  # e.g. Ho=1 honey=1: one preset by its label and by its name
            raise InputError(f"blend: {pairs[j][0]} and {pairs[i][0]} are the same preset '{m.label}' ({m.name}); "
                             "give each constituent once")
    return mats, [w for _, w in pairs]


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2))


def cmd_presets_list(args) -> int:
    lib = _library(args)
    if args.json:
        _print_json([{k: v for k, v in m.summary().items()} | {"path": m.path} for m in lib])
        return 0
    print(f"{'label':7} {'name':28} {'h [-]':>7} {'eta [Pa s^h]':>13} {'sigma_y [Pa]':>13} {'rho [kg/m3]':>11}")
    for m in lib:
        print(f"{m.label:7} {m.name[:28]:28} {m.h:7.3f} {m.eta:13.4g} {m.sigma_y:13.4g} {m.density:11.0f}")
    return 0


def cmd_presets_show(args) -> int:
    m = _library(args).resolve(args.label)
    d = m.summary() | {"path": m.path}
    if args.json:
        _print_json(d)
    else:
        for k, v in d.items():
            print(f"{k:20} {v}")
    return 0


def cmd_presets_dirs(args) -> int:
    for d in user_dirs(args.presets or ()):
        print(d)
    return 0


def cmd_models(args) -> int:
    if args.json:
        _print_json([{"name": n, "description": t} for n, t in MODEL_HELP.items()])
    else:
        for n, t in MODEL_HELP.items():
            print(f"{n:15} {t}")
    return 0


def _blend_text(b) -> str:
    mix = ", ".join(f"{m.label} {100 * a:.4g}%" for m, a in b.constituents)
    return (f"{b.model} blend of {mix}:\n"
            f"  h       = {b.h:.6g} [-]\n  eta     = {b.eta:.6g} [Pa s^h]\n  sigma_y = {b.sigma_y:.6g} [Pa]\n"
            f"  density = {b.density:.6g} [kg/m^3]")


def cmd_blend(args) -> int:
    mats, weights = _mixture(args)
    b = blend(mats, weights, args.model or DEFAULT_MODEL)
    if args.json:
        _print_json(b.to_json())
    else:
        print(_blend_text(b))
    return 0


def cmd_fit(args) -> int:
    from .fitting import fit_file

    f = fit_file(args.file)
    out = f.to_json()
    if args.save_preset:
        label = args.save_preset
        m = Material(
            label=label, name=args.name or label, h=f.h, eta=f.eta, sigma_y=f.sigma_y, density=args.density,
            color=args.color, source=f"saucepan fit of {Path(args.file).name} (eq. 2, relative least squares)",
            density_source="given with --density" if args.density_given else "default 1000 kg/m^3 (not measured)",
            density_from_paper=False, notes=f"rms relative error {out['rms_relative_error']:.3g}",
        )
        from .presets import PRESET_SCHEMA, material_to_json
        from .schema import validate

        validate(material_to_json(m), PRESET_SCHEMA, f"--save-preset {label}")
        path = save_user_preset(m, args.presets[0] if args.presets else None, replace=args.replace)
        out["saved_preset"] = str(path)
    if args.json:
        _print_json(out)
    else:
        print(f"h       = {f.h:.6g} [-]\neta     = {f.eta:.6g} [Pa s^h]\nsigma_y = {f.sigma_y:.6g} [Pa]")
        print(f"rms relative error {out['rms_relative_error']:.3%}, max {out['max_abs_relative_error']:.3%}")
        print(f"{'rate [1/s]':>12} {'stress [Pa]':>12} {'fitted [Pa]':>12} {'rel. error':>10}")
        for p in out["points"]:
            print(f"{p['rate']:12.4g} {p['stress']:12.4g} {p['fitted']:12.4g} {p['relative_error']:10.2%}")
        if "saved_preset" in out:
            print(f"saved preset {args.save_preset}: {out['saved_preset']}")
    return 0


def cmd_plot(args) -> int:
    from .plotting import plot_flow_curves

    mats, weights = _mixture(args)
    models = args.model or [DEFAULT_MODEL]
    blends = [blend(mats, weights, mo) for mo in models] if len(mats) > 1 else []
    path = plot_flow_curves(mats, blends, args.out)
    print(f"wrote {path}")
    return 0


def _rates(text: str) -> list[float]:
    try:
        rates = [float(r) for r in text.split(",") if r.strip()]
    except ValueError:
        raise InputError(f"--rates: must be numbers separated by commas [1/s], got '{text}'") from None
    if not rates:
        raise InputError("--rates: give at least one shear rate [1/s]")
    for r in rates:
        if not (r > 0) or r == float("inf"):
            raise InputError(f"--rates: every rate must be a number > 0 [1/s], got {r:g}")
    return rates


def cmd_rheometer(args) -> int:
    from .rheometer import measure

    mats, weights = _mixture(args)
    readings = measure(mats, weights, _rates(args.rates), model=args.model or DEFAULT_MODEL,
                       calibration=args.calibration, threads=args.threads, integrator=args.integrator)
    if args.json:
        _print_json([r.to_json() for r in readings])
    else:
        print(f"{'rate [1/s]':>10} {'stress [Pa]':>12} {'sigma_Y+eta*rate^h [Pa]':>24} {'error':>7}")
        for r in readings:
            print(f"{r.rate:10.4g} {r.stress:12.5g} {r.expected:24.5g} {r.stress / r.expected - 1:7.2%}")
    return 0


def cmd_demo(args) -> int:
    """The main job until a bake exists: blend honey and mayo 50:50 and plot the flow curves."""
    from .plotting import plot_flow_curves

    lib = _library(args)
    mats = [lib.resolve("Ho_b"), lib.resolve("My_b")]
    blends = [blend(mats, [0.5, 0.5], mo) for mo in ("nonlinear", "linear")]
    for b in blends:
        print(_blend_text(b))
    rate = 22.0  # [1/s], where the constituents' stresses coincide (Fig. 4a)
    print(f"stress at {rate:g} 1/s [Pa]: " + ", ".join(
        [f"{m.label} {float(m.stress(rate)):.4g}" for m in mats] + [f"{b.model} blend {float(b.stress(rate)):.4g}"
                                                                   for b in blends]))
    out = Path(args.out) / "flow_curves.png"
    plot_flow_curves(mats, blends, out, title="Honey (Ho_b) and mayo (My_b), 50:50")
    print(f"wrote {out}")
    return 0


def _duration(seconds: float) -> str:
    if not seconds == seconds or seconds == float("inf"):  # nan
        return "?"
    seconds = int(round(seconds))
    return f"{seconds // 3600}h{seconds // 60 % 60:02d}m" if seconds >= 3600 else \
        f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


class _ProgressPrinter:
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
            parts.append(f"ETA {_duration(p.eta_s)}")
            self.stream.write("\r" + " | ".join(parts) + "\033[K")
            self.dirty = True
        elif r:
            self.stream.write(f"frame {p.frame} ({p.frames_done}/{p.frames_total}): {r.particles} particles, "
                              f"{r.substeps} substeps, sim {r.sim_s:.2f} s, surfacing {r.surfacing_s:.2f} s, "
                              f"writing {r.write_s:.2f} s, ETA {_duration(p.eta_s)}\n")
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


def _bake_summary(result) -> str:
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


def cmd_bake(args) -> int:
    from .bake import (STOP_SECONDS, BakeCancelled, Baker, JsonLines, end_process_now, interrupt_on_terminate,
                       parse_frames, restore_signals)

    events = JsonLines(args.progress_json) if args.progress_json is not None else None
    printer = _ProgressPrinter()
    previous = interrupt_on_terminate()  # SIGTERM stops as Ctrl-C does from here on, while the scene is read too
    try:
        try:
            frames = parse_frames(args.frames) if args.frames else None
            if args.preview:
                check_output_file(args.preview, "--preview", (".png",))  # before the bake, not after it
            baker = Baker(args.scene, args.out, frames=frames, resume=args.resume, overwrite=args.overwrite,
                          threads=args.threads, library=_library(args), progress=printer, log=printer.log,
                          events=events, force=args.force, stop_seconds=STOP_SECONDS)
        except USER_ERRORS as e:  # the bake never started: the JSON reader hears why too
            if events:
                events({"event": "error", "message": str(e), "cancelled": False})
            raise
        try:
            result = baker.run()
        except BakeCancelled as e:
            printer.end()
            print(f"saucepan: {e}", file=sys.stderr)
            if baker.abandoned:  # a step that cannot stop in time still runs: it must not outlive the bake
                if events:
                    events.close()
                end_process_now(130)
            return 130
        finally:
            printer.end()
    finally:
        restore_signals(previous)
        if events:
            events.close()
    print(_bake_summary(result))
    if args.preview:
        from .preview import contact_sheet

        print(f"contact sheet: {contact_sheet(result.out, args.preview, flag='--preview')}")
    return 0


def cmd_preview(args) -> int:
    from .preview import contact_sheet

    path = contact_sheet(args.bake, args.out, columns=args.columns, count=args.count)
    print(f"wrote {path}")
    return 0


def _render_summary(r, samples: int, resolution) -> str:
    per = sum(r.frame_seconds) / len(r.frame_seconds) if r.frame_seconds else float("nan")
    return (f"rendered {len(r.frames)} frame(s) with Blender {r.version} (Cycles on the CPU, {resolution[0]}x"
            f"{resolution[1]} px, {samples} samples, denoiser: {r.denoiser}) in {_duration(r.seconds)}, "
            f"{per:.1f} s a frame")


def cmd_render(args) -> int:
    from .render import MAX_SAMPLES, parse_frame_list, parse_resolution, render_bake

    frames = parse_frame_list(args.frames) if args.frames is not None else None
    samples = whole_number(args.samples, "--samples", 1, MAX_SAMPLES, "samples per pixel")
    threads = whole_number(args.threads, "--threads", 1, 4096, "threads") if args.threads is not None else None
    resolution = parse_resolution(args.resolution)
    r = render_bake(args.bake, frames=frames, out=args.out, blender=args.blender, samples=samples,
                    resolution=resolution, transparent=args.transparent, threads=threads,
                    log=lambda text: print(text, file=sys.stderr, flush=True))
    print(_render_summary(r, samples, resolution))
    if r.sheet is not None:
        print(f"frames: {r.images[0].parent.resolve()}/frame_####.png")
        print(f"contact sheet: {r.sheet.resolve()}")
    else:
        print(f"wrote {r.images[0]}")
    return 0


def cmd_measure_front(args) -> int:
    from .measure import measure_front, parse_vector

    direction = parse_vector(args.direction, "--direction") if args.direction is not None else None
    origin = parse_vector(args.origin, "--origin") if args.origin is not None else None
    axis, rows = measure_front(args.bake, direction, origin)
    if args.json:
        _print_json({"bake": str(args.bake), "origin_m": axis.origin.tolist(), "direction": axis.direction.tolist(),
                     "axis": axis.why,
                     "frames": [{"frame": f, "time_s": t, "front_m": fr if fr == fr else None} for f, t, fr in rows]})
        return 0
    o, d = axis.origin, axis.direction
    print(f"front along ({d[0]:.4g}, {d[1]:.4g}, {d[2]:.4g}) from ({1e3 * o[0]:.4g}, {1e3 * o[1]:.4g}, "
          f"{1e3 * o[2]:.4g}) mm: {axis.why}")
    print(f"{'frame':>6} {'t [s]':>7} {'front [mm]':>11}")
    for f, t, fr in rows:
        print(f"{f:6d} {t:7.3f} {1e3 * fr:11.2f}" if fr == fr else f"{f:6d} {t:7.3f} {'-':>11}")
    return 0


def cmd_measure_arrangement(args) -> int:
    from dataclasses import asdict

    from .bake import parse_frames
    from .measure import arrangement

    frames = None
    if args.frames:
        a, b = parse_frames(args.frames)
        frames = range(a, b + 1)
    rows = arrangement(args.bake, frames)
    if args.json:
        _print_json({"bake": str(args.bake), "unit": "particle spacings (cell_size / 2)",
                     "frames": [asdict(r) for r in rows]})
        return 0
    print("distances in particle spacings (cell_size / 2): a lattice has nearest neighbours at 1.0 and its widest "
          "gap at 0.87; uniform random points have a median nearest neighbour of 0.55")
    print(f"{'frame':>6} {'particles':>10} {'NN median':>10} {'NN p5':>6} {'NN p95':>6} {'gap max':>8} "
          f"{'gap p99.9':>9} {'region > 1':>10}")
    for r in rows:
        print(f"{r.frame:6d} {r.particles:10,d} {r.nn_median:10.2f} {r.nn_p05:6.2f} {r.nn_p95:6.2f} "
              f"{r.gap_max:8.2f} {r.gap_p999:9.2f} {100 * r.gap_over_1:9.2f}%")
    return 0


def cmd_scene_check(args) -> int:
    from .scene import check_scene, load_scene

    for path in args.scenes:
        info = check_scene(load_scene(path), _library(args))
        if args.json:
            _print_json(info | {"path": str(path)})
        else:
            print(f"{path}: ok: '{info['name']}', {info['particles']:,} particles at the start, "
                  f"frames {info['frames'][0]}-{info['frames'][1]} at {info['fps']:g} fps "
                  f"({info['seconds']:g} s), materials {', '.join(info['materials'])}")
    return 0


def cmd_main(args) -> int:
    """The main job: bake the default scene (preview resolution), draw its contact sheet and render it."""
    from .bake import STOP_SECONDS, BakeCancelled, Baker, end_process_now, read_manifest
    from .presets import builtin_dir
    from .preview import contact_sheet
    from .scene import load_scene

    scene = load_scene(builtin_dir() / "scenes" / DEFAULT_SCENE)
    out = Path(args.out)
    try:
        old = read_manifest(out) if out.is_dir() else None
    except InputError:
        old = None
    # out/main is the main job's own folder: a bake of an older default scene there is replaced, not refused
    stale = old is not None and old.get("scene", {}).get("sha256") != scene.digest()
    printer = _ProgressPrinter()
    printer.log(f"baking {DEFAULT_SCENE} into {out}")
    baker = Baker(scene, out, resume=not stale, overwrite=stale, threads=args.threads, library=_library(args),
                  progress=printer, log=printer.log, stop_seconds=STOP_SECONDS)
    try:
        result = baker.run()
    except BakeCancelled as e:  # as saucepan bake: 130, and a step that cannot stop in time ends with the process
        printer.end()
        print(f"saucepan: {e}", file=sys.stderr)
        if baker.abandoned:
            end_process_now(130)
        return 130
    finally:
        printer.end()
    print(_bake_summary(result))
    print(_front_summary(out))
    sheet = contact_sheet(out, out / "contact_sheet.png")
    print(f"cache: {out.resolve()}")
    print(f"contact sheet: {sheet.resolve()}")
    return _main_render(out, args.blender, printer)


MAIN_RENDER = {"samples": 32, "resolution": (640, 480), "count": 6}  # saucepan main's render: about 2 minutes


def _main_render(out: Path, blender: str | None, printer) -> int:
    """The main job's last step: render the bake (saucepan render's default frames). Without a Blender the bake
    still stands: say why there is no render and succeed; a Blender that fails is an error."""
    from .blender import find_blender
    from .render import render_bake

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
    if r.reused:
        print(f"render: up to date, not rendered again: the bake's surfaces and the render's settings are those of "
              f"the last render ({len(r.frames)} frame(s), Blender {r.version})")
    else:
        print(_render_summary(r, MAIN_RENDER["samples"], MAIN_RENDER["resolution"]))
    print(f"render: {r.sheet.resolve()}")
    return 0


DEFAULT_SCENE = "nozzle_honey50_mayo50.preview.json"


def _front_summary(out: Path) -> str:
    """How far the sauce of a nozzle bake flowed: its front at the last frame (``saucepan measure front``)."""
    from .measure import measure_front

    try:
        axis, rows = measure_front(out)
    except InputError as e:  # e.g. a scene without a plate: the bake itself is fine
        return f"front: not measured ({e})"
    f, t, fr = rows[-1]
    d = axis.direction
    return (f"front at frame {f} (t = {t:.2f} s): {1e3 * fr:.1f} mm down the plate from under the nozzle, along "
            f"({d[0]:.3g}, {d[1]:.3g}, {d[2]:.3g}); per frame: saucepan measure front {out}")


def cmd_wedge(args) -> int:
    from .wedge import cli_wedge

    return cli_wedge(args, _library(args))


def cmd_blender_install(args) -> int:
    from .blender import install

    info = install(args.blender)
    print(f"installed the Saucepan add-on for {info['blender']}: {info['addon']} (enabled; saucepan "
          f"{info['saucepan_version_in_blender']} imports there)")
    return 0


def cmd_blender_extension(args) -> int:
    from .blender import build_extension

    out = build_extension(args.out, args.wheels, log=lambda text: print(f"saucepan: {text}", file=sys.stderr))
    print(f"wrote {out} (Blender 4.2+: Preferences > Get Extensions > Install from Disk)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="saucepan", description="Sauce simulation: presets, blending, fitting, scene bakes to OpenVDB, "
                                              "the Blender add-on.")
    p.add_argument("--version", action="version", version=f"saucepan {__version__}")
    p.add_argument("--presets", metavar="DIR", action="append",
                   help="a folder of user presets (repeatable; also SAUCEPAN_PRESETS)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pr = sub.add_parser("presets", help="list and show sauce presets")
    prs = pr.add_subparsers(dest="presets_command", required=True, parser_class=_Parser)
    pl = prs.add_parser("list", help="list presets")
    pl.add_argument("--json", action="store_true")
    pl.set_defaults(func=cmd_presets_list)
    ps = prs.add_parser("show", help="show one preset")
    ps.add_argument("label")
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=cmd_presets_show)
    pd = prs.add_parser("dirs", help="print the user preset folders searched")
    pd.set_defaults(func=cmd_presets_dirs)

    mo = sub.add_parser("models", help="list blending models")
    mo.add_argument("--json", action="store_true")
    mo.set_defaults(func=cmd_models)

    b = sub.add_parser("blend", help="blend presets: LABEL=WEIGHT ... (mass weights)")
    b.add_argument("mixture", nargs="+", metavar="LABEL=WEIGHT")
    b.add_argument("--model", help=f"blending model (default {DEFAULT_MODEL}; see 'saucepan models')")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_blend)

    f = sub.add_parser("fit", help="fit Herschel-Bulkley parameters to a flow curve CSV (eq. 2)")
    f.add_argument("file")
    f.add_argument("--json", action="store_true")
    f.add_argument("--save-preset", metavar="NAME", help="save the fit as a user preset with this label")
    f.add_argument("--replace", action="store_true",
                   help="let --save-preset use the label of a built-in preset (yours then shadows it)")
    f.add_argument("--name", help="display name of the saved preset")
    f.add_argument("--density", type=float, default=None, help="density of the saved preset [kg/m^3] (default 1000)")
    f.add_argument("--color", default="#c8c8c8", help='display colour of the saved preset, "#RRGGBB"')
    f.set_defaults(func=cmd_fit)

    pl = sub.add_parser("plot", help="plot flow curves of constituents and blends to a PNG")
    pl.add_argument("mixture", nargs="+", metavar="LABEL=WEIGHT")
    pl.add_argument("--model", action="append", help="blending model (repeatable; default nonlinear)")
    pl.add_argument("--out", required=True, help="output .png")
    pl.set_defaults(func=cmd_plot)

    rh = sub.add_parser("rheometer", help="virtual rheometer: planar Couette flow through the MPM solver")
    rh.add_argument("mixture", nargs="+", metavar="LABEL=WEIGHT")
    rh.add_argument("--rates", required=True, help="shear rates [1/s], comma separated, e.g. 2,10,50,100")
    rh.add_argument("--model", help=f"blending model or 'labels' (default {DEFAULT_MODEL})")
    rh.add_argument("--calibration", choices=("measured", "paper"), default="measured",
                    help="measured: rheometer values converted to the 3D model (default); paper: raw values")
    rh.add_argument("--threads", type=int, default=None, help="OpenMP threads (default: all cores)")
    rh.add_argument("--integrator", choices=("projection", "explicit"), default="projection",
                    help="the solver's integrator, a scene's solver.integrator (default projection)")
    rh.add_argument("--json", action="store_true")
    rh.set_defaults(func=cmd_rheometer)

    d = sub.add_parser("demo", help="the blend demo: honey-mayo 50:50, printed and plotted")
    d.add_argument("--out", default="out/demo", help="output folder")
    d.set_defaults(func=cmd_demo)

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

    pv = sub.add_parser("preview", help="draw a contact sheet of a bake (particles coloured by mixture, side view)")
    pv.add_argument("bake", help="a bake folder")
    pv.add_argument("--out", required=True, help="output .png")
    pv.add_argument("--columns", type=int, default=4, help="frames per row (default 4)")
    pv.add_argument("--count", type=int, default=8, help="frames drawn, evenly spread (default 8)")
    pv.set_defaults(func=cmd_preview)

    me = sub.add_parser("measure", help="measurements on a bake, from its files")
    mes = me.add_subparsers(dest="measure_command", required=True, parser_class=_Parser)
    mf = mes.add_parser("front", help="per frame, how far the sauce has come: the farthest point inside the surface "
                                      "(surface_####.vdb) along a direction from an origin")
    mf.add_argument("bake", help="a bake folder")
    mf.add_argument("--direction", metavar="X,Y,Z", help="direction to measure along (normalised; default: downhill "
                                                          "on the scene's first plane collider)")
    mf.add_argument("--origin", metavar="X,Y,Z", help="origin [m] (default: the point on that plane under the first "
                                                       "emitter)")
    mf.add_argument("--json", action="store_true", help="print JSON (SI: front_m in metres)")
    mf.set_defaults(func=cmd_measure_front)
    ma = mes.add_parser("arrangement", help="per frame, how the particles lie: nearest-neighbour distances and the "
                                            "largest gaps in the sauce, in particle spacings")
    ma.add_argument("bake", help="a bake folder (with particles_####.vdb)")
    ma.add_argument("--frames", metavar="A:B", help="only these frames (inclusive)")
    ma.add_argument("--json", action="store_true", help="print JSON")
    ma.set_defaults(func=cmd_measure_arrangement)

    wg = sub.add_parser("wedge", help="bake a series of variants of a scene on Dask distributed (local cores or a "
                                      "cluster), resumable; or a wedge's status or comparison (docs/wedge.md)",
                        description="saucepan wedge SCENE --vary PATH=V1,V2,... [--vary ...] [--zip] --out DIR, or "
                                    "saucepan wedge WEDGE.json --out DIR: bake every variant into DIR/NNN_<slug>/ "
                                    "with saucepan bake. saucepan wedge status DIR, saucepan wedge compare DIR.")
    wg.add_argument("what", metavar="SCENE|WEDGE.json|status|compare",
                    help="a scene file to vary, a wedge file (saucepan.wedge/1), or status / compare with DIR")
    wg.add_argument("folder", nargs="?", metavar="DIR", help="the wedge folder, after status or compare")
    wg.add_argument("--vary", action="append", metavar="PATH=V1,V2,...",
                    help="a field path of the scene (emitters[0].mixture.Ho, blending, domain.cell_size) and its "
                         "values (JSON, or plain words); repeat it: the lists multiply, or pair up with --zip")
    wg.add_argument("--zip", action="store_true", help="pair the --vary lists up (same lengths) instead of "
                                                        "multiplying them")
    wg.add_argument("--out", metavar="DIR", help="the wedge folder: variants/, one bake folder per variant, "
                                                 "wedge.json, compare/")
    wg.add_argument("--frames", metavar="A:B", help="bake frames A to B of every variant (default: each scene's "
                                                    "range); with compare, the frames of the sheet: 1,50,100:110")
    wg.add_argument("--scheduler", default="local", metavar="local|tcp://HOST:PORT",
                    help="local: an embedded Dask LocalCluster (default); or a running dask scheduler's address")
    wg.add_argument("--workers", metavar="N", help="workers of the local cluster, each baking one variant at a time "
                                                  "(default: one per core)")
    wg.add_argument("--threads-per-bake", metavar="M", help="OpenMP threads of each bake (default: local, the cores "
                                                           "over the workers; a cluster, each worker's --nthreads)")
    wg.add_argument("--resume", action="store_true", help="skip finished variants, resume the others from their "
                                                         "checkpoints")
    wg.add_argument("--overwrite", action="store_true", help="replace the wedge (of this or another spec) in --out")
    wg.add_argument("--max-variants", metavar="N", help="allow more than 1000 variants")
    wg.add_argument("--no-compare", action="store_true", help="do not draw the comparison at the end")
    wg.add_argument("--direction", metavar="X,Y,Z", help="compare: the fronts' direction (default: downhill on "
                                                        "each scene's first plane collider)")
    wg.add_argument("--origin", metavar="X,Y,Z", help="compare: the fronts' origin [m] (default: under the first "
                                                     "emitter)")
    wg.add_argument("--json", action="store_true", help="print wedge.json (a run, status) or the fronts (compare)")
    wg.set_defaults(func=cmd_wedge)

    sc = sub.add_parser("scene", help="scene files")
    scs = sc.add_subparsers(dest="scene_command", required=True, parser_class=_Parser)
    ck = scs.add_parser("check", help="validate scene files (build them, run nothing)")
    ck.add_argument("scenes", nargs="+", metavar="SCENE")
    ck.add_argument("--json", action="store_true")
    ck.set_defaults(func=cmd_scene_check)

    bl = sub.add_parser("blender", help="the Blender add-on: install it, or package it as an extension")
    bls = bl.add_subparsers(dest="blender_command", required=True, parser_class=_Parser)
    bi = bls.add_parser("install", help="install and enable the add-on for a Blender (honours BLENDER_USER_SCRIPTS)")
    bi.add_argument("--blender", help="the Blender program (default: blender on PATH, or $BLENDER)")
    bi.set_defaults(func=cmd_blender_install)
    be = bls.add_parser("extension", help="build the Blender 4.2+ extension package (.zip), with its own wheels")
    be.add_argument("--out", required=True, help="output .zip, e.g. dist/saucepan-0.1.0-linux_x86_64.zip")
    be.add_argument("--wheels", metavar="DIR", help="a folder of the wheels to carry (default: build them from this "
                                                    "saucepan's source tree, and fetch matplotlib's from PyPI)")
    be.set_defaults(func=cmd_blender_extension)

    mj = sub.add_parser("main", help=f"the main job: bake {DEFAULT_SCENE}, draw its contact sheet and render it")
    mj.add_argument("--out", default="out/main", help="output folder (default out/main)")
    mj.add_argument("--threads", type=int, help="OpenMP threads (default: all cores)")
    mj.add_argument("--blender", help="the Blender that renders the bake at the end (default: $BLENDER, or blender on "
                                      "PATH; without one the job bakes and says why it did not render)")
    mj.set_defaults(func=cmd_main)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "command", None) == "fit":
            args.density_given = args.density is not None
            if args.density is None:
                args.density = 1000.0
        if getattr(args, "model", None):
            for m in (args.model if isinstance(args.model, list) else [args.model]):
                if m != "labels" or args.command != "rheometer":
                    get_model(m)  # validate early, with a message naming the model
        return args.func(args)
    except USER_ERRORS as e:
        print(f"saucepan: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("saucepan: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # not bad input: a bug of ours. One line, and the traceback in a log to report
        log = _write_crash_log(argv)
        where = f"; the details are in {log}" if log else ""
        print(f"saucepan: internal error: {type(e).__name__}: {e}. This is a bug in saucepan, not in your input: "
              f"please report it{' with that file' if log else ''}{where}", file=sys.stderr)
        return 70  # EX_SOFTWARE


def _write_crash_log(argv) -> str | None:
    """The traceback of the exception being handled, with the command and versions, in a file of its own."""
    import tempfile
    import time
    import traceback

    from . import __version__

    try:
        folder = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "saucepan"
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir())
    path = folder / f"crash-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
    try:
        path.write_text(f"saucepan {__version__}, Python {sys.version.split()[0]}\ncommand: "
                        f"{' '.join(map(str, sys.argv[:1] + list(argv if argv is not None else sys.argv[1:])))}\n\n"
                        f"{traceback.format_exc()}", encoding="utf-8")
    except OSError:
        return None
    return str(path)


if __name__ == "__main__":
    sys.exit(main())
