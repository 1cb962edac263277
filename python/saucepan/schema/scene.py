"""The sections a scene file (:mod:`saucepan.scene`) adds to the simulation description: the top level, the
frames, the surfacing and the output; and :func:`scene_ranges`, every numeric field's range as docs/scenes.md
lists it."""

from __future__ import annotations

from .fields import Field, _num, _range_text
from .limits import MAX_FRAME_NUMBER, MAX_FRAMES, MIN_VOXEL_SIZE, SMOOTHING_RADIUS_MAX, SURFACE_HALF_WIDTH_MAX
from .simulation import (COLLIDER, COLLIDER_SHAPES, DOMAIN, EMITTER, FILL, MATERIAL, SHAPES, SIMULATION, SOLVER,
                         WALL)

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
