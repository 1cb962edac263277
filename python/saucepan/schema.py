"""The one validation path of Saucepan's data files: scenes (with the simulation description of :mod:`saucepan.sim`
inside them) and presets.

Every section is data: a mapping from field name to :class:`Field`, which says the field's kind, allowed range, unit,
default and meaning. These specs are the single source of the defaults and the limits. :func:`check_section` checks
one object of a scene against its spec. The ``check_*`` functions check one value. :func:`check_simulation` checks a
whole simulation description and returns plain checked values, named like the core's arguments, for
:func:`saucepan.sim.build` to construct. :func:`validate` checks a preset file against :data:`PRESET_SCHEMA`.

Every error names the path of the bad field, the value and what is allowed, e.g.
``emitters[0].mixture.Ho_b: weight must be >= 0, got -1``, or for a preset file
``presets/sauces/Ho.json: h: must be a number > 0 [-], got -1``. Units are SI: metres, seconds, kilograms, pascals.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from . import _core
from .blending import get_model
from .errors import InputError
from .materials import DEFAULT_KAPPA, DEFAULT_MU, Material
from .meshio import open_edges

if TYPE_CHECKING:
    from .presets import Library

# --- limits: each is defined here once ------------------------------------------------------------------------

#: The most constituents one scene may hold: the core's limit (cpp/saucepan/limits.h), whose fixed-size arrays hold
#: each particle's mixing ratios.
MAX_CONSTITUENTS: int = _core.MAX_CONSTITUENTS
#: The finest surface voxel is cell_size / this: a guard against a voxel_size typo exhausting memory (at
#: cell_size / 64 a 1,440-particle drop filled the machine's memory).
SURFACE_VOXELS_PER_CELL_MAX = 16
#: The most grid cells a domain may have (512^3). It was set when the solver's grid was dense (40 + 4 bytes per
#: constituent a node over the whole domain: about 6.4 GB with two); the grid is sparse now (docs/solver.md, "The
#: grid's storage"), so the limit stays as a guard against a typo in cell_size (a millimetre for a metre), whose
#: sauce would then need as many more particles.
MAX_GRID_CELLS = 512 ** 3
#: The most frames one bake may span from the scene's first frame (33 minutes at 50 fps). A bake keeps a record
#: per frame, and a typo in a frame range (1:99999999999) otherwise fills the machine's memory.
MAX_FRAMES = 100_000
#: A frame that needs more substeps than this is refused: the time step has collapsed (a 1/50 s frame of the
#: example scenes takes about 500).
MAX_SUBSTEPS_PER_FRAME = 100_000


def time_step_message(dt: float, seconds: float, max_speed: float, solver: Mapping[str, Any] | None = None) -> str:
    """Why a stable time step @a dt [s] is too short for a frame of @a seconds, and what to change; @a solver: the
    scene's solver section as given (its integrator and elastic_strain name the stiffness that sets the step)."""
    solver = solver if isinstance(solver, Mapping) else {}
    integrator = solver.get("integrator", SOLVER["integrator"].default)
    if integrator == "projection":
        rule = solver.get("elastic_strain", DEFAULT_ELASTIC_STRAIN["projection"])
        wave = "shear wave speed c = sqrt(mu / rho) of the stiffest sauce"
        fix = ("Lower the shear modulus: raise solver.elastic_strain (now " + f"{rule:g}" + ", every mu by the rule)"
               if isinstance(rule, (int, float)) and rule > 0 else
               "Lower the shear modulus (a material's mu, solver.moduli_scale, or solver.elastic_strain > 0 for mu "
               "by the rule)")
    else:
        wave = "elastic wave speed c of the stiffest material (its kappa and mu)"
        fix = "Lower the stiffness (solver.moduli_scale, or a material's kappa and mu)"
    return (f"the stable time step is {dt:.3g} s, {seconds / dt:.3g} substeps for this frame (at most "
            f"{MAX_SUBSTEPS_PER_FRAME:,}). It is dt <= cfl dx / (c + max |v|) (docs/physics.md, 'Time step'; "
            f"solver.integrator {integrator}): the {wave}, the fastest particle ({max_speed:.3g} m/s) and the cell "
            f"size dx set it. {fix}, or use a larger domain.cell_size")


#: The largest coordinate of any point of a scene [m] (domain corners, shapes, emitters, keyframe positions): a
#: kilometre each way, far beyond any kitchen; larger values are typos that lose the grid's precision.
MAX_COORDINATE = 1000.0
#: The largest speed a scene may give anything [m/s] (velocities, solver.max_speed, emitter speeds).
MAX_SPEED = 1000.0
#: The strongest gravity [m/s^2] (100 g).
MAX_GRAVITY = 1000.0
#: The most OpenMP threads a scene or --threads may ask for (a million crashed the solver).
MAX_THREADS = 1024
#: Frame numbers are Blender's: from -1,048,574 to 1,048,574.
MAX_FRAME_NUMBER = 1_048_574
#: The finest grid cell [m] (0.1 mm; the paper's finest is 0.5 mm).
MIN_CELL_SIZE = 1e-4
#: The finest voxel of a surface file or a mesh's distance field [m]: OpenVDB refuses transforms much finer
#: ("Non-zero scale values required" below about 1e-5 m), and it did so in the middle of a bake.
MIN_VOXEL_SIZE = 2e-5
#: Mesh signed distance fields: voxel_size from cell_size / this to cell_size (1e-7 m raised an OpenVDB error).
MESH_VOXELS_PER_CELL_MAX = 16
#: The Gaussian smoothing of the surfacing spans at most this many voxels (its cost grows with the cube).
SMOOTHING_RADIUS_MAX_VOXELS = 16.0

#: A material's largest Herschel-Bulkley power h [-], consistency eta [Pa s^h], yield stress [Pa] and moduli [Pa]
#: (the paper's sauces: h 0.4-1, eta up to 31 Pa s^h, sigma_y up to 71 Pa, kappa 1e6 and mu 1e5 Pa).
MAX_H = 10.0
MAX_ETA = 1e6
MAX_SIGMA_Y = 1e6
MAX_MODULUS = 1e12

#: The widest narrow band a surface file may have [voxels] (OpenVDB's default is 3).
SURFACE_HALF_WIDTH_MAX = 32.0
#: The widest surface smoothing [m], and [particle spacings]: the smoothing's cost grows with its cube.
SMOOTHING_RADIUS_MAX = 0.01
SMOOTHING_RADIUS_MAX_SPACINGS = 8.0

BOUNDARIES = ("sticky", "slip", "separate", "periodic")
COLLIDER_BOUNDARIES = ("sticky", "slip", "separate")  # periodic is for domain walls only
WALLS = ("x-", "x+", "y-", "y+", "z-", "z+")


# --- fields ---------------------------------------------------------------------------------------------------

class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a field that must be given.
REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Field:
    """One field of a section.

    kind: "number", "int" (a whole number), "vec3" (a list of 3 numbers), "string", "bool", "list", "list[string]"
    or "any" (nested data that the section's own code checks).
    lo, hi: the allowed range of a number (hi closed; lo closed, or open with lo_open). In a scene, lo may name an
    earlier field of the same section whose value is the bound (an emitter's stop is >= its start). For a vec3, hi
    bounds each component from -hi to hi.
    unit: the SI unit that messages show ("" for none).
    default: the value when the field is absent, checked like a given one; REQUIRED: absent is an error. In a scene
    a callable default takes the values read so far and the section's context (e.g. the cell size), and a default
    of None makes the field optional: absent and null both mean "not given".
    choices: the allowed values of a string. check, allowed: a further test, and what it accepts in words.
    one_message: in a scene, report any failure as "must be <describe()>" instead of first the type, then the range
    (preset files always report so).
    """

    kind: str
    default: Any = REQUIRED
    lo: float | str | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""
    choices: tuple = ()
    check: Callable[[Any], bool] | None = None
    allowed: str = ""
    one_message: bool = False
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


_KIND_TEXT = {
    "number": "a finite number",
    "int": "a whole number",
    "vec3": "a list of 3 numbers",
    "string": "a string",
    "bool": "true or false",
    "list": "a list",
    "list[string]": "a list of strings",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _type_ok(kind: str, v: Any) -> bool:
    if kind == "number":
        return _is_number(v)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "vec3":
        return isinstance(v, (list, tuple)) and len(v) == 3 and all(_is_number(x) for x in v)
    if kind == "string":
        return isinstance(v, str)
    if kind == "bool":
        return isinstance(v, bool)
    if kind == "list":
        return isinstance(v, list)
    if kind == "list[string]":
        return isinstance(v, list) and all(isinstance(x, str) for x in v)
    if kind == "any":
        return True
    raise AssertionError(f"unknown field kind {kind!r}")


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"> {_num(lo)} and <= {_num(hi)}" if lo_open else f"from {_num(lo)} to {_num(hi)}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_num(lo)}"
    return f"<= {_num(hi)}"


def describe(f: Field, lo: float | None = None) -> str:
    """What a field allows, in words (``lo`` replaces a bound that names another field)."""
    lo = f.lo if lo is None else lo
    if f.choices:
        text = "one of " + ", ".join(c if c != "" else '""' for c in f.choices)  # "" shown, not left blank
    elif f.allowed:
        text = f.allowed
    elif f.kind in ("number", "int") and (lo is not None or f.hi is not None):
        text = f"{'a number' if f.kind == 'number' else 'a whole number'} {_range_text(lo, f.hi, f.lo_open)}"
    else:
        text = _KIND_TEXT[f.kind]
    return text + (f" [{f.unit}]" if f.unit else "")


def _accepts(f: Field, v: Any, lo: float | None) -> bool:
    if not _type_ok(f.kind, v) or (f.choices and v not in f.choices) or (f.check and not f.check(v)):
        return False
    if f.kind in ("number", "int"):
        if lo is not None and (v <= lo if f.lo_open else v < lo):
            return False
        if f.hi is not None and v > f.hi:
            return False
    if f.kind == "vec3" and f.hi is not None and any(abs(x) > f.hi for x in v):
        return False
    return True


# --- checks of one value, in a scene: each names the path of the field ----------------------------------------

def field_path(path: str, key: str | int) -> str:
    """The path of ``key`` inside ``path``: ``fills[0]``, ``fills[0].mixture``, or ``domain`` at the top."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def check_number(v: Any, path: str, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
                 unit: str = "") -> float:
    u = f" [{unit}]" if unit else ""
    if not _is_number(v):
        raise InputError(f"{path}: must be a finite number{u}, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise InputError(f"{path}: must be {'>' if lo_open else '>='} {lo:g}{u}, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(f"{path}: must be <= {hi:g}{u}, got {v!r}")
    return float(v)


def check_int(v: Any, path: str, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"{path}: must be a whole number, got {v!r}")
    if lo is not None and v < lo:
        raise InputError(f"{path}: must be >= {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(f"{path}: must be <= {hi}, got {v!r}")
    return v


def check_vec3(v: Any, path: str, unit: str = "", bound: float | None = None) -> tuple[float, float, float]:
    """A list of 3 finite numbers, each from -@a bound to @a bound if given."""
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise InputError(f"{path}: must be a list of 3 numbers{f' [{unit}]' if unit else ''}, got {v!r}")
    out = tuple(check_number(x, f"{path}[{i}]", unit=unit) for i, x in enumerate(v))
    if bound is not None:
        for i, x in enumerate(out):
            if abs(x) > bound:
                raise InputError(f"{path}[{i}]: must be from {-bound:g} to {bound:g}{f' [{unit}]' if unit else ''}, "
                                 f"got {v[i]!r}")
    return out  # type: ignore[return-value]


#: A direction, normal or quaternion shorter than this is taken as zero (the core normalises it).
MIN_LENGTH = 1e-9


def check_nonzero(v: Sequence[float], path: str) -> Sequence[float]:
    if not math.hypot(*v) >= MIN_LENGTH:
        raise InputError(f"{path}: must not be zero (a length of at least {MIN_LENGTH:g}), got {list(v)!r}")
    return v


def check_choice(v: Any, path: str, allowed: Sequence[str]) -> str:
    if v not in allowed:
        raise InputError(f"{path}: must be one of {', '.join(allowed)}, got {v!r}")
    return v


def read_json_file(path: Path, what: str) -> Any:
    """The parsed JSON of the file @a path, a @a what ("scene file", "preset file"); otherwise an InputError that
    names the file and says what is wrong (missing, a folder, not UTF-8, not JSON and where, nested too deeply)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what}") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read {what} ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a {what}: not UTF-8 text (byte {e.start}); a {what} is JSON") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}:{e.colno}: not valid JSON: {e.msg}") from None
    except RecursionError:
        raise InputError(f"{path}: not a {what}: its JSON is nested too deeply") from None


def whole_number(text, flag: str, lo: int, hi: int, what: str) -> int:
    """A whole number from the command line, from ``lo`` to ``hi``; the error names the flag and the value."""
    try:
        n = int(str(text).strip())
    except ValueError:
        n = None
    if n is None or not lo <= n <= hi:
        raise InputError(f"{flag}: must be a whole number of {what} from {lo} to {hi}, got {text!r}")
    return n


def check_output_file(path: Any, flag: str, suffixes: Sequence[str]) -> Path:
    """A file the command line is to write: not a folder, ending in one of @a suffixes, in a folder that exists
    (a typo in a path must not create folders silently)."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{flag} {p}: is a folder; give a file path ending in {' or '.join(suffixes)}")
    if p.suffix.lower() not in suffixes:
        raise InputError(f"{flag} {p}: must be a {' or '.join(suffixes)} file")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{flag} {p}: the folder {parent} does not exist; create it first")
    return p


def check_known(d: dict, path: str, allowed: Sequence[str]) -> None:
    """Unknown fields are errors: a misspelt field must not be silently ignored."""
    for k in d:
        if k not in allowed:
            raise InputError(f"{field_path(path, k)}: unknown field; allowed: {', '.join(allowed)}")


def check_object(d: Any, path: str, must_be: str = "an object") -> dict:
    if not isinstance(d, dict):
        raise InputError(f"{path or 'scene'}: must be {must_be}")
    return d


def check_value(f: Field, v: Any, path: str, lo: float | None = None) -> Any:
    """Check value ``v`` of field ``f`` (``lo`` replaces a bound that names another field)."""
    lo = f.lo if lo is None else lo
    if f.one_message and not _accepts(f, v, lo):
        raise InputError(f"{path}: must be {describe(f, lo)}, got {v!r}")
    given = v
    if f.kind == "number":
        v = check_number(v, path, lo, f.hi, f.lo_open, f.unit)
    elif f.kind == "int":
        v = check_int(v, path, lo, f.hi)
    elif f.kind == "vec3":
        v = check_vec3(v, path, f.unit, f.hi)
    elif f.choices:
        v = check_choice(v, path, f.choices)
    elif not _type_ok(f.kind, v):
        raise InputError(f"{path}: must be {_KIND_TEXT[f.kind]}, got {v!r}")
    if f.check and not f.check(v):
        raise InputError(f"{path}: must be {describe(f, lo)}, got {given!r}")
    return v


def check_field(d: dict, path: str, name: str, f: Field, got: dict | None = None) -> Any:
    """Read field ``name`` of object ``d`` (at ``path``) and check it; ``got`` holds the values read before it."""
    p = field_path(path, name)
    got = {} if got is None else got
    if name in d and not (d[name] is None and f.default is None):
        v = d[name]
    elif f.required:
        raise InputError(f"{p}: missing")
    else:
        v = f.default(got) if callable(f.default) else f.default
        if v is None:
            return None
    return check_value(f, v, p, got[f.lo] if isinstance(f.lo, str) else None)


def check_fields(d: dict, path: str, spec: Mapping[str, Field], context: dict | None = None) -> dict[str, Any]:
    """Check the fields of ``spec`` in object ``d``, in order; returns them with the defaults filled in."""
    got = dict(context or {})
    out: dict[str, Any] = {}
    for name, f in spec.items():
        got[name] = out[name] = check_field(d, path, name, f, got)
    return out


def check_section(d: Any, path: str, spec: Mapping[str, Field], must_be: str = "an object",
                  context: dict | None = None) -> dict[str, Any]:
    """Check object ``d`` against ``spec``: no unknown fields, the required ones given, every value allowed."""
    check_known(check_object(d, path, must_be), path, tuple(spec))
    return check_fields(d, path, spec, context)


# --- the sections of a simulation description -----------------------------------------------------------------

SIMULATION: dict[str, Field] = {
    "domain": Field("any", doc="the simulation box: min, max, cell_size, gravity, walls"),
    "materials": Field("list", default=[], one_message=True, allowed="a list of preset labels or material objects",
                       doc="optional: preset labels or inline materials; labels a mixture names are looked up "
                           "among the presets"),
    "blending": Field("string", default="nonlinear",
                      doc='"nonlinear", "linear", "labels", or any model of saucepan.blending (e.g. "bingham", '
                          '"general:q=0.6,p=0,f=0.116-3.2h+2.7h^2")'),
    "calibration": Field("string", default="measured", choices=("measured", "paper"),
                         doc="measured: rheometer values converted to the 3D model (docs/physics.md, 'Calibration: "
                             "rheometer to model'); paper: used as they are"),
    "solver": Field("any", default={}, doc="the solver's settings"),
    "fills": Field("list", default=[], doc="volumes filled at the start"),
    "emitters": Field("list", default=[], doc="nozzles"),
    "colliders": Field("list", default=[], doc="rigid solids, posed by keyframes"),
}

DOMAIN: dict[str, Field] = {
    "min": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="lower corner"),
    "max": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="upper corner"),
    "cell_size": Field("number", lo=MIN_CELL_SIZE, hi=1.0, unit="m", doc="grid cell width dx; the extent must be whole "
                                                                     "cells"),
    "walls": Field("any", default={}, doc="default, x-, x+, y-, y+, z-, z+: a boundary name or a WALL object"),
    "gravity": Field("vec3", default=(0.0, 0.0, -9.81), hi=MAX_GRAVITY, unit="m/s^2", doc="gravity"),
}

WALL: dict[str, Field] = {
    "boundary": Field("string", default="separate", choices=BOUNDARIES, doc="what the wall does to the sauce"),
    "friction": Field("number", default=0.0, lo=0, hi=10, doc="Coulomb friction coefficient [-]"),
    "velocity": Field("vec3", default=(0.0, 0.0, 0.0), hi=MAX_SPEED, unit="m/s", doc="wall velocity"),
}

MATERIAL: dict[str, Field] = {  # an inline material of a scene (a preset file is PRESET_SCHEMA)
    "label": Field("string", check=bool, allowed="a non-empty string", one_message=True,
                   doc="the label mixtures name"),
    "name": Field("any", default=lambda got: got["label"], doc="display name (default the label)"),
    "h": Field("number", lo=0, hi=MAX_H, lo_open=True, unit="-", doc="flow index h"),
    "eta": Field("number", lo=0, hi=MAX_ETA, lo_open=True, unit="Pa s^h", doc="consistency eta"),
    "sigma_y": Field("number", lo=0, hi=MAX_SIGMA_Y, unit="Pa", doc="yield stress"),
    "density": Field("number", lo=100, hi=5000, unit="kg/m^3", doc="density (as in a preset file)"),
    "kappa": Field("number", default=DEFAULT_KAPPA, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa", doc="bulk modulus"),
    "mu": Field("number", default=DEFAULT_MU, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa", doc="shear modulus"),
    "color": Field("any", default="#c8c8c8", doc="display colour #RRGGBB"),
}

#: solver.elastic_strain by integrator [-]: the projection's default takes every shear modulus from the flow curve
#: (docs/solver.md, "Shear modulus by a rule"); the explicit one keeps the materials' mu, as in every earlier build.
DEFAULT_ELASTIC_STRAIN = {"projection": 0.02, "explicit": 0.0}

SOLVER: dict[str, Field] = {
    "cfl": Field("number", default=0.5, lo=0, hi=1, lo_open=True, doc="CFL safety factor [-]"),
    "dt_max": Field("number", default=1e-3, lo=0, hi=1.0, lo_open=True, unit="s", doc="largest substep"),
    "particle_half_width": Field("number", default=0.25, lo=0, hi=0.5, lo_open=True, unit="cells",
                                 doc="uGIMP half width"),
    "moduli_scale": Field("number", default=1.0, lo=0, hi=100.0, lo_open=True, doc="factor on every bulk and shear modulus [-]"),
    "max_speed": Field("number", default=100.0, lo=0, hi=MAX_SPEED, lo_open=True, unit="m/s",
                       doc="speeds above this count as an instability"),
    "seed": Field("int", default=1, lo=0, hi=2 ** 32 - 1, one_message=True, doc="seed of the particles' jitter"),
    "threads": Field("int", default=None, lo=1, hi=MAX_THREADS, one_message=True, doc="OpenMP threads (default: all cores)"),
    "integrator": Field("string", default="projection", choices=("explicit", "projection"),
                        doc="how the volumetric stress (the bulk modulus term) is integrated: explicitly in the "
                            "particles' force, or by backward Euler as a pressure solve on the grid (docs/solver.md)"),
    "elastic_strain": Field("number", default=lambda got: DEFAULT_ELASTIC_STRAIN[got["integrator"]], lo=0, hi=0.5,
                            doc="> 0: every shear modulus follows mu = (sigma_y + eta reference_rate^h) / "
                                "elastic_strain [Pa] instead of the materials' mu x moduli_scale; 0: off "
                                "(default 0.02 with integrator projection, 0 with explicit) [-]"),
    "reference_rate": Field("number", default=10.0, lo=0, hi=1e4, lo_open=True, unit="1/s",
                            doc="the shear rate of the elastic_strain rule, one typical of the scene"),
    "pressure_tolerance": Field("number", default=1e-6, lo=0, hi=0.1, lo_open=True,
                                doc="integrator projection: the pressure solve's relative residual [-]"),
    "pressure_max_iterations": Field("int", default=500, lo=1, hi=100000, one_message=True,
                                     doc="integrator projection: CG iterations before the bake fails"),
    "pressure_preconditioner": Field("string", default="incomplete_cholesky",
                                     choices=("incomplete_cholesky", "jacobi"),
                                     doc="integrator projection: the CG's preconditioner, the incomplete Cholesky "
                                         "factor IC(0) of the cell matrix or its diagonal (docs/solver.md)"),
    "volume_ratio": Field("string", default="cell", choices=("cell", "particle"),
                          doc="integrator explicit: the volume ratio J in the bulk stress: each substep's change "
                              "averaged over the particles of a cell (F-bar), so that the sauce does not lock at "
                              "the paper's kappa, or each particle's own (earlier builds; locks) (docs/solver.md)"),
    "boundary_position": Field("string", default="nodes", choices=("nodes", "surface"),
                               doc="where the colliders' and walls' conditions act: at the grid nodes inside or on "
                                   "the solid, or at its surface, through ghost velocities mirrored from the sauce "
                                   "outside (docs/solver.md)"),
}

#: The fields of each shape, in the order the core's SDF constructors take them.
SHAPES: dict[str, dict[str, Field]] = {
    "plane": {"point": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="a point of the plane"),
              "normal": Field("vec3", hi=1e6, doc="the plane's normal, pointing out of the solid [-]")},
    "box": {"min": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="lower corner"),
            "max": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="upper corner")},
    "sphere": {"center": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="centre"),
               "radius": Field("number", lo=0, hi=MAX_COORDINATE, lo_open=True, unit="m", doc="radius")},
    "cylinder": {"a": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="axis start"),
                 "b": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="axis end"),
                 "radius": Field("number", lo=0, hi=MAX_COORDINATE, lo_open=True, unit="m", doc="radius")},
    "mesh": {"vertices": Field("any", doc="vertices, n by 3 [m]"),
             "triangles": Field("any", doc="triangles, m by 3 (0-based vertex indices)"),
             "voxel_size": Field("number", default=lambda got: got["cell_size"] / 2, lo=MIN_VOXEL_SIZE, hi=1.0,
                                 unit="m", doc="voxel size of the mesh's signed distance field (default cell_size / "
                                               "2), from cell_size / 16 to cell_size")},
}
FILL_SHAPES = ("box", "sphere", "cylinder", "mesh")
COLLIDER_SHAPES = ("plane",) + FILL_SHAPES

FILL: dict[str, Field] = {  # besides the shape's fields
    "mixture": Field("any", doc="mass weights per constituent label (normalised), e.g. {\"Ho\": 50, \"My\": 50}"),
    "velocity": Field("vec3", default=(0.0, 0.0, 0.0), hi=MAX_SPEED, unit="m/s", doc="initial velocity"),
    "jitter": Field("number", default=0.5, lo=0, hi=1,
                    doc="random offset of the seeded particles, fraction of their spacing [-]"),
}

EMITTER: dict[str, Field] = {
    "center": Field("vec3", hi=MAX_COORDINATE, unit="m", doc="nozzle centre"),
    "direction": Field("vec3", default=(0.0, 0.0, -1.0), hi=1e6, doc="flow direction [-]"),
    "radius": Field("number", lo=0, hi=MAX_COORDINATE, lo_open=True, unit="m", doc="nozzle radius"),
    "speed": Field("number", lo=0, hi=MAX_SPEED, lo_open=True, unit="m/s",
                   doc="outflow speed (give speed or flow_rate)"),
    "flow_rate": Field("number", lo=0, hi=1e3, lo_open=True, unit="m^3/s", doc="instead of speed: volume flow"),
    "start": Field("number", default=0.0, lo=0, hi=1e30, unit="s", doc="start time"),
    "stop": Field("number", default=1e30, lo="start", hi=1e30, unit="s", doc="stop time (default never)"),
    "mixture": FILL["mixture"],
    "jitter": Field("number", default=1.0, lo=0, hi=1,
                    doc="random offset of each emitted particle in its lattice cell, fraction of the spacing [-] "
                        "(1: anywhere in it; 0: a lattice, whose columns a spreading pile stretches into streaks)"),
}

COLLIDER: dict[str, Field] = {  # besides the shape's fields
    "boundary": Field("string", default="slip", choices=COLLIDER_BOUNDARIES,
                      doc="sticky: no slip; slip: normal velocity removed; separate: slip that lets go"),
    "friction": Field("number", default=0.0, lo=0, hi=10, doc="Coulomb friction coefficient [-]"),
    "motion": Field("any", default={"times": [0.0], "positions": [[0, 0, 0]], "rotations": [[1, 0, 0, 0]]},
                    doc="rigid keyframes, linear in position and slerped in rotation (default: at rest)"),
}

MOTION: dict[str, Field] = {
    "times": Field("any", doc="keyframe times [s], increasing"),
    "positions": Field("any", default=lambda got: [[0, 0, 0]] * len(got["times"]),
                       doc="translation per keyframe [m] (default none)"),
    "rotations": Field("any", default=lambda got: [[1, 0, 0, 0]] * len(got["times"]),
                       doc="rotation per keyframe, quaternion [w, x, y, z] (default none)"),
}


# --- checking a simulation description ------------------------------------------------------------------------

@dataclass
class Item:
    """A checked fill, emitter or collider: its shape (the SDF's kind and constructor arguments; None for an
    emitter) and the keyword arguments of the core's add_fill, add_emitter or add_collider."""

    shape: tuple[str, tuple] | None
    args: dict[str, Any]


@dataclass
class CheckedSimulation:
    """A checked simulation description, in SI units, ready for :func:`saucepan.sim.build` to construct."""

    domain: dict[str, Any]       # min, max [m], cell_size [m], gravity [m/s^2]
    walls: list[tuple]           # per wall of WALLS: (boundary, friction [-], velocity [m/s])
    materials: list[Material]    # the constituents, in the order of the mixtures' weights
    mixing: str                  # "blend" or "labels"
    model: Any                   # the blending model (None with "labels")
    calibration: str
    solver: dict[str, Any]       # the keyword arguments of the core's Simulation: cfl, dt_max, ..., seed
    threads: int | None
    fills: list[Item] = field(default_factory=list)
    emitters: list[Item] = field(default_factory=list)
    colliders: list[Item] = field(default_factory=list)


def check_domain(dom: Any) -> tuple[dict[str, Any], list[tuple]]:
    """The domain's box, cell size and gravity, and its six walls."""
    v = check_section(dom, "domain", DOMAIN)
    lo, hi, dx = v["min"], v["max"], v["cell_size"]
    for a in range(3):
        if hi[a] <= lo[a]:
            raise InputError(f"domain.max[{a}]: must exceed domain.min[{a}] = {lo[a]:g} [m], got {hi[a]:g}")
        cells = (hi[a] - lo[a]) / dx
        if abs(cells - round(cells)) > 1e-6 * max(1.0, cells):
            raise InputError(f"domain.cell_size: the domain's extent along {'xyz'[a]} ({hi[a] - lo[a]:g} m) must be "
                             f"a whole number of cells of {dx:g} m")
    n = [round((hi[a] - lo[a]) / dx) for a in range(3)]
    if n[0] * n[1] * n[2] > MAX_GRID_CELLS:
        raise InputError(f"domain.cell_size: {dx:g} m makes {n[0]} x {n[1]} x {n[2]} = {n[0] * n[1] * n[2]:.3g} cells; "
                         f"at most {MAX_GRID_CELLS:.3g} (512^3, about 6.4 GB of grid) are allowed: use a larger "
                         "cell size or a smaller domain")
    wd = check_object(v.pop("walls"), "domain.walls", "an object of wall: boundary")
    check_known(wd, "domain.walls", ("default",) + WALLS)
    walls = []
    for w in WALLS:
        spec = wd.get(w, wd.get("default", WALL["boundary"].default))
        spec = {"boundary": spec} if isinstance(spec, str) else spec
        s = check_section(spec, f"domain.walls.{w}", WALL, "a boundary name or an object with boundary, friction, "
                                                            "velocity")
        walls.append((s["boundary"], s["friction"], s["velocity"]))
    return v, walls


def check_material(d: Any, path: str) -> Material:
    """An inline material of a scene (rheometer values: h [-], eta [Pa s^h], sigma_y [Pa], density [kg/m^3])."""
    v = check_section(d, path, MATERIAL, "a preset label or an object with label, h, eta, sigma_y, density")
    return Material(label=v["label"], name=str(v["name"]), h=v["h"], eta=v["eta"], sigma_y=v["sigma_y"],
                    density=v["density"], kappa=v["kappa"], mu=v["mu"], color=str(v["color"]))


class Constituents:
    """The scene's materials: those it lists, then each preset a mixture names, at most MAX_CONSTITUENTS."""

    def __init__(self, listed: list, library: Library):
        self.library = library
        self.materials: list[Material] = []
        for i, m in enumerate(listed):
            mp = f"materials[{i}]"
            if isinstance(m, str):
                try:
                    self.materials.append(library.resolve(m))
                except InputError as e:
                    raise InputError(f"{mp}: {e}") from None
            else:
                self.materials.append(check_material(m, mp))

    def index(self, label: str, path: str) -> int:
        """The index of constituent ``label`` (a scene material or a preset, added on first use)."""
        for i, m in enumerate(self.materials):
            if m.label == label:
                return i
        try:
            m = self.library.resolve(label)
        except InputError:
            raise InputError(f"{path}: '{label}' is neither a scene material nor a preset; see 'saucepan presets "
                             "list'") from None
        for i, known in enumerate(self.materials):
            if known.label == m.label:
                return i
        if len(self.materials) >= MAX_CONSTITUENTS:
            raise InputError(f"{path}: at most {MAX_CONSTITUENTS} constituents per scene")
        self.materials.append(m)
        return len(self.materials) - 1

    def mixture(self, d: Any, path: str) -> list[float]:
        """A mixture {label: weight} as a weight per constituent."""
        if not isinstance(d, dict) or not d:
            raise InputError(f"{path}: must be an object of label: weight, e.g. {{\"Ho_b\": 0.5, \"My_b\": 0.5}}")
        w = [0.0] * len(self.materials)
        for label, weight in d.items():
            wp = field_path(path, label)
            if not _is_number(weight):
                raise InputError(f"{wp}: weight must be a finite number >= 0, got {weight!r}")
            if weight < 0:
                raise InputError(f"{wp}: weight must be >= 0, got {weight!r}")
            w[self.index(label, wp)] += float(weight)
        if sum(w) <= 0:
            raise InputError(f"{path}: the weights must not all be zero")
        return w


def check_blending(blending: str) -> tuple[str, Any]:
    """The core's mixing mode and blending model of a scene's ``blending``."""
    if blending == "labels":
        return "labels", None
    try:
        return "blend", get_model(blending)
    except InputError as e:
        raise InputError(f"blending: {str(e).split(': ', 1)[-1]}; or 'labels'") from None


def check_shape(d: dict, path: str, shapes: Sequence[str], item: Mapping[str, Field], cell_size: float
                ) -> tuple[str, tuple]:
    """The shape of a fill or collider as (kind, the SDF constructor's arguments); ``item``: its other fields."""
    kind = check_field(d, path, "shape", Field("string", choices=tuple(shapes)))
    check_known(d, path, ("shape",) + tuple(SHAPES[kind]) + tuple(item))
    v = check_fields(d, path, SHAPES[kind], {"cell_size": cell_size})
    if kind == "plane":
        check_nonzero(v["normal"], field_path(path, "normal"))
    elif kind == "box":
        for a in range(3):
            if v["max"][a] <= v["min"][a]:
                raise InputError(f"{field_path(path, 'max')}[{a}]: must exceed min[{a}] = {v['min'][a]:g} [m], "
                                 f"got {v['max'][a]:g}")
    elif kind == "cylinder":
        if v["a"] == v["b"]:
            raise InputError(f"{field_path(path, 'b')}: must differ from a")
    elif kind == "mesh":
        v["vertices"], v["triangles"] = check_mesh(v["vertices"], v["triangles"], path)
        vs, lo = v["voxel_size"], cell_size / MESH_VOXELS_PER_CELL_MAX
        if not lo <= vs <= cell_size:
            raise InputError(f"{field_path(path, 'voxel_size')}: must be from cell_size / {MESH_VOXELS_PER_CELL_MAX} = "
                             f"{lo:g} to cell_size = {cell_size:g} [m], got {vs:g}")
    return kind, tuple(v.values())


def check_mesh(vertices: Any, triangles: Any, path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n by 3, float) [m] and triangles (m by 3, int32 indices into them)."""
    try:
        verts = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError):
        verts = np.zeros(0)
    if verts.ndim != 2 or verts.shape[1] != 3 or not np.all(np.isfinite(verts)):
        raise InputError(f"{field_path(path, 'vertices')}: must be a list of [x, y, z] [m]")
    if verts.size and np.abs(verts).max() > MAX_COORDINATE:
        raise InputError(f"{field_path(path, 'vertices')}: every coordinate must be from {-MAX_COORDINATE:g} to "
                         f"{MAX_COORDINATE:g} [m], got {float(np.abs(verts).max()):g}")
    try:
        tris = np.asarray(triangles)
    except (TypeError, ValueError):
        tris = np.zeros(0)
    if tris.ndim != 2 or tris.shape[1] != 3 or tris.dtype.kind not in "iu":
        raise InputError(f"{field_path(path, 'triangles')}: must be a list of [i, j, k] vertex indices")
    if tris.size and (tris.min() < 0 or tris.max() >= len(verts)):
        raise InputError(f"{field_path(path, 'triangles')}: index {int(tris.max())} out of range for {len(verts)} "
                         "vertices")
    bad, edges = open_edges(tris)
    if bad:
        raise InputError(f"{field_path(path, 'triangles')}: not a closed surface: {bad} of its {edges} edges do not "
                         "join exactly two triangles; a fill or collider mesh needs an inside (close its holes)")
    return verts, tris.astype(np.int32)


def check_emitter(e: dict, path: str, constituents: Constituents) -> Item:
    check_known(e, path, tuple(EMITTER))
    if "speed" in e and "flow_rate" in e:
        raise InputError(f"{path}: give speed [m/s] or flow_rate [m^3/s], not both")
    unused = "speed" if "flow_rate" in e else "flow_rate"
    v = check_fields(e, path, {k: f for k, f in EMITTER.items() if k != unused})
    check_nonzero(v["direction"], field_path(path, "direction"))
    if unused == "speed":
        v["speed"] = v.pop("flow_rate") / (math.pi * v["radius"] ** 2)
    v["mixture"] = constituents.mixture(v["mixture"], field_path(path, "mixture"))
    return Item(None, v)


def check_motion(mo: Any, path: str) -> dict[str, list]:
    """A collider's keyframes: increasing times [s], positions [m], rotations (quaternions [w, x, y, z])."""
    check_known(check_object(mo, path, "an object with times, positions, rotations"), path, tuple(MOTION))
    times = check_field(mo, path, "times", MOTION["times"])
    if not isinstance(times, list) or not times:
        raise InputError(f"{path}.times: must be a non-empty list of times [s]")
    times = [check_number(t, f"{path}.times[{j}]", unit="s") for j, t in enumerate(times)]
    for j in range(1, len(times)):
        if times[j] <= times[j - 1]:
            raise InputError(f"{path}.times[{j}]: must exceed the previous time {times[j - 1]:g} s, got {times[j]:g}")
    got = {"times": times}
    positions = check_field(mo, path, "positions", MOTION["positions"], got)
    rotations = check_field(mo, path, "rotations", MOTION["rotations"], got)
    if not isinstance(positions, list) or len(positions) != len(times):
        raise InputError(f"{path}.positions: must hold one [x, y, z] [m] per time ({len(times)})")
    if not isinstance(rotations, list) or len(rotations) != len(times):
        raise InputError(f"{path}.rotations: must hold one quaternion [w, x, y, z] per time ({len(times)})")
    pos = [check_vec3(p, f"{path}.positions[{j}]", "m", MAX_COORDINATE) for j, p in enumerate(positions)]
    rots = []
    for j, q in enumerate(rotations):
        if not isinstance(q, (list, tuple)) or len(q) != 4:
            raise InputError(f"{path}.rotations[{j}]: must be a quaternion [w, x, y, z], got {q!r}")
        q = [check_number(x, f"{path}.rotations[{j}][{a}]") for a, x in enumerate(q)]
        rots.append(check_nonzero(q, f"{path}.rotations[{j}]"))
    return {"times": times, "positions": pos, "rotations": rots}


def check_simulation(d: Any, library: Library) -> CheckedSimulation:
    """Check a whole simulation description (dicts and lists, as parsed from JSON); ``library`` resolves presets."""
    top = check_fields(check_object(d, ""), "", SIMULATION)
    domain, walls = check_domain(top["domain"])
    constituents = Constituents(top["materials"], library)
    # Mixtures name their materials; resolve them all first so that the number of constituents is known.
    for name in ("fills", "emitters"):
        for i, item in enumerate(top[name]):
            mix = check_field(check_object(item, f"{name}[{i}]"), f"{name}[{i}]", "mixture", FILL["mixture"])
            if isinstance(mix, dict):
                for label in mix:
                    constituents.index(label, f"{name}[{i}].mixture.{label}")
    if not constituents.materials:
        raise InputError("materials: the scene names no material (give fills or emitters a mixture)")
    mixing, model = check_blending(top["blending"])
    solver = check_section(top["solver"], "solver", SOLVER)
    threads = solver.pop("threads")
    out = CheckedSimulation(domain, walls, constituents.materials, mixing, model, top["calibration"], solver, threads)
    dx = domain["cell_size"]
    for i, f in enumerate(top["fills"]):
        fp = f"fills[{i}]"
        shape = check_shape(f, fp, FILL_SHAPES, FILL, dx)
        v = check_fields(f, fp, FILL)
        v["mixture"] = constituents.mixture(v["mixture"], f"{fp}.mixture")
        out.fills.append(Item(shape, v))
    for i, e in enumerate(top["emitters"]):
        item = check_emitter(e, f"emitters[{i}]", constituents)
        c, lo, hi = item.args["center"], domain["min"], domain["max"]
        if not all(lo[a] <= c[a] <= hi[a] for a in range(3)):
            raise InputError(f"emitters[{i}].center: must lie inside the domain, from {list(lo)} to {list(hi)} [m], "
                             f"got {list(c)}")
        if item.args["speed"] > solver["max_speed"]:
            raise InputError(f"emitters[{i}].speed: must be <= solver.max_speed = {solver['max_speed']:g} [m/s] "
                             f"(faster counts as an instability), got {item.args['speed']:g}")
        out.emitters.append(item)
    for i, c in enumerate(top["colliders"]):
        cp = f"colliders[{i}]"
        shape = check_shape(check_object(c, cp), cp, COLLIDER_SHAPES, COLLIDER, dx)
        v = check_fields(c, cp, COLLIDER)
        v.update(check_motion(v.pop("motion"), f"{cp}.motion"))
        out.colliders.append(Item(shape, v))
    return out


# --- the sections a scene file adds (saucepan.scene) ----------------------------------------------------------

SCENE_FORMAT = "saucepan.scene/1"

SCENE: dict[str, Field] = {  # every top-level field of a scene file, in the documented order
    "format": Field("string", choices=(SCENE_FORMAT,), doc="the format and its version"),
    "name": Field("string", default=lambda got: got["file_stem"], doc="display name (default the file's name)"),
    "description": Field("any", default="", doc="free text"),
    "units": Field("string", default="SI", choices=("SI",), doc="metres, seconds, kilograms, pascals"),
    "time": Field("any", default={}, doc="the frames"),
    **SIMULATION,
    "surfacing": Field("any", default={}, doc="how the surface files are made from the particles"),
    "output": Field("any", default={}, doc="which files a bake writes"),
}

TIME: dict[str, Field] = {
    "fps": Field("number", default=50.0, lo=0, hi=1000.0, lo_open=True, unit="1/s", doc="frames per second"),
    "frame_start": Field("int", default=1, lo=-MAX_FRAME_NUMBER, hi=MAX_FRAME_NUMBER,
                         doc="first frame: the state at t = 0"),
    "frame_end": Field("int", default=lambda got: got["frame_start"] + 49, lo="frame_start", hi=MAX_FRAME_NUMBER,
                       doc="last frame, inclusive (default frame_start + 49)"),
}

SURFACING: dict[str, Field] = {  # the context's "spacing" is the particle spacing [m], cell_size / 2
    "voxel_size": Field("number", default=lambda got: got["spacing"] / 2, lo=MIN_VOXEL_SIZE, hi=1.0, unit="m",
                        doc="surface voxel size (default cell_size / 4), from cell_size / 16 to cell_size"),
    "smoothing_radius": Field("number", default=lambda got: 1.2 * got["spacing"], lo=0,
                              hi=SMOOTHING_RADIUS_MAX, unit="m",
                              doc="standard deviation of the Gaussian that smooths the particles' volume fraction "
                                  "(default 0.6 cell_size, 1.2 particle spacings)"),
    "half_width": Field("number", default=3.0, lo=1, hi=SURFACE_HALF_WIDTH_MAX, unit="voxels",
                        doc="narrow band half width"),
    "keep_volume": Field("bool", default=True,
                         doc="draw the surface at the level of the smoothed volume fraction that encloses the "
                             "particles' volume (else at 1/2)"),
}

OUTPUT: dict[str, Field] = {
    "surface": Field("bool", default=True, doc="write surface_####.vdb"),
    "points": Field("bool", default=True, doc="write particles_####.vdb"),
    "mesh": Field("bool", default=False,
                  doc="write mesh_####.ply, a triangle mesh of the surface with per-vertex velocity and mixing "
                      "ratios (needs surface: it is drawn from the surface file; docs/surfacing.md)"),
    "checkpoint_every": Field("int", default=10, lo=1, hi=MAX_FRAMES, doc="solver checkpoint interval [frames]"),
}


# --- preset files (saucepan.preset) ---------------------------------------------------------------------------

PRESET_FORMAT = "saucepan.preset/1"

_LABEL = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_ALIAS = re.compile(r"^[a-z][a-z0-9-]*$")
_COLOR = re.compile(r"^#[0-9A-Fa-f]{6}$")


def is_label(s: str) -> bool:
    return bool(_LABEL.match(s))


def is_alias_list(v: list[str]) -> bool:
    return all(_ALIAS.match(s) for s in v)


def is_color(s: str) -> bool:
    return bool(_COLOR.match(s))


#: The one schema every preset file is validated against.
#: The groups of the Blender add-on's preset picker ("" for a preset of no group, listed under Other).
PRESET_GROUPS = ("", "sweet", "savoury", "condiments")
#: The kinds of default material the add-on gives a sauce (docs/addon.md, "Materials"); "" is glossy.
PRESET_LOOKS = ("", "clear", "creamy", "glossy")

PRESET_SCHEMA: dict[str, Field] = {
    "schema": Field("string", choices=(PRESET_FORMAT,), doc="format version"),
    "label": Field("string", check=is_label, allowed="a label of letters, digits and _ starting with a letter",
                   doc="the paper's label, superscripts written with an underscore (Ho_b)"),
    "name": Field("string", check=lambda s: bool(s.strip()), allowed="a non-empty string", doc="display name"),
    "aliases": Field("list[string]", default=[], check=is_alias_list,
                     allowed="a list of lower-case names (letters, digits, -)", doc="artist names that resolve here"),
    "h": Field("number", lo=0, hi=MAX_H, lo_open=True, unit="-", doc="Herschel-Bulkley power"),
    "eta": Field("number", lo=0, hi=MAX_ETA, lo_open=True, unit="Pa s^h", doc="consistency"),
    "sigma_y": Field("number", lo=0, hi=MAX_SIGMA_Y, unit="Pa", doc="yield stress"),
    "density": Field("number", lo=100, hi=5000, unit="kg/m^3", doc="mass density"),
    "kappa": Field("number", default=DEFAULT_KAPPA, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa",
                   doc="bulk modulus (section 4.6)"),
    "mu": Field("number", default=DEFAULT_MU, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa",
                doc="shear modulus (section 4.6)"),
    "color": Field("string", check=is_color, allowed='an sRGB colour "#RRGGBB"', doc="display colour"),
    "group": Field("string", default="", choices=PRESET_GROUPS,
                   doc="where the add-on's preset picker lists it (\"\": under Other)"),
    "look": Field("string", default="", choices=PRESET_LOOKS,
                  doc="the add-on's default material: clear (translucent), creamy (opaque, subsurface) or glossy "
                      "(opaque); \"\" is glossy"),
    "specimen": Field("string", default="", doc="what was measured"),
    "brand": Field("string", default="", doc="brand of the specimen"),
    "temperature_c": Field("number", default=None, lo=-50, hi=150, unit="degC", doc="temperature of the measurement"),
    "geometry": Field("string", default="", choices=("", "cone", "parallel"), doc="rheometer geometry"),
    "source": Field("string", doc="where h, eta and sigma_y come from"),
    "density_source": Field("string", doc="where the density comes from"),
    "density_from_paper": Field("bool", doc="false: the paper gives no densities"),
    "notes": Field("string", default="", doc="anything else"),
}


def validate(data: Any, schema: Mapping[str, Field], where: str, path: str = "") -> dict[str, Any]:
    """Validate a preset file's ``data`` against ``schema``; return it with defaults filled in.

    ``where`` names the file (or other source) for messages; ``path`` is the prefix of the field path. Every
    failure says "must be <describe()>"; unknown fields are errors.
    """
    prefix = f"{where}: " if where else ""
    if not isinstance(data, dict):
        raise InputError(f"{prefix}{path or 'top level'}: must be a JSON object, got {type(data).__name__}")
    out: dict[str, Any] = {}
    for key in data:
        if key not in schema:
            raise InputError(f"{prefix}{path}{key}: unknown field; allowed fields: {', '.join(sorted(schema))}")
    for name, f in schema.items():
        full = f"{path}{name}"
        if name not in data:
            if f.required:
                raise InputError(f"{prefix}{full}: missing; must be {describe(f)}")
            out[name] = f.default
            continue
        if not _accepts(f, data[name], f.lo):
            raise InputError(f"{prefix}{full}: must be {describe(f)}, got {data[name]!r}")
        out[name] = data[name]
    return out


# --- the documented ranges ------------------------------------------------------------------------------------

def scene_ranges() -> list[tuple[str, str]]:
    """Every numeric field of a scene file and its range in words, as docs/scenes.md lists them (a test holds the
    document to this): the specs are the one source of the limits."""
    shape_fields = {}
    for kind in COLLIDER_SHAPES:
        for k, f in SHAPES[kind].items():
            shape_fields.setdefault(k, f)
    groups = [("time", TIME), ("domain", DOMAIN), ("domain.walls.*", WALL), ("materials[]", MATERIAL),
              ("solver", SOLVER), ("fills[], colliders[]", shape_fields), ("fills[]", FILL), ("emitters[]", EMITTER),
              ("colliders[]", COLLIDER), ("surfacing", SURFACING), ("output", OUTPUT)]
    rows = []
    for prefix, spec in groups:
        for name, f in spec.items():
            if f.kind not in ("number", "int", "vec3"):
                continue
            if f.kind == "vec3":
                text = f"each component from {_num(-f.hi)} to {_num(f.hi)}"
            elif isinstance(f.lo, str):
                text = f"from {f.lo} to {_num(f.hi)}"
            else:
                text = _range_text(f.lo, f.hi, f.lo_open)
            rows.append((f"{prefix}.{name}", text + (f" [{f.unit}]" if f.unit else "")))
    return rows
