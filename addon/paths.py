"""Where the ``saucepan`` package is: ``saucepan_paths.json`` (written by ``saucepan blender install``) names the
site-packages folder that holds it and the Python that runs bakes. The folders are *appended* to ``sys.path``, so
Blender's own packages (numpy) stay first."""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PATHS = os.path.join(HERE, "saucepan_paths.json")


def info():
    try:
        with open(PATHS, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def ensure_importable():
    """Make ``import saucepan`` work; returns an error text, or "" when it does."""
    import site

    for p in info().get("site_packages", []):
        if p and p not in sys.path and os.path.isdir(p):
            site.addsitedir(p)  # appends, and runs its .pth files (an editable install's import hook)
    try:
        import saucepan  # noqa: F401
    except ImportError as e:
        return (f"the saucepan package is not importable ({e}); run 'saucepan blender install' from the "
                "environment that has it")
    return ""


def python_executable(preferences=None):
    """The Python that runs ``-m saucepan bake``: the add-on preference, the installer's record, or $SAUCEPAN_PYTHON."""
    if preferences is not None and getattr(preferences, "python", ""):
        return preferences.python
    return os.environ.get("SAUCEPAN_PYTHON") or info().get("python") or "python3"
