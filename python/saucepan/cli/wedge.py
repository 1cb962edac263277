"""``saucepan wedge``: a run (``saucepan wedge SCENE --vary ... --out DIR`` or ``saucepan wedge WEDGE.json --out
DIR``), ``saucepan wedge status DIR`` and ``saucepan wedge compare DIR``. The options are checked here, before
:mod:`saucepan.wedge` loads a scene or starts Dask; each mode refuses the options of the others by name."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from ..errors import InputError
from .args import duration_text, library, parse_frame_list, parse_frames, parse_vector, print_json, whole_number

_SCHEDULER = re.compile(r"^(?:tcp|tls)://[^\s/:]+(?::\d+)?$|^(?:tcp|tls)://\[[0-9A-Fa-f:]+\](?::\d+)?$")
#: The options of each mode: any other given is an error naming it (their defaults say which were given).
_RUN_ONLY = ("vary", "zip", "out", "scheduler", "workers", "threads_per_bake", "resume", "overwrite", "max_variants",
             "no_compare")
_COMPARE_ONLY = ("direction", "origin")


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _given(args, name: str) -> bool:
    v = getattr(args, name, None)
    return v not in (None, False, []) and not (name == "scheduler" and v == "local")


def _refuse(args, names, mode: str) -> None:
    for n in names:
        if _given(args, n):
            raise InputError(f"wedge {mode}: {_flag(n)} does not apply here (see saucepan wedge --help)")


def cmd(args) -> int:
    """``saucepan wedge ...``: a run, ``status DIR`` or ``compare DIR``."""
    lib = library(args)  # first, as every command: its warnings, or a bad --presets, before anything else
    what = args.what
    if what in ("status", "compare"):
        _refuse(args, _RUN_ONLY + (_COMPARE_ONLY if what == "status" else ()), what)
        if what == "status" and args.frames:
            raise InputError("wedge status: --frames does not apply here (see saucepan wedge --help)")
        if not args.folder:
            raise InputError(f"wedge {what}: give the wedge folder: saucepan wedge {what} DIR")
        return _cmd_status(args) if what == "status" else _cmd_compare(args)
    return _cmd_run(args, lib)


def _cmd_run(args, lib) -> int:
    from ..schema import MAX_THREADS
    from ..wedge import (MAX_VARIANTS_LIMIT, WedgeError, WedgeStopped, is_wedge_file, load_wedge, run_wedge,
                         wedge_from_scene)

    what = args.what
    if args.folder:
        raise InputError(f"wedge: unexpected argument {args.folder!r}; the output folder is --out DIR")
    _refuse(args, _COMPARE_ONLY, "(a run)")
    if not args.out:
        raise InputError("wedge: --out DIR is required: the folder the variants and their bakes go to")
    sched = args.scheduler.strip()
    if sched != "local" and not _SCHEDULER.match(sched):
        raise InputError(f"--scheduler: must be local or a Dask scheduler's address tcp://HOST:PORT, got {sched!r}")
    workers = whole_number(args.workers, "--workers", 1, 1024, "workers") if args.workers is not None else None
    if workers is not None and sched != "local":
        raise InputError(f"--workers: starts workers of the local cluster only; with --scheduler {sched} start them "
                         "with 'dask worker ADDRESS' (docs/wedge.md)")
    tpb = whole_number(args.threads_per_bake, "--threads-per-bake", 1, MAX_THREADS, "threads") \
        if args.threads_per_bake is not None else None
    maxv = whole_number(args.max_variants, "--max-variants", 1, MAX_VARIANTS_LIMIT, "variants") \
        if args.max_variants is not None else None
    frames = parse_frames(args.frames) if args.frames else None
    if is_wedge_file(what):
        if args.vary or args.zip:
            raise InputError(f"{_flag('vary') if args.vary else _flag('zip')}: {what} is a wedge file, which gives "
                             "the variants itself; --vary and --zip go with a scene file")
        wedge = load_wedge(what, maxv, frames, lib)
    else:
        wedge = wedge_from_scene(what, args.vary or [], args.zip, maxv, frames, lib)
    log = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    try:
        result = run_wedge(wedge, args.out, sched, workers, tpb, args.resume, args.overwrite, log,
                           compare_after=not args.no_compare)
    except WedgeStopped as e:  # SIGINT or SIGTERM: the bakes ended, wedge.json marked; its one line
        print(f"saucepan: {e}", file=sys.stderr, flush=True)
        return 130
    out = Path(args.out).resolve()
    if args.json:
        print_json(result)
    else:
        _print_table(result, out)
    bad = [v for v in result["variants"] if v["status"] != "done"]
    if bad:
        raise WedgeError(f"wedge: {len(bad)} of {len(result['variants'])} variants did not finish "
                         f"({', '.join(v['name'] + ': ' + v['status'] for v in bad[:3])}"
                         f"{', ...' if len(bad) > 3 else ''}); finished frames are intact, --resume continues")
    return 0


def _wall(v: dict) -> str:
    """A variant's wall time [s] in a table, "-" before it ran."""
    return duration_text(v["wall_s"]) if v.get("wall_s") else "-"


def _print_table(r: dict, out: Path) -> None:
    from ..wedge import RESULT

    print(f"{'variant':32} {'status':9} {'frames':>11} {'wall':>7} {'attempts':>8} {'front [mm]':>10}")
    for v in r["variants"]:
        fr = v.get("front") or {}
        last = fr.get("last_m")
        span = v.get("frames")
        done = f"{v.get('frames_done') or 0}" + (f" of {span[1] - span[0] + 1}" if span and None not in span else "")
        print(f"{v['name'][:32]:32} {v['status']:9} {done:>11} {_wall(v):>7} "
              f"{len([a for a in v.get('attempts') or [] if a.get('started')]):>8} "
              f"{f'{1e3 * last:.1f}' if last is not None else '-':>10}")
    print(f"wedge record: {out / RESULT}")
    comp = r.get("comparison") or {}
    if comp.get("sheet"):
        print(f"contact sheet: {out / comp['sheet']}")
    if comp.get("front_plot"):
        print(f"front plot: {out / comp['front_plot']}")


def _cmd_status(args) -> int:
    from ..wedge import status

    r = status(args.folder)
    if args.json:
        print_json(r)
        return 0
    out = Path(args.folder)
    eng = r.get("engine") or {}
    print(f"wedge '{r['name']}' in {out.resolve()}: {r.get('status', '?')}, {len(r['variants'])} variants"
          + (f", last run on {eng.get('scheduler')} with {len(eng.get('workers') or [])} worker(s)" if eng else ""))
    print(f"{'variant':32} {'status':9} {'bake.json':9} {'frames baked':>13} {'attempts':>8} {'wall':>7}  worker")
    for v in r["variants"]:
        fb = v.get("frames_baked")
        attempts = [a for a in v.get("attempts") or [] if a.get("started")]
        baked = f"{fb[0]}-{fb[1]} ({v['frames_done']})" if fb else "-"
        print(f"{v['name'][:32]:32} {v.get('status', '?'):9} {v.get('bake_status') or '-':9} {baked:>13} "
              f"{len(attempts):>8} {_wall(v):>7}  {attempts[-1].get('worker', '') if attempts else ''}")
    return 0


def _cmd_compare(args) -> int:
    from ..wedge import check_axis, compare, read_result, status

    frames = parse_frame_list(args.frames) if args.frames else None
    direction = parse_vector(args.direction, "--direction") if args.direction is not None else None
    origin = parse_vector(args.origin, "--origin") if args.origin is not None else None
    check_axis(direction, origin)  # before the folder is read: 1e308 is finite, but no scene's coordinate
    out = Path(args.folder)
    comp = compare(out, frames, direction, origin)
    r = read_result(out)
    if args.json:
        print_json({"comparison": comp, "fronts": {v["name"]: v.get("front") for v in r["variants"]}})
        return 0
    _print_table(status(out), out.resolve())
    return 0


def add_parser(sub) -> None:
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
                                                  "(default: one per core; at most 4 per core, and no more than "
                                                  "the variants are started)")
    wg.add_argument("--threads-per-bake", metavar="M", help="OpenMP threads of each bake (default: local, the cores "
                                                           "over the workers; a cluster, each worker's --nthreads)")
    wg.add_argument("--resume", action="store_true", help="skip finished variants, resume the others from their "
                                                         "checkpoints")
    wg.add_argument("--overwrite", action="store_true", help="replace the wedge (of this or another spec) in --out")
    wg.add_argument("--max-variants", metavar="N", help="allow more than 1000 variants (at most 2000)")
    wg.add_argument("--no-compare", action="store_true", help="do not draw the comparison at the end")
    wg.add_argument("--direction", metavar="X,Y,Z", help="compare: the fronts' direction (default: downhill on "
                                                        "each scene's first plane collider)")
    wg.add_argument("--origin", metavar="X,Y,Z", help="compare: the fronts' origin [m] (default: under the first "
                                                     "emitter)")
    wg.add_argument("--json", action="store_true", help="print wedge.json (a run, status) or the fronts (compare)")
    wg.set_defaults(func=cmd)
