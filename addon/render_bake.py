"""Render a bake's frames with Cycles on the CPU, headless: run by ``saucepan render`` (python/saucepan/render/) as

    blender -b --factory-startup --python-exit-code 1 --python render_bake.py -- JOB.json

or, with Blender as the PyPI bpy module, ``python render_bake.py -- JOB.json``. It is a script, not a module the add-on
imports: it enables the add-on (copied by saucepan render into a temporary BLENDER_USER_SCRIPTS), loads the bake with
the add-on's own ``importer.import_cache`` (the Volume sequence, its Volume to Mesh surface and the mixture material)
and adds what saucepan render framed: the camera, a sun, a soft grey world, a neutral ground and the scene's plane
colliders as plates. The job file (JSON, metres) holds:

    addon        the add-on's module name          bake       the bake folder
    frames       frame numbers                     outputs    one PNG path per frame
    resolution   [width, height] [px]              samples    Cycles samples per pixel
    threads      CPU threads (0: all)              transparent   film_transparent: alpha is the sauce's mask
    camera       location, target [m], lens [mm], sensor [mm], clip [m, m]
    sun          direction [-] (from the scene towards the sun), strength [W/m^2], angle [rad]
    world        grey [-], strength [-]            ground     z, size, center [m] of the floor, its grey [-]
    plates       polygons [[[x, y, z], ...], ...] [m] (the scene's plane colliders, clipped to the domain), grey
    colliders    solids: [{name, vertices [m] and triangles in the collider's own frame, poses: per frame
                 [[x, y, z] [m], [w, x, y, z]], smooth}], grey (the scene's boxes, spheres, cylinders, meshes)

It prints ``SAUCEPAN_INFO {json}`` once (Blender's version, the denoiser), ``SAUCEPAN_FRAME {json}`` per rendered
frame, and on a failure ``SAUCEPAN_ERROR message`` and exits with status 1.
"""

import json
import os
import sys
import time

import bpy


class RenderError(Exception):
    """What stops the render that is not a bug here: the message is shown as saucepan render's error."""


def _job():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) != 1:
        raise RenderError("usage: render_bake.py -- JOB.json")
    with open(argv[0], encoding="utf-8") as f:
        return json.load(f)


def _enable(module):
    import addon_utils

    if not addon_utils.check(module)[1]:
        addon_utils.enable(module, default_set=True)
    if not addon_utils.check(module)[1] or module not in sys.modules:
        raise RenderError(f"the add-on {module} did not enable (is it in BLENDER_USER_SCRIPTS/addons?)")
    return sys.modules[module]


def _clear():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras, bpy.data.volumes):
        for d in list(coll):
            if d.users == 0:
                coll.remove(d)


def _diffuse(name, grey, roughness):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = next(nd for nd in mat.node_tree.nodes if nd.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (grey, grey, grey, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return mat


def _mesh_object(scene, name, verts, faces, mat, holdout):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    mesh.update()
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    obj.is_holdout = holdout  # transparent renders: the backdrop hides what is behind it but leaves alpha 0
    scene.collection.objects.link(obj)
    return obj


def _backdrop(scene, job):
    holdout = bool(job["transparent"])
    g = job.get("ground")
    if g:
        z, s = g["z"], g["size"]
        cx, cy = g.get("center", [0.0, 0.0])
        _mesh_object(scene, "Saucepan ground", [(cx - s, cy - s, z), (cx + s, cy - s, z), (cx + s, cy + s, z),
                                                (cx - s, cy + s, z)], [(0, 1, 2, 3)],
                     _diffuse("Saucepan ground", g["grey"], 0.8), holdout)
    plates = job.get("plates") or {"polygons": []}
    plate = _diffuse("Saucepan plate", plates["grey"], 0.5) if plates["polygons"] else None
    for i, poly in enumerate(plates["polygons"]):
        _mesh_object(scene, f"Saucepan plate {i + 1}", poly, [tuple(range(len(poly)))], plate, holdout)
    cols = job.get("colliders") or {"solids": []}
    solid = _diffuse("Saucepan collider", cols["grey"], 0.4) if cols["solids"] else None
    objs = []
    for c in cols["solids"]:
        obj = _mesh_object(scene, c["name"], c["vertices"], c["triangles"], solid, holdout)
        for poly in obj.data.polygons:
            poly.use_smooth = bool(c.get("smooth"))
        obj.rotation_mode = "QUATERNION"
        objs.append((obj, c["poses"]))
    return objs


def _pose(solids, i):
    """Put each solid collider where the solver had it at the job's @a i th frame."""
    for obj, poses in solids:
        (x, y, z), q = poses[i]
        obj.location = (x, y, z)
        obj.rotation_quaternion = q


def _camera(scene, cam):
    from mathutils import Vector

    data = bpy.data.cameras.new("Saucepan camera")
    data.lens = cam["lens"]
    data.sensor_width = cam["sensor"]
    data.sensor_fit = "HORIZONTAL"
    data.clip_start, data.clip_end = cam["clip"]
    obj = bpy.data.objects.new("Saucepan camera", data)
    loc, target = Vector(cam["location"]), Vector(cam["target"])
    obj.location = loc
    obj.rotation_mode = "QUATERNION"
    obj.rotation_quaternion = (target - loc).to_track_quat("-Z", "Y")
    scene.collection.objects.link(obj)
    scene.camera = obj


def _lights(scene, job):
    from mathutils import Vector

    sun = job["sun"]
    data = bpy.data.lights.new("Saucepan sun", "SUN")
    data.energy = sun["strength"]
    data.angle = sun["angle"]  # a soft-edged shadow
    obj = bpy.data.objects.new("Saucepan sun", data)
    obj.rotation_mode = "QUATERNION"
    obj.rotation_quaternion = Vector(sun["direction"]).to_track_quat("Z", "Y")  # a sun shines along its -Z
    scene.collection.objects.link(obj)
    world = bpy.data.worlds.new("Saucepan world")
    world.use_nodes = True
    bg = next(nd for nd in world.node_tree.nodes if nd.type == "BACKGROUND")
    w = job["world"]
    bg.inputs["Color"].default_value = (w["grey"], w["grey"], w["grey"], 1.0)
    bg.inputs["Strength"].default_value = w["strength"]
    scene.world = world


def _cycles(scene, job):
    import _cycles

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = job["samples"]
    if hasattr(scene.cycles, "use_adaptive_sampling"):
        scene.cycles.use_adaptive_sampling = False  # the same samples everywhere: the noise does not vary by region
    denoise = bool(getattr(_cycles, "with_openimagedenoise", False))
    scene.cycles.use_denoising = denoise
    if denoise:
        scene.cycles.denoiser = "OPENIMAGEDENOISE"
    scene.render.threads_mode = "FIXED" if job.get("threads") else "AUTO"
    if job.get("threads"):
        scene.render.threads = job["threads"]
    scene.render.resolution_x, scene.render.resolution_y = job["resolution"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = bool(job["transparent"])
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA" if job["transparent"] else "RGB"
    scene.render.image_settings.color_depth = "8"
    scene.view_settings.view_transform = job.get("view_transform", "Standard")
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    return "OpenImageDenoise" if denoise else "none"


def main():
    job = _job()
    if bpy.app.version < (3, 4, 0):
        raise RenderError(f"Blender {bpy.app.version_string} is too old: saucepan render needs Blender 3.4 or newer")
    addon = _enable(job["addon"])
    _clear()
    scene = bpy.context.scene
    frames = job["frames"]
    scene.frame_start, scene.frame_end = min(frames), max(frames)
    scene.unit_settings.scale_length = 1.0  # one Blender unit is a metre, as in the files
    domain = bpy.data.objects.new("Saucepan bake", None)  # stands in for the add-on's Domain object
    scene.collection.objects.link(domain)
    expected = (addon.importer.CacheError,) + addon.errors.user_errors()  # a damaged file, say: not a bug here
    try:
        surf = addon.importer.import_cache(bpy.context, domain, job["bake"])
    except expected as e:
        raise RenderError(str(e)) from None
    for mod in surf.modifiers:  # the facets of the voxel-sized triangles would show as a fine grain in flat shading
        if mod.type == "VOLUME_TO_MESH" and hasattr(mod, "use_smooth_shade"):
            mod.use_smooth_shade = True
    solids = _backdrop(scene, job)
    _camera(scene, job["camera"])
    _lights(scene, job)
    denoiser = _cycles(scene, job)
    print("SAUCEPAN_INFO " + json.dumps({"blender": bpy.app.version_string, "denoiser": denoiser}), flush=True)
    for i, (f, path) in enumerate(zip(frames, job["outputs"])):
        t0 = time.perf_counter()
        scene.frame_set(f)  # the Volume sequence follows; the add-on's frame handler loads the frame's colours
        _pose(solids, i)
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        if not os.path.isfile(path):
            raise RenderError(f"frame {f}: Blender wrote no image to {path}")
        print("SAUCEPAN_FRAME " + json.dumps({"frame": f, "path": path, "seconds": time.perf_counter() - t0}),
              flush=True)


try:
    main()
except (RenderError, OSError) as e:  # one line for saucepan render to show; anything else is a bug: its traceback
    print(f"SAUCEPAN_ERROR {e}", flush=True)
    sys.exit(1)
