"""The simulation description of :mod:`saucepan.sim` (the part of a scene the solver runs): the specs of its
sections (domain, walls, materials, solver, shapes, fills, emitters, colliders and their motion) and
:func:`check_simulation`, which checks a whole description and returns plain checked values, named like the
core's arguments, for :func:`saucepan.sim.build` to construct."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ..blending import get_model
from ..errors import InputError
from ..materials import DEFAULT_KAPPA, DEFAULT_MU, Material
from ..meshio import open_edges
from .fields import (Field, _is_number, check_field, check_fields, check_known, check_nonzero, check_number,
                     check_object, check_section, check_vec3, field_path)
from .limits import (BOUNDARIES, COLLIDER_BOUNDARIES, MAX_COLLIDERS, MAX_CONSTITUENTS, MAX_COORDINATE, MAX_EMITTERS,
                     MAX_ETA, MAX_FILLS, MAX_GRAVITY, MAX_GRID_CELLS, MAX_H, MAX_MODULUS, MAX_SIGMA_Y, MAX_SPEED,
                     MAX_SURFACE_TENSION, MAX_THREADS, MESH_VOXELS_PER_CELL_MAX, MIN_CELL_SIZE, MIN_VOXEL_SIZE, WALLS)
from .heat import DOMAIN_HEAT, ITEM_HEAT, SOLID_HEAT, check_heat
from .wetting import CONTACT_ANGLE, WETTING_DOC, WETTINGS, contact_angle
from .preset import LABEL_ALLOWED, is_label

if TYPE_CHECKING:
    from ..presets import Library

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
    **DOMAIN_HEAT,
}

WALL: dict[str, Field] = {
    "boundary": Field("string", default="separate", choices=BOUNDARIES, doc="what the wall does to the sauce"),
    "friction": Field("number", default=0.0, lo=0, hi=10, doc="Coulomb friction coefficient [-]"),
    "velocity": Field("vec3", default=(0.0, 0.0, 0.0), hi=MAX_SPEED, unit="m/s", doc="wall velocity"),
    "wetting": Field("string", default="neutral", choices=WETTINGS, doc=WETTING_DOC),
    "contact_angle": CONTACT_ANGLE,
    **SOLID_HEAT,
}

MATERIAL: dict[str, Field] = {  # an inline material of a scene (a preset file is PRESET_SCHEMA)
    "label": Field("string", check=is_label, allowed=LABEL_ALLOWED, one_message=True,
                   doc="the label mixtures name (as a preset's: it names the frame files' mix_<label> grids)"),
    "name": Field("any", default=lambda got: got["label"], doc="display name (default the label)"),
    "h": Field("number", lo=0, hi=MAX_H, lo_open=True, unit="-", doc="flow index h"),
    "eta": Field("number", lo=0, hi=MAX_ETA, lo_open=True, unit="Pa s^h", doc="consistency eta"),
    "sigma_y": Field("number", lo=0, hi=MAX_SIGMA_Y, unit="Pa", doc="yield stress"),
    "density": Field("number", lo=100, hi=5000, unit="kg/m^3", doc="density (as in a preset file)"),
    "kappa": Field("number", default=DEFAULT_KAPPA, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa", doc="bulk modulus"),
    "mu": Field("number", default=DEFAULT_MU, lo=0, hi=MAX_MODULUS, lo_open=True, unit="Pa", doc="shear modulus"),
    "surface_tension": Field("number", default=0.0, lo=0, hi=MAX_SURFACE_TENSION, unit="N/m",
                             doc="surface tension coefficient gamma, 0: none (docs/solver.md, 'Surface tension')"),
    "color": Field("any", default="#c8c8c8", doc="display colour #RRGGBB"),
    "conductivity": Field("number", default=None, lo=0, hi=10, lo_open=True, unit="W/(m K)",
                          doc="thermal conductivity k (a scene of differing temperatures needs it)"),
    "specific_heat": Field("number", default=None, lo=0, hi=10000, lo_open=True, unit="J/(kg K)",
                           doc="specific heat capacity c (with conductivity)"),
}

#: solver.elastic_strain by integrator [-]: the projection's default takes every shear modulus from the flow curve
#: (docs/solver.md, "Shear modulus by a rule"); the explicit one keeps the materials' mu, as in every earlier build.
DEFAULT_ELASTIC_STRAIN = {"projection": 0.02, "explicit": 0.0}

SOLVER: dict[str, Field] = {
    "cfl": Field("number", default=0.5, lo=0, hi=1, lo_open=True, doc="CFL safety factor [-]"),
    "dt_max": Field("number", default=1e-3, lo=0, hi=1.0, lo_open=True, unit="s", doc="largest substep"),
    "particle_half_width": Field("number", default=0.25, lo=0, hi=0.5, lo_open=True, unit="cells",
                                 doc="uGIMP half width"),
    "moduli_scale": Field("number", default=1.0, lo=0, hi=100.0, lo_open=True,
                          doc="factor on every bulk and shear modulus [-]"),
    "max_speed": Field("number", default=100.0, lo=0, hi=MAX_SPEED, lo_open=True, unit="m/s",
                       doc="speeds above this count as an instability"),
    "seed": Field("int", default=1, lo=0, hi=2 ** 32 - 1, one_message=True, doc="seed of the particles' jitter"),
    "threads": Field("int", default=None, lo=1, hi=MAX_THREADS, one_message=True,
                     doc="OpenMP threads (default: all cores)"),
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
    "surface_tension": Field("string", default="off", choices=("off", "on"),
                             doc="on: the materials' surface_tension gamma [N/m] acts (a continuum surface force, "
                                 "docs/solver.md); off: it is 0 for the solver, as in Houdini's and Blender's "
                                 "fluids, whose surface tension is off until turned on"),
    "boundary_position": Field("string", default="nodes", choices=("nodes", "surface"),
                               doc="where the colliders' and walls' conditions act: at the grid nodes inside or on "
                                   "the solid, or at its surface, through ghost velocities mirrored from the sauce "
                                   "outside (docs/solver.md)"),
    "surface_tension_force": Field("string", default="csf", choices=("csf", "balanced"),
                                   doc="how the surface tension's force acts: csf, the continuum surface force on "
                                       "the grid nodes (either integrator), or balanced, a pressure gamma kappa's "
                                       "traction in the pressure solve's own operator (integrator projection only; "
                                       "a drop of one curvature is at rest) (docs/solver.md)"),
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
    **ITEM_HEAT,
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
    **ITEM_HEAT,
}

COLLIDER: dict[str, Field] = {  # besides the shape's fields
    "boundary": Field("string", default="slip", choices=COLLIDER_BOUNDARIES,
                      doc="sticky: no slip; slip: normal velocity removed; separate: slip that lets go"),
    "friction": Field("number", default=0.0, lo=0, hi=10, doc="Coulomb friction coefficient [-]"),
    "wetting": Field("string", default="neutral", choices=WETTINGS, doc=WETTING_DOC),
    "contact_angle": CONTACT_ANGLE,
    "motion": Field("any", default={"times": [0.0], "positions": [[0, 0, 0]], "rotations": [[1, 0, 0, 0]]},
                    doc="rigid keyframes, linear in position and slerped in rotation (default: at rest)"),
    **SOLID_HEAT,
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
    heat: dict[str, Any] = field(default_factory=dict)  # the core's heat arguments (schema/heat.py); {}: none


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
                         f"at most {MAX_GRID_CELLS:.3g} (512^3) are allowed, a guard against a typo in the cell "
                         "size (the grid is sparse: its memory follows the sauce): use a larger cell size or a smaller "
                         "domain")
    wd = check_object(v.pop("walls"), "domain.walls", "an object of wall: boundary")
    check_known(wd, "domain.walls", ("default",) + WALLS)
    walls, wetting, angles, heat = [], [], [], []
    for w in WALLS:
        spec = wd.get(w, wd.get("default", WALL["boundary"].default))
        spec = {"boundary": spec} if isinstance(spec, str) else spec
        s = check_section(spec, f"domain.walls.{w}", WALL, "a boundary name or an object with boundary, friction, "
                                                            "velocity")
        walls.append((s["boundary"], s["friction"], s["velocity"]))
        wetting.append(s["wetting"])
        angles.append(contact_angle(s, f"domain.walls.{w}"))
        heat.append((s["temperature"], s["heat_transfer"]))
    v["wall_wetting"] = wetting  # the core's Simulation(wall_wetting=...)
    v["wall_contact_angle"] = angles  # [rad]
    v["wall_heat"] = heat        # for check_heat
    return v, walls


def check_material(d: Any, path: str) -> Material:
    """An inline material of a scene (rheometer values: h [-], eta [Pa s^h], sigma_y [Pa], density [kg/m^3])."""
    v = check_section(d, path, MATERIAL, "a preset label or an object with label, h, eta, sigma_y, density")
    return Material(label=v["label"], name=str(v["name"]), h=v["h"], eta=v["eta"], sigma_y=v["sigma_y"],
                    density=v["density"], kappa=v["kappa"], mu=v["mu"], surface_tension=v["surface_tension"],
                    color=str(v["color"]), conductivity=v["conductivity"], specific_heat=v["specific_heat"])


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
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise InputError(f"{field_path(path, 'vertices')}: must be a list of [x, y, z] [m]")
    if not np.all(np.isfinite(verts)):
        i = int(np.flatnonzero(~np.isfinite(verts).all(axis=1))[0])
        raise InputError(f"{field_path(path, 'vertices')}[{i}]: must be 3 finite numbers [m], got "
                         f"{verts[i].tolist()}")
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
        bad = int(tris.min()) if tris.min() < 0 else int(tris.max())
        raise InputError(f"{field_path(path, 'triangles')}: index {bad} out of range: {len(verts)} vertices, "
                         f"indices 0 to {len(verts) - 1}")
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


#: The most items of each list of a scene (schema/limits.py says why these counts).
MAX_ITEMS = {"fills": MAX_FILLS, "emitters": MAX_EMITTERS, "colliders": MAX_COLLIDERS}


def check_counts(d: Any) -> None:
    """How many fills, emitters and colliders @a d (a scene or a simulation description) holds, checked before
    anything per item is read or built: each costs time at every substep (emitters, colliders) or at setup (fills),
    and a file of a million of them otherwise ran for minutes or filled the memory."""
    if not isinstance(d, dict):
        return
    for name, limit in MAX_ITEMS.items():
        items = d.get(name)
        if isinstance(items, list) and len(items) > limit:
            raise InputError(f"{name}: at most {limit} {name} in a scene, got {len(items):,}")


def check_simulation(d: Any, library: Library) -> CheckedSimulation:
    """Check a whole simulation description (dicts and lists, as parsed from JSON); ``library`` resolves presets."""
    check_counts(d)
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
    if solver["surface_tension_force"] == "balanced" and solver["integrator"] != "projection":
        raise InputError(f"solver.surface_tension_force: 'balanced' acts in the pressure solve, so it needs "
                         f"solver.integrator 'projection', got '{solver['integrator']}' (allowed with it: 'csf')")
    materials = constituents.materials
    if solver.pop("surface_tension") == "off":  # the solver sees gamma = 0; the materials keep theirs
        materials = [replace(m, surface_tension=0.0) for m in materials]
    out = CheckedSimulation(domain, walls, materials, mixing, model, top["calibration"], solver, threads)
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
        v["contact_angle"] = contact_angle(v, cp)
        v.update(check_motion(v.pop("motion"), f"{cp}.motion"))
        out.colliders.append(Item(shape, v))
    check_heat(out, domain.pop("wall_heat"), WALLS)
    return out
