"""``python -m saucepan`` and the ``saucepan`` command (what the Blender add-on runs in its own process).

SIGTERM and SIGINT stop the command as Ctrl-C does from its first instant (exit status 130, one line): the handler is
installed here, before the package's heavy imports (the compiled core, numpy, the presets), which take most of a
second on a busy machine; ``saucepan.cli.main`` keeps it for the command itself.
"""

import sys


def main() -> int:
    from .signals import interrupt_on_terminate

    interrupt_on_terminate()
    try:
        from .cli import main as run

        return run()
    except BaseException as e:  # stopped while it loaded, or between two of the command's own steps (building the
        # parser, putting the handlers back) where no clean-up of its own is due: nothing was written there
        from .signals import stopped_by

        if not stopped_by(e):  # a stop wrapped by the class it landed in counts as one (stopped_by)
            raise
        print("saucepan: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
