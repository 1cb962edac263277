"""Building a simulation from plain data (dicts and lists, as parsed from JSON), and running it.

The description (the scene file of ``saucepan bake`` builds on it) is checked in full by :mod:`saucepan.schema`
(which holds every field's kind, range, unit and default) before anything is built; every error names the path of
the bad field and what is allowed, e.g. ``fills[0].mixture.Ho_b: weight must be >= 0, got -1``.
Units are SI: metres, seconds, kilograms, pascals.

    domain:     min [m], max [m], cell_size [m], gravity [m/s^2],
                walls: {default, x-, x+, y-, y+, z-, z+}: a boundary name or {boundary, friction, velocity [m/s],
                wetting (air|neutral|wet), contact_angle [degree] (neutral)}
                (boundaries: sticky, slip, separate, periodic)
    materials:  optional list of preset labels or inline {label, h, eta, sigma_y, density, kappa?, mu?};
                every label named in a mixture that is not listed is looked up among the presets
    blending:   "nonlinear" (default), "linear", "labels", or any model of saucepan.blending (e.g. "bingham",
                "general:q=0.6,p=0,f=0.116-3.2h+2.7h^2")
    calibration: "measured" (default: rheometer values converted to the 3D model, docs/physics.md, section
                "Calibration: rheometer to model") or "paper" (used as they are)
    solver:     cfl [-], dt_max [s], particle_half_width [cells], moduli_scale [-], max_speed [m/s], seed, threads,
                integrator ("explicit" or "projection"), pressure_tolerance [-], pressure_max_iterations,
                elastic_strain [-], reference_rate [1/s] (the shear modulus by a rule), volume_ratio ("cell": F-bar,
                or "particle": the explicit path's J in the bulk stress), boundary_position ("nodes" or "surface":
                where the colliders' and walls' conditions act), surface_tension ("off", the default, or "on":
                whether the materials' surface_tension gamma [N/m] acts)
    fills:      [{shape: box|sphere|cylinder|mesh, ..., mixture: {label: weight}, velocity [m/s]}]
    emitters:   [{center [m], direction, radius [m], speed [m/s] or flow_rate [m^3/s], start [s], stop [s], mixture}]
    colliders:  [{shape: plane|box|sphere|cylinder|mesh, ..., boundary, friction, wetting (air|neutral|wet),
                  contact_angle [degree] (neutral), motion: {times [s], positions [m], rotations [w, x, y, z]}}]
"""

from __future__ import annotations

from dataclasses import dataclass

from . import _core
from .errors import InputError
from .materials import Material
from .presets import Library, load_library
from .schema import SCENE, check_known, check_number, check_object, check_simulation


@dataclass
class Built:
    """A simulation with what it was built from."""

    sim: _core.Simulation
    materials: list[Material]
    description: dict
    threads: int | None


class Simulation:
    """A running simulation built from plain data: ``Simulation(description)``.

    ``advance(seconds)`` releases the GIL; ``cancel()`` (from any thread) stops it with :class:`Cancelled`.
    ``positions``, ``velocities``, ``mixture`` and ``dynamic_mixture`` are zero-copy numpy views, valid until the
    particle count changes (fetch them again after ``advance``).
    """

    def __init__(self, description: dict, library: Library | None = None, cancel: _core.CancelToken | None = None):
        b = build(description, library, cancel)
        self._sim = b.sim
        self.materials = b.materials
        self.description = b.description
        self.threads = b.threads
        if b.threads:
            self._sim.threads = b.threads  # applied by the core on whichever thread advances it

    def advance(self, seconds: float) -> None:
        check_number(seconds, "seconds", 0.0, unit="s")
        self._sim.advance(seconds)

    def cancel(self) -> None:
        self._sim.cancel()

    def __getattr__(self, name: str):  # the core's read-outs: time, positions, velocities, ...
        return getattr(self._sim, name)

    @property
    def core(self) -> _core.Simulation:
        return self._sim


#: The core's SDF constructors by shape, taking the shape's fields in the order of saucepan.schema.SHAPES.
SDF = {"plane": _core.PlaneSdf, "box": _core.BoxSdf, "sphere": _core.SphereSdf, "cylinder": _core.CylinderSdf,
       "mesh": _core.mesh_sdf}


def _sdf(shape: tuple[str, tuple], cancel: _core.CancelToken | None = None) -> _core.Sdf:
    kind, args = shape
    return SDF[kind](*args, cancel=cancel) if kind == "mesh" else SDF[kind](*args)


def build(description: dict, library: Library | None = None, cancel: _core.CancelToken | None = None) -> Built:
    """Check ``description`` in full, then build the core simulation (fills seeded, colliders and emitters added).
    ``cancel`` stops the long parts, voxelising meshes and seeding fills, with ``_core.Cancelled``."""
    # a scene's fields (a whole scene file's data builds its simulation); a misspelt one is an error, as in a file
    check_known(check_object(description, ""), "", tuple(SCENE))
    c = check_simulation(description, library or load_library())
    d = c.domain
    sim = _core.Simulation(d["min"], d["max"], d["cell_size"], c.walls, d["gravity"],
                           c.materials,
                           mixing=c.mixing, model=c.model, calibration=c.calibration,
                           wall_wetting=d["wall_wetting"],
                           wall_contact_angle=d["wall_contact_angle"], **c.heat, **c.solver)
    for i, f in enumerate(c.fills):
        if sim.add_fill(_sdf(f.shape, cancel), **f.args, cancel=cancel) == 0:
            raise InputError(f"fills[{i}]: the volume holds no particle inside the domain")
    for e in c.emitters:
        sim.add_emitter(**e.args)
    for col in c.colliders:
        sim.add_collider(_sdf(col.shape, cancel), **col.args)
    return Built(sim, c.materials, description, c.threads)
