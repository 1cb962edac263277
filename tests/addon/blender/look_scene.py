"""Driven by tests/addon/test_addon.py inside a real Blender (Debian's 3.4, or the bpy module 4.5):

    blender -b --python look_scene.py -- OUT        (or: python look_scene.py -- OUT with the bpy module)

Two slabs 1 cm thick side by side, honey on the left and mayonnaise on the right, each with the add-on's sauce
material (addon/shading.py) and the colour and look attributes the import gives a pure constituent, in front of a
glowing panel and nothing else: Cycles renders what comes through each. Writes OUT/look.png and OUT/look.json.
"""

import json
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from addon_kit import box, empty_scene, enable  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
OUT = argv[0]
ADDON = os.environ.get("SAUCEPAN_ADDON", "saucepan_blender")


def slab(addon, label, x):
    """A 2 x 1 x 2 cm box [m] of pure ``label`` at x, with the attributes and material of the add-on's import."""
    import numpy as np
    from saucepan.materials import hex_rgb, srgb_to_linear

    m = addon.mixture.library().resolve(label)
    o = box(m.name, (0.02, 0.01, 0.02), (x, 0.0, 0.0))
    n = len(o.data.vertices)
    rgb = srgb_to_linear(hex_rgb(m.color))
    col = o.data.attributes.new(addon.shading.COLOR_ATTR, "FLOAT_COLOR", "POINT")
    col.data.foreach_set("color", np.tile([*rgb, 1.0], n).astype(np.float32))
    look = addon.shading.mix_looks(np.ones((n, 1)), [m.look]).astype(np.float32)
    at = o.data.attributes.new(addon.shading.LOOK_ATTR, "FLOAT_VECTOR", "POINT")
    at.data.foreach_set("vector", look.ravel())
    o.data.materials.append(addon.shading.sauce_material(f"{m.name} sauce", 1.0))
    return {"label": label, "look": m.look, "look_values": look[0].tolist()}


def main():
    addon = enable(ADDON)
    scene = empty_scene()
    scene.unit_settings.scale_length = 1.0
    slabs = [slab(addon, "Ho", -0.015), slab(addon, "My", 0.015)]
    # the backlight: a glowing panel 2 cm behind the slabs, wider than both; no world light, no other lamp
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(0.0, 0.03, 0.0), rotation=(1.5708, 0.0, 0.0))
    panel = bpy.context.object
    panel.scale = (0.08, 0.04, 1.0)
    glow = bpy.data.materials.new("backlight")
    glow.use_nodes = True
    nodes = glow.node_tree.nodes
    for nd in list(nodes):
        if nd.type == "BSDF_PRINCIPLED":
            nodes.remove(nd)
    em = nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 2.0
    glow.node_tree.links.new(em.outputs[0], next(nd for nd in nodes if nd.type == "OUTPUT_MATERIAL").inputs[0])
    panel.data.materials.append(glow)
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    scene.world.use_nodes = True
    bg = next(nd for nd in scene.world.node_tree.nodes if nd.type == "BACKGROUND")
    bg.inputs["Strength"].default_value = 0.0
    bpy.ops.object.camera_add(location=(0.0, -0.1, 0.0), rotation=(1.5708, 0.0, 0.0))
    cam = bpy.context.object
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 0.06
    cam.data.clip_start = 0.001
    scene.camera = cam
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    if hasattr(scene.cycles, "use_denoising"):
        scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 96, 48
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = os.path.join(OUT, "look.png")
    bpy.ops.render.render(write_still=True)
    # the same slabs lit from the front, the panel dark: mayonnaise is white, not black (it reflects, only does not
    # let light through)
    em.inputs["Strength"].default_value = 0.0
    bpy.ops.object.light_add(type="SUN", location=(0.0, -0.2, 0.0), rotation=(1.5708 + 0.3, 0.0, 0.2))
    bpy.context.object.data.energy = 3.0
    scene.render.filepath = os.path.join(OUT, "look_front.png")
    bpy.ops.render.render(write_still=True)
    with open(os.path.join(OUT, "look.json"), "w") as f:
        json.dump({"blender": bpy.app.version_string, "slabs": slabs, "backlit": os.path.join(OUT, "look.png"),
                   "front": scene.render.filepath, "width_m": cam.data.ortho_scale}, f)


main()
