"""``python -m saucepan.wedge.child PPID ARGS...``: ``saucepan ARGS...`` that dies with its worker, the subprocess a
wedge's task (:func:`saucepan.wedge.task.bake_variant`) runs its bake in.

SIGTERM on the parent's death (Linux PR_SET_PDEATHSIG) stops the bake as Ctrl-C does, checkpointing the last
finished frame; a parent already gone (PPID is not our parent any more) stops it before it starts. The command line
is imported only here and only when it runs, so the wedge package never imports ``saucepan.cli`` (which imports it).
"""

from __future__ import annotations

import os
import signal
import sys

USAGE = "usage: python -m saucepan.wedge.child PPID ARGS... (what a wedge's worker runs)"


def main(argv: list[str]) -> int:
    """Run ``saucepan ARGS...`` (@a argv: PPID, then ARGS) as the child of the process PPID; its exit status."""
    ppid = int(argv[0])
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != ppid:
        return 130
    from ..cli import main as saucepan

    return saucepan(argv[1:])


if __name__ == "__main__":
    if not sys.argv[1:2] or not sys.argv[1].isdigit():
        sys.exit(USAGE)
    sys.exit(main(sys.argv[1:]))
