"""A rendered look at a bake: ``saucepan render DIR`` renders frames of the bake's surface in Blender with Cycles on
the CPU, headless, and draws a contact sheet of them.

This package never imports ``bpy``: it frames the shot here (numpy, metres), writes a job file and runs Blender as a
program on the add-on's script ``render_bake.py`` (in ``addon/``), which loads the bake through the add-on's own
import (``importer.import_cache``: the Volume sequence, the Volume to Mesh surface, the mixture material). By
concern:

- :mod:`.frames`: which frames (those with a surface file, the default spread over them);
- :mod:`.solids`: the scene's colliders as plates and posed meshes;
- :mod:`.camera`: the shot (the camera, the sun, the world, the ground) framed on the sauce and the colliders;
- :mod:`.blender_run`: running Blender on the job (in a process group of its own, ended however the render
  ends), its log, the key of the record render.json;
- :mod:`.record`: render.json (format saucepan.render/1), the files a render owns in its folder;
- :mod:`.sheet`: the contact sheet of the rendered frames;
- :mod:`.stage`: the hidden folder Blender renders into first, held while it runs, and those of killed renders;
- :mod:`.job`: :func:`render_bake`, which does all of it.

docs/render.md has the numbers.
"""

from .blender_run import SCRIPT, RenderProgress, blender_command, blender_env, parse_line, render_key, run_blender
from .camera import (AZIMUTH_DEG, COLLIDER_GREY, ELEVATION_DEG, ENCLOSED_ELEVATION_DEG, FILL, GROUND_GREY, LENS_MM,
                     PLATE_GREY, SENSOR_MM, SUN_STRENGTH, WORLD_GREY, WORLD_STRENGTH, frame_camera, plan,
                     sauce_bounds, view_direction)
from .frames import DEFAULT_COUNT, default_frames, ranges, surface_frames, with_sauce
from .job import (DEFAULT_RESOLUTION, DEFAULT_SAMPLES, MAX_SAMPLES, MAX_SIDE, MIN_SIDE, RenderResult,
                  RenderStopped, check_images, check_resolution, check_samples, outputs, render_bake)
from .record import RENDER_FORMAT, RENDER_RECORD, RenderRecord, check_ownership, read_render_record
from .sheet import render_sheet
from .solids import baked_scene, clip_plane_to_box, encloses, scene_planes, scene_solids, solid_bounds, solid_mesh
from ..geometry import pose_at

__all__ = ["RENDER_RECORD", "RENDER_FORMAT", "RenderRecord", "check_ownership", "read_render_record", "SCRIPT",
           "RenderProgress", "parse_line", "blender_command", "blender_env", "render_key", "run_blender",
           "AZIMUTH_DEG",
           "COLLIDER_GREY", "ELEVATION_DEG", "ENCLOSED_ELEVATION_DEG", "FILL", "GROUND_GREY", "LENS_MM",
           "PLATE_GREY", "SENSOR_MM", "SUN_STRENGTH", "WORLD_GREY", "WORLD_STRENGTH", "frame_camera", "plan",
           "sauce_bounds", "view_direction", "DEFAULT_COUNT", "default_frames", "ranges", "surface_frames",
           "with_sauce", "DEFAULT_RESOLUTION", "DEFAULT_SAMPLES", "MAX_SAMPLES", "MAX_SIDE", "MIN_SIDE",
           "RenderResult", "RenderStopped", "check_images", "check_resolution", "check_samples", "outputs",
           "render_bake", "render_sheet",
           "baked_scene", "clip_plane_to_box", "encloses", "scene_planes", "scene_solids", "solid_bounds",
           "solid_mesh", "pose_at"]
