"""``saucepan fit``: Herschel-Bulkley parameters (eq. 2) from a rheometer's flow curve, optionally saved as a preset."""

from __future__ import annotations

from pathlib import Path

from ..materials import Material
from ..presets import save_user_preset
from .args import print_json


def cmd_fit(args) -> int:
    from ..fitting import fit_file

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
        from ..presets import PRESET_SCHEMA, material_to_json
        from ..schema import validate

        validate(material_to_json(m), PRESET_SCHEMA, f"--save-preset {label}")
        path = save_user_preset(m, args.presets[0] if args.presets else None, replace=args.replace)
        out["saved_preset"] = str(path)
    if args.json:
        print_json(out)
    else:
        print(f"h       = {f.h:.6g} [-]\neta     = {f.eta:.6g} [Pa s^h]\nsigma_y = {f.sigma_y:.6g} [Pa]")
        print(f"rms relative error {out['rms_relative_error']:.3%}, max {out['max_abs_relative_error']:.3%}")
        print(f"{'rate [1/s]':>12} {'stress [Pa]':>12} {'fitted [Pa]':>12} {'rel. error':>10}")
        for p in out["points"]:
            print(f"{p['rate']:12.4g} {p['stress']:12.4g} {p['fitted']:12.4g} {p['relative_error']:10.2%}")
        if "saved_preset" in out:
            print(f"saved preset {args.save_preset}: {out['saved_preset']}")
    return 0


def prepare(args) -> None:
    """--density's default, and whether it was given (a saved preset says where its density came from)."""
    args.density_given = args.density is not None
    if args.density is None:
        args.density = 1000.0


def add_parser(sub) -> None:
    f = sub.add_parser("fit", help="fit Herschel-Bulkley parameters to a flow curve CSV (eq. 2)")
    f.add_argument("file")
    f.add_argument("--json", action="store_true")
    f.add_argument("--save-preset", metavar="NAME", help="save the fit as a user preset with this label")
    f.add_argument("--replace", action="store_true",
                   help="let --save-preset use the label of a built-in preset (yours then shadows it)")
    f.add_argument("--name", help="display name of the saved preset")
    f.add_argument("--density", type=float, default=None, help="density of the saved preset [kg/m^3] (default 1000)")
    f.add_argument("--color", default="#c8c8c8", help='display colour of the saved preset, "#RRGGBB"')
    f.set_defaults(func=cmd_fit, prepare=prepare)
