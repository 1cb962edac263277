"""``saucepan scene check``: validate scene files by building them, running nothing."""

from __future__ import annotations

from .args import Parser, library, print_json


def cmd_check(args) -> int:
    from ..scene import check_scene, load_scene

    for path in args.scenes:
        info = check_scene(load_scene(path), library(args))
        if args.json:
            print_json(info | {"path": str(path)})
        else:
            print(f"{path}: ok: '{info['name']}', {info['particles']:,} particles at the start, "
                  f"frames {info['frames'][0]}-{info['frames'][1]} at {info['fps']:g} fps "
                  f"({info['seconds']:g} s), materials {', '.join(info['materials'])}")
    return 0


def add_parser(sub) -> None:
    sc = sub.add_parser("scene", help="scene files")
    scs = sc.add_subparsers(dest="scene_command", required=True, parser_class=Parser)
    ck = scs.add_parser("check", help="validate scene files (build them, run nothing)")
    ck.add_argument("scenes", nargs="+", metavar="SCENE")
    ck.add_argument("--json", action="store_true")
    ck.set_defaults(func=cmd_check)
