"""The errors the add-on reports in the UI instead of raising: the ones that are the user's to fix. No bpy here."""


def user_errors():
    """saucepan's own family (``saucepan.errors.USER_ERRORS``: InputError and the ``_core`` errors DomainError,
    IoError, Error with InstabilityError and Cancelled) and OSError, for everything that touches a file. Anything
    else is a bug and keeps its traceback. Call it only once ``saucepan`` imports (``paths.ensure_importable``)."""
    from saucepan.errors import USER_ERRORS

    return USER_ERRORS + (OSError,)
