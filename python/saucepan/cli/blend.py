"""``saucepan blend``, ``saucepan plot`` and ``saucepan demo``: blends of presets (eqs. 28-31), printed and plotted."""

from __future__ import annotations

from pathlib import Path

from ..blending import DEFAULT_MODEL, blend
from .args import library, mixture, print_json


def blend_text(b) -> str:
    mix = ", ".join(f"{m.label} {100 * a:.4g}%" for m, a in b.constituents)
    return (f"{b.model} blend of {mix}:\n"
            f"  h       = {b.h:.6g} [-]\n  eta     = {b.eta:.6g} [Pa s^h]\n  sigma_y = {b.sigma_y:.6g} [Pa]\n"
            f"  density = {b.density:.6g} [kg/m^3]\n"
            f"  gamma   = {b.surface_tension:.6g} [N/m] (surface tension, the mean by mass fraction)")


def cmd_blend(args) -> int:
    mats, weights = mixture(args)
    b = blend(mats, weights, args.model or DEFAULT_MODEL)
    if args.json:
        print_json(b.to_json())
    else:
        print(blend_text(b))
    return 0


def cmd_plot(args) -> int:
    from ..plotting import plot_flow_curves

    mats, weights = mixture(args)
    models = args.model or [DEFAULT_MODEL]
    blends = [blend(mats, weights, mo) for mo in models] if len(mats) > 1 else []
    path = plot_flow_curves(mats, blends, args.out)
    print(f"wrote {path}")
    return 0


def cmd_demo(args) -> int:
    """The main job until a bake exists: blend honey and mayo 50:50 and plot the flow curves."""
    from ..plotting import plot_flow_curves

    lib = library(args)
    mats = [lib.resolve("Ho_b"), lib.resolve("My_b")]
    blends = [blend(mats, [0.5, 0.5], mo) for mo in ("nonlinear", "linear")]
    for b in blends:
        print(blend_text(b))
    rate = 22.0  # [1/s], where the constituents' stresses coincide (Fig. 4a)
    print(f"stress at {rate:g} 1/s [Pa]: " + ", ".join(
        [f"{m.label} {float(m.stress(rate)):.4g}" for m in mats] + [f"{b.model} blend {float(b.stress(rate)):.4g}"
                                                                   for b in blends]))
    out = Path(args.out) / "flow_curves.png"
    plot_flow_curves(mats, blends, out, title="Honey (Ho_b) and mayo (My_b), 50:50")
    print(f"wrote {out}")
    return 0


def add_parser(sub) -> None:
    b = sub.add_parser("blend", help="blend presets: LABEL=WEIGHT ... (mass weights)")
    b.add_argument("mixture", nargs="+", metavar="LABEL=WEIGHT")
    b.add_argument("--model", help=f"blending model (default {DEFAULT_MODEL}; see 'saucepan models')")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_blend)

    pl = sub.add_parser("plot", help="plot flow curves of constituents and blends to a PNG")
    pl.add_argument("mixture", nargs="+", metavar="LABEL=WEIGHT")
    pl.add_argument("--model", action="append", help="blending model (repeatable; default nonlinear)")
    pl.add_argument("--out", required=True, help="output .png")
    pl.set_defaults(func=cmd_plot)

    d = sub.add_parser("demo", help="the blend demo: honey-mayo 50:50, printed and plotted")
    d.add_argument("--out", default="out/demo", help="output folder")
    d.set_defaults(func=cmd_demo)
