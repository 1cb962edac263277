"""The ``saucepan`` command line: :func:`main` builds the parser from one module per command (each has
``add_parser(sub)`` and its ``cmd_*`` functions); :mod:`.args` holds what they share.

Bad input exits with status 2 and one line naming what is wrong (``saucepan: error: ...``), never a traceback; a
stop (Ctrl-C, SIGTERM) exits with 130; a bug of ours is one line naming a log with the traceback, status 70.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

from .. import __version__
from ..blending import get_model
from ..errors import USER_ERRORS, bad_path_message, is_bad_path
from ..signals import interrupt_on_terminate, restore_signals, stopped_by
from . import bake, blend, blender, fit, main_job, measure, presets, render, rheometer, scene, wedge
from .args import Parser

#: The commands, in the order ``saucepan --help`` lists them.
COMMANDS = (presets, blend, fit, rheometer, bake, render, measure, wedge, scene, blender, main_job)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="saucepan", description="Sauce simulation: presets, blending, fitting, scene bakes to OpenVDB, "
                                             "the Blender add-on.")
    p.add_argument("--version", action="version", version=f"saucepan {__version__}")
    p.add_argument("--presets", metavar="DIR", action="append",
                   help="a folder of user presets (repeatable; also SAUCEPAN_PRESETS)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its exit status: 0, 2 (bad input, one line), 130 (stopped: SIGINT or SIGTERM, one
    line) or 70 (a bug of ours, one line naming the log with the traceback)."""
    # every command stops alike: SIGTERM (and SIGINT, even if inherited ignored) raise KeyboardInterrupt in the main
    # thread, which each command's own clean-up (a Blender child, a Dask cluster, a temporary file) sees on its way
    # out, and which ends here as exit status 130 (the bake installs its own bounded stop over this one)
    previous = interrupt_on_terminate()
    try:
        return _run(argv)
    finally:
        restore_signals(previous)


def _run(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, "prepare", None):
            args.prepare(args)
        if getattr(args, "model", None):
            for m in (args.model if isinstance(args.model, list) else [args.model]):
                if m != "labels" or args.command != "rheometer":
                    get_model(m)  # validate early, with a message naming the model
        return args.func(args)
    except USER_ERRORS as e:  # one line, whatever the input held (argparse echoes an argument with its newlines)
        print(f"saucepan: error: {one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("saucepan: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:  # not bad input: a bug of ours. One line, and the traceback in a log to report
        if stopped_by(e):  # a stop that landed where Python wraps it (a class being made as a module loads)
            print("saucepan: interrupted", file=sys.stderr)
            return 130
        if is_bad_path(e):  # a path no file system holds, met where no check named it (each should: a net)
            print(f"saucepan: error: {one_line(bad_path_message(e, e.filename))}", file=sys.stderr)
            return 2
        log = _write_crash_log(argv)
        where = f"; the details are in {log}" if log else ""
        print(f"saucepan: internal error: {type(e).__name__}: {e}. This is a bug in saucepan, not in your input: "
              f"please report it{' with that file' if log else ''}{where}", file=sys.stderr)
        return 70  # EX_SOFTWARE


def one_line(e: BaseException) -> str:
    """@a e's message on one line: line breaks and other control characters shown escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(e))


def _write_crash_log(argv) -> str | None:
    """The traceback of the exception being handled, with the command and versions, in a file of its own."""
    import tempfile
    import time
    import traceback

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
