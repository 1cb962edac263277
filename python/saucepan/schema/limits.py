"""The limits of Saucepan's data files, each defined here once: the largest and smallest values a scene or a preset
may give, and the names a wall or boundary may take. Units are SI: metres, seconds, kilograms, pascals."""

from __future__ import annotations

from .. import _core

#: The most constituents one scene may hold: the core's limit (cpp/saucepan/limits.h), whose fixed-size arrays hold
#: each particle's mixing ratios.
MAX_CONSTITUENTS: int = _core.MAX_CONSTITUENTS
#: The finest surface voxel is cell_size / this: a guard against a voxel_size typo exhausting memory (at
#: cell_size / 64 a 1,440-particle drop filled the machine's memory).
SURFACE_VOXELS_PER_CELL_MAX = 16
#: The most grid cells a domain may have (512^3, about 1.3e8). It does not bound the grid's memory: the grid is
#: sparse (docs/solver.md, "The grid's storage": it holds only the blocks of 4^3 nodes the particles reach), a bake
#: estimates its peak memory from the sauce and refuses what does not fit (saucepan/bake/memory.py), and the core
#: refuses more than 2^26 blocks (about 4.2e9 cells). It guards against a typo in cell_size (a millimetre for a
#: metre), whose fills would need as many times more particles, before anything is seeded: ``saucepan scene check``
#: and :func:`saucepan.sim.build` make no memory estimate.
MAX_GRID_CELLS = 512 ** 3
#: The most frames one bake may span from the scene's first frame (33 minutes at 50 fps). A bake keeps a record
#: per frame, and a typo in a frame range (1:99999999999) otherwise fills the machine's memory.
MAX_FRAMES = 100_000
#: A frame that needs more substeps than this is refused: the time step has collapsed (a 1/50 s frame of the
#: example scenes takes about 500).
MAX_SUBSTEPS_PER_FRAME = 100_000

#: The deepest nesting of lists and objects in any JSON file saucepan reads (scenes, presets, bake.json, wedge.json,
#: render.json, checkpoint headers). Ours nest at most 6 deep (a collider's motion keyframes); Python's parser and
#: every reader after it recurse once per level, and a file 1,000 deep made them raise RecursionError (exit 70).
MAX_JSON_DEPTH = 64
#: The most emitters, fills and colliders one scene may hold. Every emitter is polled and every collider's distance
#: is taken at every particle in every substep, so their count multiplies the cost of a bake: 10,000 emitters did
#: not finish frame 2 in a minute, and a million took `scene check` 55 s to accept. The example scenes hold 1 emitter,
#: 1-3 fills and 1-4 colliders; a scene built by hand or by the add-on from a Blender file rarely holds more than a
#: few dozen. 256 emitters or colliders and 1,024 fills (a fill is only seeded once, at setup) are ten times beyond
#: any such scene and keep both `scene check` and a bake's setup within seconds; the counts are checked before
#: anything per item is read.
MAX_EMITTERS = 256
MAX_FILLS = 1024
MAX_COLLIDERS = 256
#: The longest material label [characters]: a label names grids (mix_<label>) and mesh properties in every frame
#: file, and OpenVDB and PLY readers need no more.
MAX_LABEL_LENGTH = 64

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
#: A direction, normal or quaternion shorter than this is taken as zero (the core normalises it).
MIN_LENGTH = 1e-9

#: A material's largest Herschel-Bulkley power h [-], consistency eta [Pa s^h], yield stress [Pa] and moduli [Pa]
#: (the paper's sauces: h 0.4-1, eta up to 31 Pa s^h, sigma_y up to 71 Pa, kappa 1e6 and mu 1e5 Pa).
MAX_H = 10.0
MAX_ETA = 1e6
MAX_SIGMA_Y = 1e6
MAX_MODULUS = 1e12
#: A material's largest surface tension coefficient gamma [N/m]: that of a water-air surface is of the order of
#: 0.07 N/m, and 1 N/m is beyond the liquids a sauce simulator meets (liquid metals reach about that); the capillary
#: time-step bound falls as 1 / sqrt(gamma) (docs/solver.md, "Surface tension").
MAX_SURFACE_TENSION = 1.0

#: The widest narrow band a surface file may have [voxels] (OpenVDB's default is 3).
SURFACE_HALF_WIDTH_MAX = 32.0
#: The widest surface smoothing [m], and [particle spacings]: the smoothing's cost grows with its cube.
SMOOTHING_RADIUS_MAX = 0.01
SMOOTHING_RADIUS_MAX_SPACINGS = 8.0

BOUNDARIES = ("sticky", "slip", "separate", "periodic")
COLLIDER_BOUNDARIES = ("sticky", "slip", "separate")  # periodic is for domain walls only
WALLS = ("x-", "x+", "y-", "y+", "z-", "z+")
