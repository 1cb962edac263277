"""``saucepan blender install|extension``: the Blender add-on, installed for a Blender or packaged as an extension."""

from __future__ import annotations

import sys

from .args import Parser


def cmd_install(args) -> int:
    from ..blender import install

    info = install(args.blender)
    print(f"installed the Saucepan add-on for {info['blender']}: {info['addon']} (enabled; saucepan "
          f"{info['saucepan_version_in_blender']} imports there)")
    return 0


def cmd_extension(args) -> int:
    """A stop (SIGINT, SIGTERM) ends pip and what it started, removes the temporary files, and is one line and exit
    status 130: --out is as it was (the zip is written under a temporary name and renamed only when whole)."""
    from ..blender import build_extension

    try:
        out = build_extension(args.out, args.wheels, log=lambda text: print(f"saucepan: {text}", file=sys.stderr))
    except KeyboardInterrupt:
        print(f"saucepan: blender extension stopped: {args.out} is as it was (no zip written, temporary files "
              "removed); run the command again to build it", file=sys.stderr)
        return 130
    print(f"wrote {out} (Blender 4.2+: Preferences > Get Extensions > Install from Disk)")
    return 0


def add_parser(sub) -> None:
    bl = sub.add_parser("blender", help="the Blender add-on: install it, or package it as an extension")
    bls = bl.add_subparsers(dest="blender_command", required=True, parser_class=Parser)
    bi = bls.add_parser("install", help="install and enable the add-on for a Blender (honours BLENDER_USER_SCRIPTS)")
    bi.add_argument("--blender", help="the Blender program (default: blender on PATH, or $BLENDER)")
    bi.set_defaults(func=cmd_install)
    be = bls.add_parser("extension", help="build the Blender 4.2+ extension package (.zip), with its own wheels")
    be.add_argument("--out", required=True, help="output .zip, e.g. dist/saucepan-0.1.0-linux_x86_64.zip")
    be.add_argument("--wheels", metavar="DIR", help="a folder of the wheels to carry (default: build them from this "
                                                    "saucepan's source tree, and fetch matplotlib's from PyPI)")
    be.set_defaults(func=cmd_extension)
