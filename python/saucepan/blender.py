"""Installing the Blender add-on (``addon/``) into a Blender, and packaging it as a Blender 4.2+ extension.

This module never imports ``bpy``; it runs Blender as a program. Two ways in:

- ``install`` (Blender 3.4+, the legacy path): the add-on is copied as the package ``saucepan_blender`` with
  ``saucepan_paths.json``, which tells it which Python has ``saucepan`` installed: the add-on appends that
  site-packages folder to Blender's ``sys.path`` (after Blender's own, so Blender's numpy stays first) and runs
  bakes as ``<python> -m saucepan bake`` in a separate process.
- ``build_extension`` (Blender 4.2+): a zip that carries its own wheels (saucepan with ``_core`` and its shared
  libraries, and what Blender lacks). Blender installs them; the add-on runs bakes in a subprocess of Blender's
  own Python. Nothing is built on the artist's machine.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

from .cache.atomic import atomic_file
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


def end_process_group(proc: subprocess.Popen, grace: float = 1.0) -> int:
    """End @a proc, started with ``start_new_session=True``, and everything in its process group: SIGTERM, up to
    @a grace seconds [s] for it to exit, then SIGKILL for the rest. Returns its exit status.

    A group, because Blender and pip start children of their own (pip's build backend and cmake, a shell's
    ``sleep``) that ending the one process would leave running, orphaned. SIGINT and SIGTERM are held while it
    runs: a second stop does not cut the clean-up short, and is delivered (as KeyboardInterrupt) once it is done."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (ValueError, OSError):
        old = None
    try:
        if proc.poll() is None:
            _signal_group(proc.pid, signal.SIGTERM)
            try:
                proc.wait(grace)
            except subprocess.TimeoutExpired:
                pass
        _signal_group(proc.pid, signal.SIGKILL)  # the leader if it is still there, and what it left behind
        return proc.wait()
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass  # the group is gone


def find_blender(blender: str | None) -> str:
    if blender is not None and not str(blender).strip():
        raise InputError("--blender: is empty; give the Blender program's path, or leave --blender out to use $BLENDER "
                         "or blender on PATH")
    exe = blender or os.environ.get("BLENDER") or shutil.which("blender")
    if not exe:
        raise InputError("--blender: no Blender found on PATH; give --blender PATH (or set BLENDER)")
    try:
        is_file = Path(exe).is_file()
        found = is_file or shutil.which(exe)
    except (OSError, ValueError) as e:  # a name too long, a NUL in it
        raise InputError(f"--blender {exe[:80]}: not a program's path ({getattr(e, 'strerror', None) or e})") \
            from None
    if not found:
        raise InputError(f"--blender: no such program: {exe}")
    if is_file and not os.access(exe, os.X_OK):  # found out before a bake of minutes, not when it is to render
        raise InputError(f"--blender {exe}: is not a program (the file has no execute permission); give the Blender "
                         "program")
    return exe


def _run_blender(exe: str, expr: str, env: dict | None = None, factory: bool = True) -> str:
    e = dict(os.environ)
    e.update(env or {})
    args = [exe, "-b"] + (["--factory-startup"] if factory else []) + ["--python-exit-code", "1", "--python-expr", expr]
    try:
        r = subprocess.run(args,
                           capture_output=True, text=True, errors="replace", env=e, timeout=300)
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


# What the extension's wheels must fit: Blender 4.2 to 4.5 run CPython 3.11 and ship numpy 1.26 (and not
# matplotlib). The wheels it carries are cp311, built against a numpy below 2, and numpy itself is not carried.
BLENDER_VERSIONS = ("4.2.0", "5.0.0")  # blender_version_min, blender_version_max (exclusive)
BLENDER_PYTHON = ("3.11", "cp311")
BLENDER_HAS = ("numpy",)                 # packages Blender ships: never carried
BLENDER_NUMPY = "numpy>=1.24,<2"         # the dependencies carried are resolved against the numpy Blender has
EXTENSION_PLATFORM = "linux-x64"         # Blender's name for it; the wheels are manylinux x86_64
WHEEL_PLATFORMS = ("manylinux_2_17_x86_64", "manylinux2014_x86_64", "manylinux_2_28_x86_64")  # for the PyPI ones


def extension_name(version: str | None = None) -> str:
    import saucepan

    return f"saucepan-{version or saucepan.__version__}-linux_x86_64.zip"


def source_tree() -> Path | None:
    """The repository this saucepan was installed from (editable), or None for an installed wheel."""
    root = Path(__file__).resolve().parent.parent.parent
    return root if (root / "pyproject.toml").is_file() and (root / "cpp").is_dir() else None


def _run(cmd: list[str], what: str, env: dict | None = None) -> None:
    e = dict(os.environ)
    e["PATH"] = str(Path(sys.executable).parent) + os.pathsep + e.get("PATH", "")  # auditwheel finds patchelf
    e.update(env or {})
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                                text=True, env=e, start_new_session=True)
    except OSError as err:
        raise InputError(f"{what} failed: cannot run {cmd[0]} ({err.strerror or err})") from None
    with proc:  # closes the pipes however this ends
        try:  # a stop (KeyboardInterrupt) ends pip and what it started (its build backend, cmake, the compiler)
            stdout, stderr = proc.communicate()
        finally:
            end_process_group(proc)
    if proc.returncode != 0:
        tail = (stderr or stdout).strip().splitlines()[-4:]
        raise InputError(f"{what} failed: {' / '.join(tail)}")


def build_wheels(dest: str | Path, log=lambda text: None) -> list[Path]:
    """Build into @a dest (a folder, created) the wheels the extension carries:

    - saucepan's own, from its source tree (the same CMake build folder as the editable install, so nothing is
      compiled twice), repaired by auditwheel: the shared libraries ``_core`` links (OpenVDB, TBB, Boost,
      Blosc, libgomp, ...) are copied into ``saucepan.libs/`` and found through the module's RPATH, so the wheel
      needs nothing of the machine it was built on beyond glibc;
    - what Blender lacks from PyPI, as binary wheels for CPython 3.11 on manylinux x86_64: matplotlib and its
      dependencies, resolved against numpy 1.x (which Blender has, and which is left out).
    Returns the wheels' paths, sorted."""
    src = source_tree()
    if src is None:
        raise InputError("--wheels: this saucepan is an installed wheel, not a source tree, so it cannot build its "
                         "own wheel here; give --wheels DIR with the wheels (see docs/addon.md)")
    dest = Path(dest)
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for old in dest.glob("*.whl"):
            old.unlink()
    except OSError as e:
        raise InputError(f"--wheels {dest}: cannot write ({e.strerror or e})") from None
    import tempfile

    with tempfile.TemporaryDirectory(prefix="saucepan-wheel-") as tmp:
        log("building saucepan's wheel (reuses the C++ build folder)")
        _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-build-isolation", "--no-deps", "-w", tmp, str(src)],
             "building saucepan's wheel", env={"CMAKE_BUILD_PARALLEL_LEVEL": os.environ.get(
                 "CMAKE_BUILD_PARALLEL_LEVEL", str(os.cpu_count() or 1))})
        built = sorted(Path(tmp).glob("saucepan-*.whl"))
        log("bundling its shared libraries (auditwheel repair)")
        _run([sys.executable, "-m", "auditwheel", "repair", "-w", str(dest), str(built[-1])],
             "auditwheel repair (pip install auditwheel patchelf)")
    log("fetching what Blender lacks: matplotlib and its dependencies, for CPython 3.11 (pip download)")
    plats = [a for plat in WHEEL_PLATFORMS for a in ("--platform", plat)]
    _run([sys.executable, "-m", "pip", "download", "-q", "--only-binary=:all:", "--dest", str(dest),
          "--python-version", BLENDER_PYTHON[0], "--implementation", "cp", "--abi", BLENDER_PYTHON[1], *plats,
          "matplotlib>=3.6", BLENDER_NUMPY], "pip download of matplotlib's wheels")
    for w in dest.glob("*.whl"):
        if w.name.split("-")[0].lower() in BLENDER_HAS:
            w.unlink()
    return sorted(dest.glob("*.whl"))


def extension_manifest(wheels: list[str]) -> str:
    """The add-on's blender_manifest.toml with the versions, the platform and the wheels it carries."""
    text = (addon_source() / "blender_manifest.toml").read_text(encoding="utf-8")
    lines = text.splitlines()
    cut = next(i for i, ln in enumerate(lines) if ln.startswith("["))  # top-level keys go before the tables
    keep = [ln for ln in lines[:cut] if not ln.startswith(("blender_version_m", "platforms", "wheels"))]
    while keep and not keep[-1].strip():
        keep.pop()
    extra = [f'blender_version_min = "{BLENDER_VERSIONS[0]}"',
             f'blender_version_max = "{BLENDER_VERSIONS[1]}"  # its wheels are for CPython 3.11',
             f'platforms = ["{EXTENSION_PLATFORM}"]',
             "wheels = [", *[f'  "./wheels/{w}",' for w in wheels], "]", ""]
    return "\n".join(keep + extra + lines[cut:]) + "\n"


def build_extension(out: str | Path, wheels: str | Path | None = None, log=lambda text: None) -> Path:
    """A Blender 4.2+ extension package: a zip with blender_manifest.toml at its root, the add-on, and in
    ``wheels/`` everything it imports that Blender lacks (saucepan with ``_core`` and its shared libraries,
    matplotlib and its dependencies). It installs with no build and needs no other Python: bakes run in a
    subprocess of Blender's own Python. @a wheels is a folder of those wheels (build_wheels); without it they are
    built into a temporary folder from this saucepan's source tree."""
    out = check_output_file(out, "--out", (".zip",))  # a name too long, a loop of symlinks on the way: refused too
    import tempfile

    with tempfile.TemporaryDirectory(prefix="saucepan-wheels-") as tmp:
        if wheels is None:
            found = build_wheels(tmp, log)
        else:
            wdir = Path(wheels)
            try:
                if not wdir.is_dir():
                    raise InputError(f"--wheels {wdir}: no such folder")
                found = sorted(wdir.glob("*.whl"))
            except OSError as e:
                raise InputError(f"--wheels {str(wdir)[:80]}: cannot read the folder ({e.strerror or e})") from None
        ours = [w for w in found if w.name.startswith("saucepan-")]
        if len(ours) != 1 or "manylinux" not in ours[0].name:
            raise InputError(f"--wheels {wheels}: must hold exactly one repaired saucepan wheel "
                             f"(saucepan-*-manylinux_*.whl), found {[w.name for w in ours] or 'none'}")
        src = addon_source()
        try:  # under a temporary name until it is whole: a stopped build leaves no zip that Blender would take
            with atomic_file(out, suffix=".zip") as part, zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                for p in sorted(src.rglob("*")):
                    if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc" and p.name not in (
                            "README.md", "blender_manifest.toml", PATHS_FILE):
                        z.write(p, p.relative_to(src).as_posix())
                z.writestr("blender_manifest.toml", extension_manifest([w.name for w in found]))
                for w in found:
                    z.write(w, f"wheels/{w.name}", compress_type=zipfile.ZIP_STORED)  # a wheel is a zip already
        except OSError as e:
            raise InputError(f"--out {out}: cannot write ({e.strerror or e})") from None
    return out
