"""What the scripts that drive the add-on in a real Blender share (addon_scene.py and look_scene.py here, and
docs/tools/addon_screenshots.py): the add-on enabled, an empty scene, a box made as an artist makes one, and a
scene of a Domain box alone. Each
script puts this folder on ``sys.path`` first: Blender's ``--python`` does not."""

import sys

import bpy


def enable(module):
    """The add-on's module @a module, enabled (it is in BLENDER_USER_SCRIPTS/addons)."""
    import addon_utils

    if not addon_utils.check(module)[1]:
        addon_utils.enable(module, default_set=True)
    assert addon_utils.check(module)[1], "the add-on did not enable"
    return sys.modules[module]


def empty_scene():
    """The current scene without any object (the start file's cube, camera and light)."""
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    return bpy.context.scene


def box(name, size, location):
    """A mesh box of @a size (x, y, z) centred at @a location [scene units], its scale applied to the mesh."""
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location)
    o = bpy.context.object
    o.name = name
    o.scale = size
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    return o


def domain_scene(frames, side, cell_size):
    """An empty scene of frames 1 to @a frames at 50 fps holding a cube Domain of edge @a side [m] standing on the
    ground at the origin, its cells @a cell_size [m]: (scene, domain object)."""
    scene = empty_scene()
    scene.frame_start, scene.frame_end = 1, frames
    scene.render.fps = 50
    dom = box("Domain", (side, side, side), (0.0, 0.0, side / 2))
    dom.saucepan.type = "DOMAIN"
    dom.saucepan.cell_size = cell_size
    return scene, dom
