"""Driven by tests/addon/test_addon.py inside a real Blender (Debian's blender 3.4, or the PyPI bpy module 4.5):

    blender -b --python addon_scene.py -- build OUT     build the test scene with the add-on, save OUT/scene.blend
    blender -b OUT/scene.blend --python addon_scene.py -- check OUT     import the bake, check, render frame 3
    python addon_scene.py -- all OUT                    (the bpy module) build, bake, check in one process

Results go to OUT/<step>.json for the test to assert on.
"""

import json
import os
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
STEP, OUT = argv[0], argv[1]
ADDON = os.environ.get("SAUCEPAN_ADDON", "saucepan_blender")


def enable():
    import addon_utils

    if not addon_utils.check(ADDON)[1]:
        addon_utils.enable(ADDON, default_set=True)
    assert addon_utils.check(ADDON)[1], "the add-on did not enable"
    return sys.modules[ADDON]


def box(name, size, location):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location)
    o = bpy.context.object
    o.name = name
    o.scale = size
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    return o


def build():
    addon = enable()
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.fps = 50
    dom = box("Domain", (0.04, 0.04, 0.04), (0.0, 0.0, 0.02))
    dom.saucepan.type = "DOMAIN"
    dom.saucepan.cell_size = 0.004
    # until the .blend is saved, "//" would be the current folder: the refused bakes below write under OUT
    dom.saucepan.cache_dir = os.path.join(OUT, "refused") + os.sep
    try:  # a domain alone: the operator reports what is missing (headless, as an exception)
        bpy.ops.saucepan.bake()
        no_sauce = ""
    except RuntimeError as e:
        no_sauce = str(e)
    bad = box("Bad sauce", (0.01, 0.01, 0.01), (0.0, 0.0, 0.018))  # an unknown preset: the core's InputError
    bad.saucepan.type = "SAUCE"
    bad.saucepan.constituents.add().label = "NoSuchSauce"
    try:
        bpy.ops.saucepan.bake()
        bad_preset = ""
    except RuntimeError as e:
        bad_preset = str(e)
    bpy.data.objects.remove(bad)
    dom.saucepan.cache_dir = "//cache/"
    sauce = box("Sauce", (0.02, 0.02, 0.02), (0.0, 0.0, 0.018))
    sauce.saucepan.type = "SAUCE"
    bpy.context.view_layer.objects.active = sauce
    for label in ("Ho", "My"):
        c = sauce.saucepan.constituents.add()
        c.label = label
        c.weight = 0.5
    col = box("Plate", (0.03, 0.03, 0.004), (0.0, 0.0, 0.004))
    col.saucepan.type = "COLLIDER"
    col.saucepan.boundary = "sticky"
    col.keyframe_insert("location", frame=1)  # an animated collider: sampled per frame into the scene file
    col.location.x = 0.002
    col.keyframe_insert("location", frame=3)
    bpy.ops.mesh.primitive_circle_add(vertices=16, radius=0.003, fill_type="NGON", location=(0.0, 0.0, 0.036))
    noz = bpy.context.object
    noz.name = "Nozzle"
    noz.saucepan.type = "EMITTER"
    noz.saucepan.speed = 0.2
    noz.saucepan.emit_start, noz.saucepan.emit_end = 1, 3
    c = noz.saucepan.constituents.add()
    c.label = "Ho"
    c.weight = 1.0
    bpy.ops.object.camera_add(location=(0.0, -0.09, 0.05), rotation=(1.15, 0.0, 0.0))
    scene.camera = bpy.context.object
    scene.camera.data.clip_start = 0.001  # the scene is centimetres across: the default 0.1 m would clip it
    bpy.ops.object.light_add(type="SUN", location=(0, 0, 1), rotation=(1.0, 0.0, 0.3))
    bpy.context.object.data.energy = 4.0
    r = addon.mixture.readout(sauce, dom.saucepan.blending)
    img = addon.mixture.update_plot(sauce, dom.saucepan.blending)
    px = list(img.pixels)
    white = sum(1 for i in range(0, len(px), 4) if px[i] > 0.99 and px[i + 1] > 0.99 and px[i + 2] > 0.99)
    sauce.saucepan.constituents[0].weight = 0.9  # the plot follows the sliders
    moved = list(bpy.data.images[f"Saucepan flow {sauce.name}"].pixels) != px
    sauce.saucepan.constituents[0].weight = 0.5
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(OUT, "scene.blend"))
    return {"readout": {k: r[k] for k in ("h", "eta", "sigma_y", "density", "model")}, "plot_white_px": white,
            "plot_follows_sliders": moved, "blender": bpy.app.version_string, "no_sauce_error": no_sauce,
            "bad_preset_error": bad_preset}


def bake():
    enable()
    t0 = time.time()
    assert bpy.ops.saucepan.bake() == {"FINISHED"}
    return {"seconds": time.time() - t0}


class Layout:
    """Stands in for bpy.types.UILayout, which only a window can make: it records the panel's calls and checks that
    every property and operator the panel names exists (a misspelt name would fail in the UI, unseen headless)."""

    def __init__(self, log, parent=None):
        self.log, self.enabled, self.active, self.parent = log, True, True, parent

    def _on(self):  # as in Blender, a disabled layout disables everything inside it
        return self.enabled and (self.parent is None or self.parent._on())

    def _sub(self, *a, **k):
        return Layout(self.log, self)

    row = column = box = split = _sub

    def prop(self, data, name, **k):
        assert name in data.bl_rna.properties, f"panel draws missing property {name!r} of {data!r}"
        self.log.append(("prop", name, self._on()))

    def label(self, text="", **k):
        self.log.append(("label", text))

    def operator(self, idname, **k):
        mod, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, mod), name), f"panel names missing operator {idname}"
        self.log.append(("operator", idname))
        return type("Props", (), {})()

    def template_list(self, uilist, list_id, data, prop, active_data, active_prop, **k):
        assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
        assert hasattr(bpy.types, uilist)
        for i, item in enumerate(getattr(data, prop)):
            getattr(bpy.types, uilist).draw_item(None, bpy.context, Layout(self.log, self), data, item, 0, active_data,
                                                 active_prop, i)
        self.log.append(("list", prop))

    def template_icon(self, icon_value=0, **k):
        self.log.append(("icon", icon_value))


def draw_panel(obj):
    """The Physics > Saucepan panel's calls for ``obj`` (made active)."""
    bpy.context.view_layer.objects.active = obj
    log = []
    panel = bpy.types.SAUCEPAN_PT_physics
    fake = type("Panel", (), {"layout": Layout(log)})()
    ctx = type("Ctx", (), {"object": obj, "scene": bpy.context.scene, "window_manager": bpy.context.window_manager})()
    panel.draw(fake, ctx)
    return log


def check():
    addon = enable()
    scene = bpy.context.scene
    dom = bpy.data.objects["Domain"]
    cache = addon.export.cache_dir(dom)
    files = sorted(f for f in os.listdir(cache) if f.endswith(".vdb"))
    surf = addon.importer.import_cache(bpy.context, dom, cache)
    scene.frame_set(3)
    dg = bpy.context.evaluated_depsgraph_get()
    ev = surf.evaluated_get(dg)
    mesh = ev.to_mesh()
    nverts = len(mesh.vertices)
    color = None
    attr = mesh.attributes.get("sauce_color")
    if attr is not None and nverts:
        vals = [0.0] * (4 * len(attr.data))
        attr.data.foreach_get("color", vals)
        n = len(attr.data)
        color = [sum(vals[i::4]) / n for i in range(3)]
    ev.to_mesh_clear()
    colour_points = len(bpy.data.objects["Domain sauce particles"].data.vertices)
    vol = bpy.data.objects["Domain sauce volume"]
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 8
    scene.cycles.device = "CPU"
    if hasattr(scene.cycles, "use_denoising"):
        scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 160, 120
    scene.render.resolution_percentage = 100
    scene.render.filepath = os.path.join(OUT, "frame3.png")
    scene.render.image_settings.file_format = "PNG"
    bpy.ops.render.render(write_still=True)

    # cancelling mid-bake (the job the Bake operator runs) keeps the finished frames valid
    from saucepan import _core

    dom.saucepan.cache_dir = "//cache_cancel/"
    scene.frame_end = 200
    scene_path = addon.export.write_scene(bpy.context, dom)
    python, python_path = addon.paths.bake_interpreter()
    job = addon.job.BakeJob(python, scene_path, addon.export.cache_dir(dom), python_path=python_path).start()
    t0 = time.time()
    while job.done < 3 and job.running and time.time() - t0 < 120:
        time.sleep(0.05)
    job.cancel()
    rc = job.wait(120)
    with open(os.path.join(addon.export.cache_dir(dom), "bake.json")) as f:
        m = json.load(f)
    valid = all("surface" in _core.vdb_grid_names(os.path.join(addon.export.cache_dir(dom), f"surface_{k:04d}.vdb"))
                for k in m["completed"])
    panels = {name: draw_panel(bpy.data.objects[name]) for name in ("Domain", "Sauce", "Nozzle", "Plate")}
    out = {"panels": panels, "files": files, "verts_frame3": nverts, "color_frame3": color,
           "colour_points_frame3": colour_points, "volume_is_sequence": vol.data.is_sequence,
            "volume_frame_duration": vol.data.frame_duration, "modifier": surf.modifiers[0].type,
            "threshold": surf.modifiers[0].threshold,
            "smooth_shade": surf.modifiers[0].use_smooth_shade, "render": scene.render.filepath,
            "cancel_rc": rc, "cancel_error": job.error, "cancel_status": m["status"], "cancel_completed": m["completed"],
            "cancel_frames_valid": valid, "cancel_events": [e["event"] for e in job.events],
            "cancel_done": job.done, "cancel_total": job.total}
    # Bake again over the finished bake (it re-imports, so after the checks above): the bake refuses, and the
    # report names the panel's buttons
    dom.saucepan.cache_dir = "//cache/"
    scene.frame_end = 3
    try:
        bpy.ops.saucepan.bake()
        out["rebake_error"] = ""
    except RuntimeError as e:
        out["rebake_error"] = str(e)
    return out


results = {}
if STEP in ("build", "all"):
    results["build"] = build()
if STEP == "all":
    results["bake"] = bake()
if STEP in ("check", "all"):
    results["check"] = check()
for k, v in results.items():
    with open(os.path.join(OUT, f"{k}.json"), "w") as f:
        json.dump(v, f, indent=1)
