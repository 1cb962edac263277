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

The modules, by concern: :mod:`.limits` (every limit, once), :mod:`.fields` (:class:`Field` and the checks of one
value and one section, :func:`validate`, and the file helpers of the command line), :mod:`.simulation` (the
simulation description's sections and :func:`check_simulation`), :mod:`.timestep` (:func:`time_step_message`),
:mod:`.scene` (the sections a scene file adds), :mod:`.preset` (:data:`PRESET_SCHEMA`), :mod:`.heat` (temperature)
and :mod:`.wetting` (a solid's wetting and contact angle). Every name is importable from here.
"""

from .fields import (REQUIRED, Field, check_choice, check_field, check_fields, check_int, check_known, check_nonzero,
                     check_number, check_object, check_output_file, check_section, check_value, check_vec3, describe,
                     field_path, json_depth, loads_json, read_json_file, validate)
from .limits import (BOUNDARIES, COLLIDER_BOUNDARIES, MAX_COLLIDERS, MAX_CONSTITUENTS, MAX_COORDINATE, MAX_EMITTERS,
                     MAX_ETA, MAX_FILLS, MAX_FRAME_NUMBER, MAX_FRAMES, MAX_GRAVITY, MAX_GRID_CELLS, MAX_H,
                     MAX_JSON_DEPTH, MAX_LABEL_LENGTH, MAX_MODULUS, MAX_SIGMA_Y, MAX_SPEED,
                     MAX_SUBSTEPS_PER_FRAME, MAX_THREADS, MESH_VOXELS_PER_CELL_MAX, MIN_CELL_SIZE, MIN_LENGTH,
                     MIN_VOXEL_SIZE, SMOOTHING_RADIUS_MAX, SMOOTHING_RADIUS_MAX_SPACINGS, SMOOTHING_RADIUS_MAX_VOXELS,
                     SURFACE_HALF_WIDTH_MAX, SURFACE_VOXELS_PER_CELL_MAX, WALLS)
from .preset import (LABEL_ALLOWED, PRESET_FORMAT, PRESET_GROUPS, PRESET_LOOKS, PRESET_SCHEMA, TEMPERATURE_LAW_SCHEMA,
                     is_alias_list, is_color, is_label)
from .scene import OUTPUT, SCENE, SCENE_FORMAT, SURFACING, TIME, scene_ranges
from .simulation import (COLLIDER, COLLIDER_SHAPES, DEFAULT_ELASTIC_STRAIN, DOMAIN, EMITTER, FILL, FILL_SHAPES,
                         MATERIAL, MOTION, SHAPES, SIMULATION, SOLVER, WALL, CheckedSimulation, Constituents, Item,
                         check_blending, check_domain, check_emitter, check_material, check_mesh, check_motion,
                         check_counts, check_shape, check_simulation)
from .timestep import time_step_message

__all__ = [
    # limits
    "MAX_CONSTITUENTS", "SURFACE_VOXELS_PER_CELL_MAX", "MAX_GRID_CELLS", "MAX_FRAMES", "MAX_SUBSTEPS_PER_FRAME",
    "MAX_COORDINATE", "MAX_SPEED", "MAX_GRAVITY", "MAX_THREADS", "MAX_FRAME_NUMBER", "MIN_CELL_SIZE", "MIN_VOXEL_SIZE",
    "MESH_VOXELS_PER_CELL_MAX", "SMOOTHING_RADIUS_MAX_VOXELS", "MIN_LENGTH", "MAX_H", "MAX_ETA", "MAX_SIGMA_Y",
    "MAX_MODULUS", "MAX_JSON_DEPTH", "MAX_EMITTERS", "MAX_FILLS", "MAX_COLLIDERS", "MAX_LABEL_LENGTH",
    "SURFACE_HALF_WIDTH_MAX", "SMOOTHING_RADIUS_MAX", "SMOOTHING_RADIUS_MAX_SPACINGS", "BOUNDARIES",
    "COLLIDER_BOUNDARIES", "WALLS",
    # fields
    "REQUIRED", "Field", "describe", "field_path", "check_number", "check_int", "check_vec3", "check_nonzero",
    "check_choice", "json_depth", "loads_json", "read_json_file", "check_output_file", "check_known", "check_object",
    "check_value", "check_field", "check_fields", "check_section", "validate",
    # simulation
    "SIMULATION", "DOMAIN", "WALL", "MATERIAL", "DEFAULT_ELASTIC_STRAIN", "SOLVER", "SHAPES", "FILL_SHAPES",
    "COLLIDER_SHAPES", "FILL", "EMITTER", "COLLIDER", "MOTION", "Item", "CheckedSimulation", "check_domain",
    "check_material", "Constituents", "check_blending", "check_shape", "check_mesh", "check_emitter", "check_motion",
    "check_counts", "check_simulation", "time_step_message",
    # scene
    "SCENE_FORMAT", "SCENE", "TIME", "SURFACING", "OUTPUT", "scene_ranges",
    # preset
    "PRESET_FORMAT", "LABEL_ALLOWED", "is_label", "is_alias_list", "is_color", "PRESET_GROUPS", "PRESET_LOOKS", "PRESET_SCHEMA",
    "TEMPERATURE_LAW_SCHEMA",
]
