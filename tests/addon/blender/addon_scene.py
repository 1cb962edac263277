"""Driven by tests/addon/test_addon.py inside a real Blender (Debian's blender 3.4, or the PyPI bpy module 4.5):

    blender -b --python addon_scene.py -- build OUT     build the test scene with the add-on, save OUT/scene.blend
    blender -b OUT/scene.blend --python addon_scene.py -- check OUT     import the bake, check, render frame 3
    blender -b --python addon_scene.py -- readout OUT   the mixture read-out of a sauce with a surface tension
    python addon_scene.py -- all OUT                    (the bpy module) build, bake, check in one process

Results go to OUT/<step>.json for the test to assert on.
"""

import json
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from addon_kit import box, domain_scene, empty_scene, enable  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
STEP, OUT = argv[0], argv[1]
ADDON = os.environ.get("SAUCEPAN_ADDON", "saucepan_blender")


def build():
    addon = enable(ADDON)
    scene, dom = domain_scene(3, 0.04, 0.004)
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
    col.saucepan.use_contact_angle = True
    col.saucepan.contact_angle = 70.0  # [degree] (the Domain's surface tension is off: it changes no frame)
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
    return {"readout": {k: r[k] for k in ("h", "eta", "sigma_y", "density", "surface_tension", "model")},
            "plot_white_px": white,
            "plot_follows_sliders": moved, "blender": bpy.app.version_string, "no_sauce_error": no_sauce,
            "bad_preset_error": bad_preset}


def bake():
    addon = enable(ADDON)
    shows = []
    show = addon.preview.show

    def watched(context, domain, out, frame):  # the real preview, and what it left in the scene
        n = show(context, domain, out, frame)
        obj = bpy.data.objects.get(addon.preview.name(domain))
        shows.append({"frame": frame, "particles": n, "vertices": len(obj.data.vertices) if obj else None,
                      "prop": obj.get("saucepan_particles") if obj else None,
                      "objects": sorted(o.name for o in bpy.data.objects)})
        return n

    addon.preview.show = watched
    t0 = time.time()
    try:
        assert bpy.ops.saucepan.bake() == {"FINISHED"}
    finally:
        addon.preview.show = show
    return {"seconds": time.time() - t0, "previews": shows, "objects_after": sorted(o.name for o in bpy.data.objects)}


# The recording-layout test's width rule (addon/ui.py states it; measured in Debian's Blender 3.4 under Xvfb): the
# default layout's Properties editor (1920 x 1080, UI scale 1) has a 303 px region and a panel layout of 272 px; a
# label of n characters takes 7 n + 8 px (7 px: a digit of the 11 px UI font, more than the mean letter), 20 px more
# with an icon; a box takes 8 px off its width; a row or split leaves 8 px between its columns; a UI list's items
# lose 48 px to its side buttons, scroll bar and frame. So a full-width line holds 37 characters.
REGION_PX, PANEL_PX, CHAR_PX, PAD_PX, ICON_PX, BOX_PX, GAP_PX, LIST_PX = 303, 272, 7, 8, 20, 8, 8, 48


class Props:
    """The operator properties a layout's button sets, recorded."""

    def __init__(self, d):
        object.__setattr__(self, "d", d)

    def __setattr__(self, k, v):
        self.d[k] = v


class Layout:
    """Stands in for bpy.types.UILayout, which only a window can make: it records the panel's calls as a tree
    (rows, columns, boxes, splits and their items) and checks that every property and operator the panel names
    exists (a misspelt name would fail in the UI, unseen headless). lines() gives each item's text and the
    characters its cell holds under the width rule above."""

    def __init__(self, log, parent=None, kind="column", factor=0.0):
        self.log, self.enabled, self.active, self.parent = log, True, True, parent
        self.kind, self.factor, self.children = kind, factor, []
        self.operator_context = "INVOKE_DEFAULT"
        self.alignment, self.scale_x, self.scale_y, self.use_property_split = "EXPAND", 1.0, 1.0, False

    def _on(self):  # as in Blender, a disabled layout disables everything inside it
        return self.enabled and (self.parent is None or self.parent._on())

    def _sub(self, kind, factor=0.0):
        child = Layout(self.log, self, kind, factor)
        self.children.append(child)
        return child

    def row(self, **k):
        return self._sub("row")

    def column(self, **k):
        return self._sub("column")

    def box(self):
        return self._sub("box")

    def split(self, factor=0.0, **k):
        return self._sub("split", factor)

    def _item(self, kind, text, icon, extra=0):
        self.children.append({"kind": kind, "text": text, "icon": icon, "extra": extra})

    def prop(self, data, name, text=None, icon="NONE", icon_value=None, **k):
        assert name in data.bl_rna.properties, f"panel draws missing property {name!r} of {data!r}"
        self.log.append(("prop", name, self._on()))
        rna = data.bl_rna.properties[name]
        shown = rna.name if text is None else text
        if rna.type == "ENUM" and not getattr(rna, "is_enum_flag", False):
            value = next((i.name for i in rna.enum_items if i.identifier == getattr(data, name)), "")
            extra = len(value) + 3  # the value and the menu's arrow
        elif rna.type == "BOOLEAN":
            extra = 3  # the check box
        else:
            extra = 8 if shown else 0  # room for the value beside the name ("0.500", "0.004 m")
        self._item("prop", shown, icon != "NONE" or icon_value is not None, extra)

    def label(self, text="", icon="NONE", icon_value=None, **k):
        # an icon_value counts as an icon even when it is 0: headless Blender has no icons to give, a window does
        self.log.append(("label", text, icon_value))
        self._item("label", text, icon != "NONE" or icon_value is not None)

    def operator(self, idname, text=None, icon="NONE", icon_value=None, **k):
        mod, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, mod), name), f"panel names missing operator {idname}"
        props = {}
        self.log.append(("operator", idname, text, icon_value, props))
        shown = getattr(getattr(bpy.ops, mod), name).get_rna_type().name if text is None else text
        self._item("operator", shown, icon != "NONE" or icon_value is not None)
        return Props(props)

    def menu(self, menu, text=None, icon="NONE", icon_value=None, **k):
        assert hasattr(bpy.types, menu), f"panel names missing menu {menu}"
        self.log.append(("menu", menu))
        self._item("menu", getattr(bpy.types, menu).bl_label if text is None else text,
                   icon != "NONE" or icon_value is not None)

    def separator(self, **k):
        pass

    def template_list(self, uilist, list_id, data, prop, active_data, active_prop, **k):
        assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
        assert hasattr(bpy.types, uilist)
        items = self._sub("list")
        for i, item in enumerate(getattr(data, prop)):
            getattr(bpy.types, uilist).draw_item(None, bpy.context, items._sub("column"), data, item, 0, active_data,
                                                 active_prop, i)
        self.log.append(("list", prop))

    def template_icon(self, icon_value=0, **k):
        self.log.append(("icon", icon_value))


def lines(node, width=PANEL_PX):
    """[(kind, text, characters its cell holds, characters it needs)] of every item under ``node``."""
    out = []
    kids = node.children
    if node.kind == "box":
        widths = [width - BOX_PX] * len(kids)
    elif node.kind == "list":  # the list's rows: the row's width less the side buttons and the list's frame
        widths = [width - LIST_PX] * len(kids)
    elif node.kind in ("row", "split") and kids:
        free = width - GAP_PX * (len(kids) - 1)
        if node.kind == "split" and node.factor and len(kids) > 1:
            widths = [node.factor * free] + [(1 - node.factor) * free / (len(kids) - 1)] * (len(kids) - 1)
        elif any(isinstance(k, Layout) and k.kind == "list" for k in kids):  # a list beside its +/- column
            widths = [width if isinstance(k, Layout) and k.kind == "list" else ICON_PX + PAD_PX for k in kids]
        else:
            widths = [free / len(kids)] * len(kids)
    else:
        widths = [width] * len(kids)
    for k, w in zip(kids, widths):
        if isinstance(k, Layout):
            out += lines(k, w)
        else:
            holds = int((w - PAD_PX - (ICON_PX if k["icon"] else 0)) // CHAR_PX)
            out.append((k["kind"], k["text"], holds, len(k["text"]) + k["extra"]))
    return out


class Region:
    width = REGION_PX  # the default layout's Properties editor, UI scale 1


def draw_panel(obj):
    """The Physics > Saucepan panel's calls for ``obj`` (made active) and its lines with their widths."""
    bpy.context.view_layer.objects.active = obj
    log = []
    root = Layout(log)
    panel = bpy.types.SAUCEPAN_PT_physics
    fake = type("Panel", (), {"layout": root})()
    ctx = type("Ctx", (), {"object": obj, "scene": bpy.context.scene, "window_manager": bpy.context.window_manager,
                           "region": Region(), "preferences": bpy.context.preferences})()
    panel.draw(fake, ctx)
    return log, lines(root)


def draw_menu(name):
    log = []
    root = Layout(log)
    getattr(bpy.types, name).draw(type("Menu", (), {"layout": root})(), bpy.context)
    return log, lines(root)


def check():
    addon = enable(ADDON)
    scene = bpy.context.scene
    dom = bpy.data.objects["Domain"]
    cache = addon.export.cache_dir(dom)
    files = sorted(f for f in os.listdir(cache) if f.endswith(".vdb"))
    # the viewport preview of the last frame, as the bake shows it, then the import that replaces it
    n = addon.preview.show(bpy.context, dom, cache, 3)
    pv = bpy.data.objects[addon.preview.name(dom)]
    import numpy as np

    mesh = pv.data
    rgba = np.zeros(4 * len(mesh.vertices), np.float32)
    mesh.attributes["sauce_color"].data.foreach_get("color", rgba)
    co = np.zeros(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", co)
    preview = {"particles": n, "prop": pv["saucepan_particles"], "vertices": len(mesh.vertices),
               "faces": len(mesh.polygons), "mean_color": rgba.reshape(-1, 4)[:, :3].mean(0).tolist(),
               "first_centre": co.reshape(-1, 6, 3)[0].mean(0).tolist(), "hide_render": pv.hide_render}
    surf = addon.importer.import_cache(bpy.context, dom, cache)
    preview["after_import"] = addon.preview.name(dom) in bpy.data.objects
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
    for name in ("Sauce", "Nozzle"):  # the flow-curve images are not saved with the .blend: draw them again
        addon.mixture.update_plot(bpy.data.objects[name], dom.saucepan.blending)
    panels, widths = {}, {}
    for name in ("Domain", "Sauce", "Nozzle", "Plate"):
        panels[name], widths[name] = draw_panel(bpy.data.objects[name])
    # the lines that only some states draw: an unknown preset's (long) error, a custom constituent, every
    # preset's name and hint in the list
    odd = box("Odd sauce", (0.01, 0.01, 0.01), (0.0, 0.0, 0.018))
    odd.saucepan.type = "SAUCE"
    odd.saucepan.constituents.add().label = "NoSuchSauce"
    panels["bad preset"], widths["bad preset"] = draw_panel(odd)
    odd.saucepan.constituents.clear()
    c = odd.saucepan.constituents.add()
    c.custom, c.label = True, "custom1"
    panels["custom"], widths["custom"] = draw_panel(odd)
    every = []
    for preset in addon.mixture.library():
        odd.saucepan.constituents.clear()
        odd.saucepan.constituents.add().label = preset.label
        _, w = draw_panel(odd)
        every += w
    widths["every preset"] = every
    bpy.data.objects.remove(odd)
    menu_log, _ = draw_menu("SAUCEPAN_MT_constituent_add")
    items = addon.ops._preset_items(None, bpy.context)
    look = {}
    mesh = surf.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
    if "sauce_look" in mesh.attributes:
        vals = np.zeros(3 * len(mesh.attributes["sauce_look"].data), np.float32)
        mesh.attributes["sauce_look"].data.foreach_get("vector", vals)
        look = vals.reshape(-1, 3).mean(0).tolist()
    look_is_colour = "sauce_look" in getattr(mesh, "color_attributes", {})
    surf.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh_clear()
    out = {"preview": preview, "look_frame3": look, "look_is_colour": look_is_colour, "panels": panels, "widths": widths, "menu": menu_log,
           "search_items": [list(i[:3]) + [i[3] if len(i) > 3 else 0] for i in items], "files": files, "verts_frame3": nverts, "color_frame3": color,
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


def readout():
    """The mixture editor's read-out of a sauce of honey and a user preset "Sx" with a surface tension (from the
    folder SAUCEPAN_PRESETS names), 25:75 by mass: its panel's lines and the read-out's values."""
    addon = enable(ADDON)
    empty_scene()
    dom = box("Domain", (0.04, 0.04, 0.04), (0.0, 0.0, 0.02))
    dom.saucepan.type = "DOMAIN"
    sauce = box("Sauce", (0.02, 0.02, 0.02), (0.0, 0.0, 0.018))
    sauce.saucepan.type = "SAUCE"
    for label, weight in (("Ho", 0.25), ("Sx", 0.75)):
        c = sauce.saucepan.constituents.add()
        c.label, c.weight = label, weight
    log, widths = draw_panel(sauce)
    r = addon.mixture.readout(sauce, dom.saucepan.blending)
    return {"labels": [x[1] for x in log if x[0] == "label"], "widths": widths,
            "readout": {k: r[k] for k in ("h", "eta", "sigma_y", "density", "surface_tension")} if "h" in r else r}


def temperature():
    """The Domain's Temperature on: a sauce at 30 degC, a nozzle at 40, a plate held at 5 in air at 20. What the
    scene file gets, the panels' settings and the read-out's lines, and the viewport preview coloured by temperature
    from a points file with a temperature attribute."""
    import numpy as np
    from saucepan import _core

    addon = enable(ADDON)
    scene, dom = domain_scene(2, 0.04, 0.004)
    dom.saucepan.cache_dir = os.path.join(OUT, "cache") + os.sep
    dom.saucepan.use_temperature = True
    dom.saucepan.air_temperature = 20.0
    sauce = box("Sauce", (0.02, 0.02, 0.02), (0.0, 0.0, 0.018))
    sauce.saucepan.type = "SAUCE"
    c = sauce.saucepan.constituents.add()
    c.label, c.weight = "Ho", 1.0
    sauce.saucepan.temperature = 30.0
    bpy.ops.mesh.primitive_circle_add(vertices=16, radius=0.003, fill_type="NGON", location=(0.0, 0.0, 0.036))
    noz = bpy.context.object
    noz.name = "Nozzle"
    noz.saucepan.type = "EMITTER"
    noz.saucepan.temperature = 40.0
    c = noz.saucepan.constituents.add()
    c.label, c.weight = "Ho", 1.0
    plate = box("Plate", (0.03, 0.03, 0.004), (0.0, 0.0, 0.004))
    plate.saucepan.type = "COLLIDER"
    plate.saucepan.hold_temperature = True
    plate.saucepan.temperature = 5.0
    plate.saucepan.heat_transfer = 800.0
    d, out = addon.export.build_scene(bpy.context, dom)
    path = addon.io_scene.write_scene_file(out, d)
    panels = {o.name: [list(x) for x in draw_panel(o)[0]] for o in (dom, sauce, noz, plate)}
    log, widths = draw_panel(sauce)
    r = addon.mixture.readout(sauce, dom.saucepan.blending, addon.mixture.domain_temperature(bpy.context, sauce))
    # the preview by temperature: three particles at 280, 290 and 300 K
    folder = os.path.join(OUT, "preview")
    os.makedirs(folder, exist_ok=True)
    x = np.array([[0.0, 0.0, 0.01], [0.005, 0.0, 0.01], [0.01, 0.0, 0.01]])
    T = np.array([280.0, 290.0, 300.0])
    _core.write_points(os.path.join(folder, "particles_0001.vdb"), x, np.zeros((3, 3)),
                       np.hstack([np.ones((3, 1)), T[:, None]]).astype(np.float32), np.arange(3, dtype=np.uint64),
                       ["Ho"], 0.001, scalar_names=["temperature"])
    dom.saucepan.preview_color = "TEMPERATURE"
    shown = addon.preview.show(bpy.context, dom, folder, 1)
    obj = bpy.data.objects[addon.preview.name(dom)]
    attr = obj.data.attributes[addon.shading.COLOR_ATTR]
    order = np.argsort([v.co.x for v in obj.data.vertices][::6])  # each particle's first corner, by x
    colors = [list(attr.data[6 * int(i)].color)[:3] for i in order]
    return {"scene": d, "scene_path": path, "panels": panels, "labels": [x[1] for x in log if x[0] == "label"],
            "widths": widths, "readout": {k: r.get(k) for k in ("h", "eta", "sigma_y", "temperature_c", "shifted",
                                                                "error")},
            "shown": shown, "colors": colors, "range": list(obj["saucepan_temperature_range"])}


results = {}
if STEP == "temperature":
    results["temperature"] = temperature()
if STEP == "readout":
    results["readout"] = readout()
if STEP in ("build", "all"):
    results["build"] = build()
if STEP == "all":
    results["bake"] = bake()
if STEP in ("check", "all"):
    results["check"] = check()
for k, v in results.items():
    with open(os.path.join(OUT, f"{k}.json"), "w") as f:
        json.dump(v, f, indent=1)
