"""Where the ``saucepan`` package is, and which Python runs bakes.

- Installed by ``saucepan blender install`` (the legacy path, Blender 3.4+): ``saucepan_paths.json`` names the
  site-packages folder that holds it and the Python that runs bakes. The folders are *appended* to ``sys.path``, so
  Blender's own packages (numpy) stay first.
- Installed as the extension zip (Blender 4.2+): there is no such file. Blender installed the wheels the zip
  carries into its extensions' site-packages, and bakes run in Blender's own Python (``sys.executable``) with that
  folder on its ``PYTHONPATH``."""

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
    """The Python that runs ``-m saucepan bake``: the add-on preference, $SAUCEPAN_PYTHON, the installer's record,
    or (the extension) Blender's own."""
    if preferences is not None and getattr(preferences, "python", ""):
        return preferences.python
    return os.environ.get("SAUCEPAN_PYTHON") or info().get("python") or sys.executable


def bake_python_path():
    """The ``PYTHONPATH`` a bake needs: for the extension, the folder its wheels were installed in (saucepan,
    matplotlib and the rest), then the folder of the numpy this Blender runs (Blender's own; the bpy module's is in
    its venv, which ``sys.executable`` may not be). None when the installer's record names a Python that has
    saucepan already."""
    if info().get("python") or os.environ.get("SAUCEPAN_PYTHON"):
        return None
    import numpy
    import saucepan

    folders = [os.path.dirname(os.path.dirname(os.path.abspath(m.__file__))) for m in (saucepan, numpy)]
    return os.pathsep.join(dict.fromkeys(folders))


def bake_interpreter(preferences=None):
    """(python, PYTHONPATH or None): how to run ``-m saucepan bake`` from this Blender. A Python the artist chose
    in the preferences runs with its own paths."""
    python = python_executable(preferences)
    chosen = preferences is not None and getattr(preferences, "python", "")
    return python, (None if chosen else bake_python_path())
