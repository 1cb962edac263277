"""The one error path of Saucepan's Python layer.

The C++ core raises its own family (``saucepan._core.Error`` and its subclasses ``DomainError``, a ``ValueError``,
and ``IoError``, an ``OSError``); the Python layer raises :class:`InputError` for bad user input. Every message names
the field (or file), the value and what is allowed. The command line prints :data:`USER_ERRORS` as one line and exits
with status 2; the add-on reports them in the UI.
"""

from __future__ import annotations

import errno

from . import _core


class SaucepanError(Exception):
    """Base of the errors the Python layer raises on purpose."""


class InputError(SaucepanError, ValueError):
    """Bad user input: a preset, a command-line argument, a data file. The message names the field and the value."""


#: Errors that are the user's to fix, not bugs: shown without a traceback.
USER_ERRORS: tuple[type[BaseException], ...] = (SaucepanError, _core.Error, _core.DomainError, _core.IoError)


#: The errno values of a path that no file system holds: a name too long, a loop of symbolic links on the way.
BAD_PATH_ERRNOS = (errno.ENAMETOOLONG, errno.ELOOP)


def is_bad_path(e: BaseException) -> bool:
    """@a e is an OSError of a path no file system holds (BAD_PATH_ERRNOS)."""
    return isinstance(e, OSError) and e.errno in BAD_PATH_ERRNOS


def short_path(path, limit: int = 200) -> str:
    """@a path as text, at most about @a limit characters: a name too long for any file system is shown by its
    start and its end."""
    text = str(path)
    return text if len(text) <= limit else f"{text[:limit * 2 // 3]}...{text[-(limit // 3 - 3):]}"


def bad_path_message(e: OSError, path, flag: str | None = None) -> str:
    """A path no file system holds (is_bad_path(@a e)) as one line naming @a flag (the option or file it was
    given as) and @a path (shortened: short_path), the reason and what to do."""
    where = short_path(path) if flag is None else f"{flag} {short_path(path)}"
    return f"{where}: {e.strerror or e}; give a path the file system can hold"


def io_message(e: OSError, what) -> str:
    """A failed write as one line naming @a what (a file or folder) and the reason in plain words."""
    if isinstance(e, _core.IoError):  # the core's message names the file and the reason
        return str(e)
    why = e.strerror or str(e)
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        why = "no space left on the disk"
    elif e.errno == errno.EFBIG:
        why = "file too large (a size limit or a full disk)"
    return f"{what}: cannot write ({why})"
