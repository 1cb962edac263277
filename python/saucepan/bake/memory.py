"""How much memory a bake takes at its peak, estimated before the grid is allocated, so that a scene that cannot fit
is refused with a message naming the cell size (``saucepan bake --force`` bakes anyway; docs/scenes.md, Memory).

The bytes per grid node and per particle are the core's (``_core.Simulation.grid_bytes`` and
``bytes_per_particle`` of a built simulation); tests/bake/test_memory.py checks each figure here against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

#: Grid nodes per cell of sauce (8 particles) the memory estimate allows. The grid is sparse (docs/solver.md, "The
#: grid's storage"): it holds the blocks of 4^3 nodes the particles reach, which the example scenes' previews
#: measured at 5 (the celery) to 21 (the nozzle's thin stream) nodes per cell of sauce.
NODES_PER_SAUCE_CELL = 32


#: What the projection's pressure solve keeps per grid node (``_core.Simulation.grid_bytes``): its boundary
#: condition (a direction and a wall velocity in doubles, a kind and a friction, 56 bytes) and a cell slot and a
#: node slot (ints) [bytes]; and per particle its cell's slot (an int).
PROJECTION_NODE_BYTES = 64
PROJECTION_PARTICLE_BYTES = 4
#: What the explicit integrator's F-bar (solver.volume_ratio "cell") keeps: per grid node a cell slot (an int), per
#: particle its cell's slot (an int) and its J at the substep's start (a double) [bytes].
FBAR_NODE_BYTES = 4
FBAR_PARTICLE_BYTES = 12
#: What the surface tension's force keeps per grid node (docs/solver.md, "Surface tension", Memory) [bytes]: the
#: smoothing's buffer (a double), the gradient, normal and velocity change (3 Vec3), the curvature marks (6 bytes),
#: the band's curvature index (8), six curvatures and six column heights (12 doubles), and per block of 64 nodes its
#: 27 neighbours' slots, its key, its band flag and its body's marks (a flag, a slot, a flag: 119 bytes, 2 a node);
#: the nodes' volume (a double) as well, unless the mixing keeps it already.
TENSION_NODE_BYTES = 198
#: With a solid that wets (a wall or collider whose wetting is not "air"): the fraction and the fraction carried into
#: the solids (2 doubles), each node's nearest solid (48 bytes), and per block a flag and a key (1 a node).
WETTING_NODE_BYTES = 65
#: With a contact angle on any solid: the solid's normal and angle per node (a Vec3 and a double).
CONTACT_ANGLE_NODE_BYTES = 32
#: With solver.surface_tension_force "balanced": the nodes' pressure gamma kappa (a double) and its traction's impulse
#: (a Vec3, for a free body's net force); when the constituents' surface tensions differ: the nodes' gamma sum (a
#: double).
BALANCED_NODE_BYTES = 32
GAMMA_NODE_BYTES = 8
#: With temperature as state (schema/heat.py): nine doubles a node (heat capacity, temperature, volume, heat rate,
#: change, free-surface fraction, conductance, exchanged heat and its change), and per particle its temperature (a
#: double) and, when a material has a temperature law, the temperature its parameters were taken at (a float).
HEAT_NODE_BYTES = 72
HEAT_PARTICLE_BYTES = 8
HEAT_LAW_PARTICLE_BYTES = 4


@dataclass(frozen=True)
class GridExtras:
    """What a scene adds to the grid's and the particles' bytes beyond the sauce's own: the surface tension (any
    gamma > 0 with solver.surface_tension on), a wetting solid, a contact angle, the balanced force, constituents'
    gammas that differ, temperature as state and a temperature law."""

    tension: bool = False
    wetting: bool = False
    contact_angle: bool = False
    balanced: bool = False
    gammas_differ: bool = False
    heat: bool = False
    heat_laws: bool = False

    def node_bytes(self, volume_kept: bool) -> int:
        """Bytes per grid node [bytes]; @a volume_kept: the mixing keeps the nodes' volume already."""
        b = 0
        if self.tension:
            b += TENSION_NODE_BYTES + (0 if volume_kept else 8)
            b += WETTING_NODE_BYTES * self.wetting + CONTACT_ANGLE_NODE_BYTES * self.contact_angle
            b += BALANCED_NODE_BYTES * self.balanced + GAMMA_NODE_BYTES * self.gammas_differ
        return b + HEAT_NODE_BYTES * self.heat

    @property
    def particle_bytes(self) -> int:
        return (HEAT_PARTICLE_BYTES + HEAT_LAW_PARTICLE_BYTES * self.heat_laws) if self.heat else 0


def grid_extras(c) -> GridExtras:
    """The GridExtras of a checked simulation (:class:`saucepan.schema.CheckedSimulation`), by the core's own rules:
    surface tension where a material's gamma is above 0 (solver.surface_tension "off" made them 0), a solid wets
    unless it is "air" (any of the six walls or a collider), and heat where the checked scene runs it."""
    gammas = [m.surface_tension for m in c.materials]
    solids = list(c.domain["wall_wetting"]) + [col.args["wetting"] for col in c.colliders]
    angles = list(c.domain["wall_contact_angle"]) + [col.args["contact_angle"] for col in c.colliders]
    heat = bool(c.heat.get("heat"))
    return GridExtras(tension=max(gammas) > 0, wetting=any(w != "air" for w in solids),
                      contact_angle=any(not math.isnan(a) for a in angles),  # NaN: none
                      balanced=c.solver["surface_tension_force"] == "balanced",
                      gammas_differ=len(set(gammas)) > 1, heat=heat,
                      heat_laws=heat and any(m.temperature_law is not None for m in c.materials))


def _cell_bytes(integrator: str, volume_ratio: str) -> tuple[int, int]:
    """The cell pass's bytes per node and per particle: the projection's, F-bar's, or none."""
    if integrator == "projection":
        return PROJECTION_NODE_BYTES, PROJECTION_PARTICLE_BYTES
    return (FBAR_NODE_BYTES, FBAR_PARTICLE_BYTES) if volume_ratio == "cell" else (0, 0)


def node_bytes(constituents: int, mixing: str = "blend", integrator: str = "projection",
               volume_ratio: str = "cell", extras: GridExtras = GridExtras()) -> int:
    """A grid node's bytes (``_core.Simulation.grid_bytes``): a mass and a velocity in doubles, and when two or more
    constituents blend (``mixing`` "blend", not "labels") a volume in a double and a mixing ratio per constituent in
    a float; with the projection (the default integrator) its pressure solve's PROJECTION_NODE_BYTES, with the
    explicit one and its F-bar (``volume_ratio`` "cell") FBAR_NODE_BYTES; and the surface tension's and the heat's
    (@a extras: GridExtras)."""
    blends = constituents > 1 and mixing == "blend"
    own = 40 + 4 * constituents if blends else 32
    return own + _cell_bytes(integrator, volume_ratio)[0] + extras.node_bytes(volume_kept=blends)


def grid_bytes(cells: tuple[int, int, int], constituents: int, particles: int, mixing: str = "blend",
               integrator: str = "projection", volume_ratio: str = "cell", extras: GridExtras = GridExtras()) -> int:
    """The solver grid's bytes at its peak, estimated for @a particles: NODES_PER_SAUCE_CELL nodes per cell of sauce
    (8 particles) plus a cube of 2 x 2 x 2 blocks (what a lone drop takes), but never more than the blocks that
    cover the domain, (nx+3)(ny+3)(nz+3) storage nodes rounded up to whole blocks, and the cell pass's bytes per
    particle (_cell_bytes); the arrays are held with 1/4 more room (a growing sauce reallocates now and then)."""
    blocks = 1
    for n in cells:
        blocks *= (n + 3 + 3) // 4
    nodes = min(64 * blocks, 512 + NODES_PER_SAUCE_CELL * particles / 8)
    slots = _cell_bytes(integrator, volume_ratio)[1] * particles
    return int(1.25 * (nodes * node_bytes(constituents, mixing, integrator, volume_ratio, extras) + slots))


def particle_bytes(constituents: int, mixing: str = "blend", extras: GridExtras = GridExtras()) -> int:
    """Bytes per particle (``_core.Simulation.bytes_per_particle``): 200 + 12 per constituent, 20 more for the
    blended parameters (float) when two or more constituents blend (``mixing`` "blend"; "labels" looks up the pure
    ones), and the heat's (@a extras: GridExtras.particle_bytes)."""
    return 200 + 12 * constituents + (20 if constituents > 1 and mixing == "blend" else 0) + extras.particle_bytes


@dataclass
class MemoryEstimate:
    """What a bake holds at its peak [bytes]: the grid, and the particles twice (their arrays and a checkpoint's
    copy of the state)."""

    cells: int
    grid: int
    particles: int        # the most particles the fills and emitters can make
    particle_bytes: int

    @property
    def total(self) -> int:
        return self.grid + 2 * self.particles * self.particle_bytes


def estimate_memory(c, seconds: float) -> MemoryEstimate:
    """The peak memory of a checked simulation (:class:`saucepan.schema.CheckedSimulation`) run for @a seconds:
    8 particles per cell in each fill's bounding box (clipped to the domain), and each emitter's flow
    (speed x pi r^2 over its active time) at 8 particles per cell volume."""
    d = c.domain
    lo, hi, dx = np.asarray(d["min"], float), np.asarray(d["max"], float), float(d["cell_size"])
    n = tuple(int(round((hi[a] - lo[a]) / dx)) for a in range(3))
    per_m3 = 8.0 / dx ** 3
    count = 0.0
    for f in c.fills:
        kind, args = f.shape
        if kind == "box":
            bmin, bmax = np.asarray(args[0], float), np.asarray(args[1], float)
        elif kind == "sphere":
            bmin, bmax = np.asarray(args[0], float) - args[1], np.asarray(args[0], float) + args[1]
        elif kind == "cylinder":
            a, b = np.asarray(args[0], float), np.asarray(args[1], float)
            bmin, bmax = np.minimum(a, b) - args[2], np.maximum(a, b) + args[2]
        else:  # mesh
            v = np.asarray(args[0], float)
            bmin, bmax = v.min(axis=0), v.max(axis=0)
        ext = np.clip(np.minimum(bmax, hi) - np.maximum(bmin, lo), 0, None)
        count += float(np.prod(ext)) * per_m3
    for e in c.emitters:
        a = e.args
        active = max(0.0, min(float(a["stop"]), seconds) - float(a["start"]))
        count += float(a["speed"]) * np.pi * float(a["radius"]) ** 2 * active * per_m3
    m, extras = len(c.materials), grid_extras(c)
    grid = grid_bytes(n, m, int(count), c.mixing, c.solver["integrator"], c.solver["volume_ratio"], extras)
    return MemoryEstimate(cells=n[0] * n[1] * n[2], grid=grid, particles=int(count),
                          particle_bytes=particle_bytes(m, c.mixing, extras))


def available_memory() -> int | None:
    """The memory this process may still take [bytes]: /proc/meminfo's MemAvailable, or less if a cgroup (v2)
    limits it; None where neither can be read."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
            left = max(0, int(limit) - used)
            avail = left if avail is None else min(avail, left)
    except (OSError, ValueError):
        pass
    return avail


def check_memory(est: MemoryEstimate, force: bool = False) -> None:
    """Refuse a bake that cannot fit in the memory left (before the grid is allocated), unless @a force."""
    avail = available_memory()
    if force or avail is None or est.total <= avail:
        return
    gb = 1e9
    raise InputError(
        f"domain.cell_size: the bake would need about {est.total / gb:.3g} GB at its peak, more than the "
        f"{avail / gb:.3g} GB this machine has available (MemAvailable): the grid over {est.cells:,} cells takes "
        f"{est.grid / gb:.3g} GB and up to {est.particles:,} particles from the fills and emitters "
        f"{2 * est.particles * est.particle_bytes / gb:.3g} GB (docs/scenes.md, Memory). Use a larger cell size, a "
        "smaller domain or fewer particles, or pass --force to bake anyway")


def check_scene_memory(scene, library, last: int | None = None, force: bool = False):
    """The memory refusal of a bake's setup, before anything is seeded: @a scene (a :class:`saucepan.scene.Scene`)
    checked against @a library and its peak memory up to frame @a last (default its last frame) estimated and
    refused unless @a force (check_memory). Both ``saucepan bake`` and ``saucepan scene check`` call it, so check
    refuses what bake refuses, and neither fills the memory seeding a scene that cannot fit. Returns the checked
    simulation."""
    from ..schema import check_simulation

    checked = check_simulation(scene.data, library)
    check_memory(estimate_memory(checked, scene.time_of(scene.frame_end if last is None else last)), force)
    return checked
