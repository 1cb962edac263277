"""The one error path of Saucepan's Python layer.

The C++ core raises its own family (``saucepan._core.Error`` and its subclasses ``DomainError``, a ``ValueError``,
and ``IoError``, an ``OSError``); the Python layer raises :class:`InputError` for bad user input. Every message names
the field (or file), the value and what is allowed. The command line prints :data:`USER_ERRORS` as one line and exits
with status 2; the add-on reports them in the UI.
"""

from __future__ import annotations

from . import _core


class SaucepanError(Exception):
    """Base of the errors the Python layer raises on purpose."""


class InputError(SaucepanError, ValueError):
    """Bad user input: a preset, a command-line argument, a data file. The message names the field and the value."""


#: Errors that are the user's to fix, not bugs: shown without a traceback.
USER_ERRORS: tuple[type[BaseException], ...] = (SaucepanError, _core.Error, _core.DomainError, _core.IoError)


def io_message(e: OSError, what) -> str:
    """A failed write as one line naming @a what (a file or folder) and the reason in plain words."""
    import errno

    if isinstance(e, _core.IoError):  # the core's message names the file and the reason
        return str(e)
    why = e.strerror or str(e)
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        why = "no space left on the disk"
    elif e.errno == errno.EFBIG:
        why = "file too large (a size limit or a full disk)"
    return f"{what}: cannot write ({why})"
