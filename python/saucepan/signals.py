"""How every saucepan command stops: SIGTERM, and SIGINT even if the process inherited it ignored, raise
KeyboardInterrupt in the main thread, as Ctrl-C does; each command's clean-up (a Blender child, a Dask cluster, a
bake's checkpoint) runs on its way out, and the command line ends with exit status 130 and one line. A bake installs
its own bounded stop over this one (saucepan.bake.steps). This module imports nothing of saucepan, so that the
command line can install it before anything heavy loads."""

import os
import signal
import sys
import threading


def interrupt_on_terminate() -> dict:
    """SIGTERM, and SIGINT even if this process inherited it ignored, raise KeyboardInterrupt in the main thread.
    Returns the handlers it replaced, for restore_signals (none off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def on_term(signum, frame):
        raise KeyboardInterrupt

    return {signal.SIGTERM: signal.signal(signal.SIGTERM, on_term),
            signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler)}


def stopped_by(e: BaseException) -> bool:
    """Whether @a e is, or was raised on the way out of, a KeyboardInterrupt (a stop): Python 3.11 wraps an exception
    raised while a class is made (a dataclass field's __set_name__, as a module loads) in a RuntimeError whose
    __cause__ it is, so a stop that lands there reaches the command line as that RuntimeError."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def restore_signals(previous: dict | None) -> None:
    """Put back the handlers interrupt_on_terminate (or Steps.install_signals) replaced."""
    for sig, handler in (previous or {}).items():
        signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


def end_process_now(code: int) -> None:
    """Flush stdout and stderr and end the process at once with @a code (os._exit): after a bounded stop that left a
    step running in a worker thread (Steps.abandoned), which must not outlive the command. Whatever file that step
    was writing stays under its temporary name, which the next run of the command replaces."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
