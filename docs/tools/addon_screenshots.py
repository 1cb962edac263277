"""Run by docs/tools/addon_screenshots.sh, twice:

    blender start.blend --python addon_screenshots.py -- WORK       in a real window: the shots, into WORK/*.png
    python addon_screenshots.py --crop WORK docs/images             crop them into docs/images/addon_*.png

In the window a chain of timers (the UI must draw between steps) builds the scene, shoots the Properties editor with
the mixture panel, starts a bake as the Bake button does, shoots the window while the preview shows, waits for the
import, and opens the preset picker for a last shot. Each shot prints 'SHOT name'.
"""

import os
import sys

if "--crop" in sys.argv:
    import matplotlib.image as mpimg

    work, dest = sys.argv[sys.argv.index("--crop") + 1:][:2]
    # (source, target, (top, bottom, left, right) in px of the 1920 x 1080 window, top-left origin; None: all)
    crops = [
        ("panel.png", "addon_mixture_panel.png", None),
        ("baking.png", "addon_baking_preview.png", (330, 1100, 420, 1920)),  # the viewport's middle and the panel
        ("picker.png", "addon_preset_picker.png", (600, 1000, 330, 1450)),  # the menu
    ]
    for src, dst, box in crops:
        img = mpimg.imread(os.path.join(work, src))
        if box is not None:
            t, b, l, r = box
            img = img[t:b, l:r]
        mpimg.imsave(os.path.join(dest, dst), img)
        print(f"{dest}/{dst}: {img.shape[1]} x {img.shape[0]} px")
    sys.exit(0)

import bpy  # noqa: E402

# the scripts that drive the add-on in a real Blender share their set-up (the add-on enabled, an empty scene, boxes)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "addon", "blender"))
from addon_kit import box, domain_scene, enable  # noqa: E402

WORK = sys.argv[sys.argv.index("--") + 1]
ADDON = "saucepan_blender"


def area(kind):
    w = bpy.context.window_manager.windows[0]
    return w, next(a for a in w.screen.areas if a.type == kind)


def override(kind):
    w, a = area(kind)
    region = next(r for r in a.regions if r.type == "WINDOW")
    return bpy.context.temp_override(window=w, area=a, region=region)


def shoot(name, kind=None):
    path = os.path.join(WORK, name)
    w = bpy.context.window_manager.windows[0]
    if kind is None:
        with bpy.context.temp_override(window=w):
            bpy.ops.screen.screenshot(filepath=path)
    else:
        with override(kind):
            bpy.ops.screen.screenshot_area(filepath=path)
    print("SHOT", name, flush=True)


def build():
    addon = enable(ADDON)
    scene, dom = domain_scene(16, 0.05, 0.0025)
    plate = box("Plate", (0.04, 0.04, 0.004), (0.0, 0.0, 0.004))
    plate.saucepan.type = "COLLIDER"
    sauce = box("Sauce", (0.016, 0.016, 0.016), (-0.008, 0.0, 0.016))
    sauce.saucepan.type = "SAUCE"
    for label, w in (("Ho", 0.5), ("My", 0.5)):
        c = sauce.saucepan.constituents.add()
        c.label, c.weight = label, w
    bpy.ops.mesh.primitive_circle_add(vertices=16, radius=0.004, fill_type="NGON", location=(0.012, 0.0, 0.045))
    noz = bpy.context.object
    noz.name = "Nozzle"
    noz.saucepan.type = "EMITTER"
    noz.saucepan.speed = 0.3
    noz.saucepan.emit_start, noz.saucepan.emit_end = 1, 16
    c = noz.saucepan.constituents.add()
    c.label = "Ho"
    for o in bpy.context.view_layer.objects:
        o.select_set(o.name == "Sauce")
    bpy.context.view_layer.objects.active = sauce
    addon.mixture.update_plot(sauce, dom.saucepan.blending)
    _, props = area("PROPERTIES")
    print("REGION", next(r.width for r in props.regions if r.type == "WINDOW"), "px", flush=True)
    for s in props.spaces:
        if s.type == "PROPERTIES":
            s.context = "PHYSICS"
    _, view = area("VIEW_3D")
    for s in view.spaces:
        if s.type == "VIEW_3D":
            s.shading.type = "SOLID"
            s.shading.color_type = "VERTEX"  # Solid > Attribute: the preview's mixture colours
            s.overlay.show_floor = False
    with override("VIEW_3D"):
        for o in bpy.context.view_layer.objects:
            o.select_set(o.name == "Domain")
        bpy.ops.view3d.view_selected()
        r3d = bpy.context.area.spaces.active.region_3d
        r3d.view_distance *= 2.2  # the box and what is around it
        for o in bpy.context.view_layer.objects:
            o.select_set(o.name == "Sauce")
    bpy.app.timers.register(panel_shot, first_interval=2.0)


def panel_shot():
    shoot("panel.png", "PROPERTIES")
    with override("VIEW_3D"):
        bpy.ops.saucepan.bake("INVOKE_DEFAULT")
    bpy.context.view_layer.objects.active = bpy.data.objects["Domain"]
    bpy.app.timers.register(baking_shot, first_interval=1.0)


def baking_shot():
    addon = sys.modules[ADDON]
    job = addon.ops.JOBS.get("Domain")
    if job is None or (job.running and job.done < 10):
        return 1.0  # again in a second
    shoot("baking.png")
    bpy.app.timers.register(wait_import, first_interval=1.0)


def wait_import():
    addon = sys.modules[ADDON]
    job = addon.ops.JOBS.get("Domain")
    if job.running or "Domain sauce" not in bpy.data.objects:
        return 1.0
    bpy.context.view_layer.objects.active = bpy.data.objects["Sauce"]
    with override("PROPERTIES"):
        bpy.ops.wm.call_menu(name="SAUCEPAN_MT_constituent_add")
    bpy.app.timers.register(picker_shot, first_interval=1.5)


def picker_shot():
    shoot("picker.png")
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(build, first_interval=2.0)
