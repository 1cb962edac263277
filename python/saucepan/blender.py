"""Installing the Blender add-on (``addon/``) into a Blender, and packaging it as a Blender 4.2+ extension.

This module never imports ``bpy``; it runs Blender as a program. The add-on is installed as the package
``saucepan_blender`` (a legacy add-on with ``bl_info`` for Blender 3.4+, also loadable as an extension in 4.2+),
together with ``saucepan_paths.json``. That file tells the add-on which Python has ``saucepan`` installed: the
add-on appends that site-packages folder to Blender's ``sys.path`` (after Blender's own, so Blender's numpy stays
first) and runs bakes as ``<python> -m saucepan bake`` in a separate process.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

from .errors import InputError
from .schema import check_output_file

ADDON_MODULE = "saucepan_blender"
PATHS_FILE = "saucepan_paths.json"


def addon_source() -> Path:
    """The add-on's files: packaged beside the module in a wheel, or the repository's ``addon/``."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "data" / "addon", here.parent.parent / "addon"):
        if (candidate / "__init__.py").is_file() and (candidate / "blender_manifest.toml").is_file():
            return candidate
    raise InputError(f"the Blender add-on's files were not found beside {here}")


def paths_info() -> dict:
    """Where this saucepan lives: what the add-on needs to import it and to run bakes."""
    import saucepan

    pkg = Path(saucepan.__file__).resolve().parent
    site = sysconfig.get_paths()["purelib"]
    return {"python": sys.executable, "site_packages": [site],
            "saucepan_version": saucepan.__version__}


def copy_addon(target: Path) -> None:
    """Copy the add-on to ``target`` (a folder named like the module) with its saucepan_paths.json."""
    src = addon_source()
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(src, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "README.md"))
    (target / PATHS_FILE).write_text(json.dumps(paths_info(), indent=1) + "\n", encoding="utf-8")


def find_blender(blender: str | None) -> str:
    exe = blender or os.environ.get("BLENDER") or shutil.which("blender")
    if not exe:
        raise InputError("--blender: no Blender found on PATH; give --blender PATH (or set BLENDER)")
    if not (Path(exe).is_file() or shutil.which(exe)):
        raise InputError(f"--blender: no such program: {exe}")
    return exe


def _run_blender(exe: str, expr: str, env: dict | None = None, factory: bool = True) -> str:
    e = dict(os.environ)
    e.update(env or {})
    args = [exe, "-b"] + (["--factory-startup"] if factory else []) + ["--python-exit-code", "1", "--python-expr", expr]
    try:
        r = subprocess.run(args,
                           capture_output=True, text=True, env=e, timeout=300)
    except OSError as err:
        raise InputError(f"--blender {exe}: cannot run it ({err.strerror or err})") from None
    if r.returncode != 0:
        tail = (r.stderr or r.stdout).strip().splitlines()[-3:]
        raise InputError(f"--blender {exe}: failed: {' / '.join(tail)}")
    return r.stdout


def user_scripts(exe: str) -> Path:
    """Blender's user scripts folder: BLENDER_USER_SCRIPTS if set, otherwise what that Blender says."""
    if os.environ.get("BLENDER_USER_SCRIPTS"):
        return Path(os.environ["BLENDER_USER_SCRIPTS"])
    out = _run_blender(exe, "import bpy; print('SCRIPTS=' + bpy.utils.user_resource('SCRIPTS'))")
    for line in out.splitlines():
        if line.startswith("SCRIPTS="):
            return Path(line[len("SCRIPTS="):])
    raise InputError(f"--blender {exe}: did not say where its user scripts are")


def install(blender: str | None = None) -> dict:
    """Install the add-on into that Blender's user add-ons, make ``saucepan`` importable there, enable it and
    save the preferences. Returns what was done."""
    exe = find_blender(blender)
    scripts = user_scripts(exe)
    target = scripts / "addons" / ADDON_MODULE
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        copy_addon(target)
    except OSError as e:
        raise InputError(f"{target}: cannot write ({e.strerror or e})") from None
    expr = ("import bpy, addon_utils; bpy.ops.preferences.addon_enable(module=%r); "
            "assert addon_utils.check(%r)[1], 'not enabled'; "
            "import saucepan; print('SAUCEPAN=' + saucepan.__version__); bpy.ops.wm.save_userpref()"
            % (ADDON_MODULE, ADDON_MODULE))
    # not --factory-startup: the user's preferences are loaded, the add-on is added to them, and they are saved
    out = _run_blender(exe, expr, env={"BLENDER_USER_SCRIPTS": str(scripts)}, factory=False)
    version = next((ln.split("=", 1)[1] for ln in out.splitlines() if ln.startswith("SAUCEPAN=")), "?")
    return {"blender": exe, "addon": str(target), "saucepan_version_in_blender": version}


def build_extension(out: str | Path) -> Path:
    """A Blender 4.2+ extension package (zip with blender_manifest.toml at its root)."""
    out = check_output_file(out, "--out", (".zip",))
    src = addon_source()
    try:
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(src.rglob("*")):
                if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc" and p.name != "README.md":
                    z.write(p, p.relative_to(src).as_posix())
            z.writestr(PATHS_FILE, json.dumps(paths_info(), indent=1) + "\n")
    except OSError as e:
        raise InputError(f"--out {out}: cannot write ({e.strerror or e})") from None
    return out
