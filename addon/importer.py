"""A bake's frames in Blender: a Volume object reading the surface_####.vdb sequence in step with the timeline, a
mesh object whose Volume to Mesh modifier turns its level set `surface` into the sauce's surface (threshold 0), and
a Cycles-ready material whose colour follows the mixture.

The colour: a hidden helper mesh holds, for the frame, the voxels of the surface file's narrow band nearest the
zero crossing (|surface| <= one voxel) with a colour attribute: the mixture-weighted mean of the presets' display
colours, weighted by the file's `mix_<label>` grids. Those grids are the particles' mixing ratios smoothed with the
same Gaussian as the surface (docs/surfacing.md), so the colour varies smoothly over the surface, with no
nearest-particle blotches. A geometry-nodes modifier after Volume to Mesh gives each surface vertex the colour of
the nearest band voxel (attribute ``sauce_color``, less than a voxel away), and the material reads it. A surface
file without mix grids falls back to the frame's particles (particles_####.vdb). A frame-change handler loads
each frame's points.
"""

import json
import os

import bpy
from bpy.app.handlers import persistent

from . import shading
from .errors import user_errors

COLOR_ATTR = shading.COLOR_ATTR
LOOK_ATTR = shading.LOOK_ATTR
TAG = "saucepan_cache"  # custom property on the helper object: the bake folder it shows


class CacheError(Exception):
    """The cache folder holds no bake the add-on can load; the message names the folder and what is missing."""


def _manifest(out):
    """The bake's manifest (bake.json, saucepan.bake/1), opened as every reader of a bake opens it
    (saucepan.cache.folder.open_bake), with its frame range checked: what import_cache needs. Errors in the panel's
    words."""
    from saucepan.cache.folder import NoBake, open_bake
    from saucepan.errors import InputError

    from .job import ui_message

    path = os.path.join(out, "bake.json")
    try:
        _, m = open_bake(out)
        st = m["settings"]
        int(st["frame_start"]), int(st["frame_end"])  # what import_cache needs, checked here
    except NoBake:
        raise CacheError(f"Cache folder {out}: no bake yet (no bake.json); press Bake") from None
    except InputError as e:  # unreadable, or not one of ours
        raise CacheError(ui_message(str(e))) from None
    except (ValueError, KeyError, TypeError) as e:
        raise CacheError(f"{path}: not a Saucepan bake manifest ({e}); Free Bake and bake again") from None
    return m


def _link(context, obj):
    context.scene.collection.objects.link(obj)


def _names(domain):
    return f"{domain.name} sauce", f"{domain.name} sauce volume", f"{domain.name} sauce particles"


def remove_import(domain):
    """Remove the import's objects and the bake's viewport preview."""
    from . import preview

    preview.remove(domain)
    surface, volume, points = _names(domain)
    for name in (surface, volume, points):
        obj = bpy.data.objects.get(name)
        if obj is not None:
            data = obj.data
            bpy.data.objects.remove(obj)
            if data is not None and data.users == 0:
                if isinstance(data, bpy.types.Volume):
                    bpy.data.volumes.remove(data)
                elif isinstance(data, bpy.types.Mesh):
                    bpy.data.meshes.remove(data)


def _socket(sockets, name, kind=None):
    """The enabled socket called ``name`` (of type ``kind``): Blender 3.4 keeps one socket per data type."""
    found = [s for s in sockets if s.name == name and getattr(s, "enabled", True)]
    if kind is not None:
        typed = [s for s in found if s.type == kind]
        found = typed or found
    if not found:
        raise RuntimeError(f"node socket {name!r} not found")
    return found[0]


def _colour_nodes(points_obj):
    """Geometry nodes: each vertex takes the colour attribute of the nearest point of ``points_obj``."""
    ng = bpy.data.node_groups.new("Saucepan mixture colour", "GeometryNodeTree")
    if hasattr(ng, "interface"):  # Blender 4.0+
        ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    else:
        ng.inputs.new("NodeSocketGeometry", "Geometry")
        ng.outputs.new("NodeSocketGeometry", "Geometry")
    n, links = ng.nodes, ng.links
    gin, gout = n.new("NodeGroupInput"), n.new("NodeGroupOutput")
    info = n.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = points_obj
    info.transform_space = "RELATIVE"
    pos = n.new("GeometryNodeInputPosition")
    nearest = n.new("GeometryNodeSampleNearest")
    nearest.domain = "POINT"
    links.new(info.outputs["Geometry"], _socket(nearest.inputs, "Geometry"))
    links.new(pos.outputs["Position"], _socket(nearest.inputs, "Sample Position"))
    geometry = gin.outputs[0]
    # the colour and the look, both blended by mixture (shading.py)
    for name, kind, socket in ((COLOR_ATTR, "FLOAT_COLOR", "RGBA"), (LOOK_ATTR, "FLOAT_VECTOR", "VECTOR")):
        attr = n.new("GeometryNodeInputNamedAttribute")
        attr.data_type = kind
        attr.inputs["Name"].default_value = name
        sample = n.new("GeometryNodeSampleIndex")
        sample.data_type = kind
        sample.domain = "POINT"
        store = n.new("GeometryNodeStoreNamedAttribute")
        store.data_type = kind
        store.domain = "POINT"
        store.inputs["Name"].default_value = name
        links.new(info.outputs["Geometry"], _socket(sample.inputs, "Geometry"))
        links.new(_socket(attr.outputs, "Attribute", socket), _socket(sample.inputs, "Value", socket))
        links.new(nearest.outputs["Index"], _socket(sample.inputs, "Index"))
        links.new(geometry, _socket(store.inputs, "Geometry"))
        links.new(_socket(sample.outputs, "Value", socket), _socket(store.inputs, "Value", socket))
        geometry = store.outputs[0]
    links.new(geometry, gout.inputs[0])
    return ng


def looks(context, labels):
    """{label: look} of a bake's constituents: a preset's ``look`` field, a custom constituent's Look setting (the
    scene's sauces and emitters name it), "" (glossy) for anything else."""
    from . import mixture

    custom = {c.label: c.look for o in context.scene.objects if o.saucepan.type in ("SAUCE", "EMITTER")
              for c in o.saucepan.constituents if c.custom}
    out = {}
    for label in labels:
        if label in custom:
            out[label] = custom[label]
            continue
        try:
            out[label] = mixture.library().resolve(label).look
        except user_errors():  # not a preset of this machine's library: the default look
            out[label] = ""
    return out


def import_cache(context, domain, out):
    """Create (or recreate) the Volume, surface and particle objects for the bake in ``out``."""
    from saucepan.cache.folder import frame_path

    remove_import(domain)
    m = _manifest(out)
    st = m["settings"]
    fs, fe = st["frame_start"], st["frame_end"]
    unit = context.scene.unit_settings.scale_length or 1.0
    surface_name, volume_name, points_name = _names(domain)

    vol = bpy.data.volumes.new(volume_name)
    first = str(frame_path(out, "surface", fs))
    vol.filepath = bpy.path.relpath(first) if bpy.data.filepath else first
    vol.is_sequence = True
    vol.frame_start = fs      # the file numbers are the scene's frame numbers
    vol.frame_offset = fs - 1
    vol.frame_duration = fe - fs + 1
    vol.sequence_mode = "CLIP"
    vol_obj = bpy.data.objects.new(volume_name, vol)
    vol_obj.hide_render = True  # the level set is drawn through its mesh, not as fog
    vol_obj.display_type = "BOUNDS"
    _link(context, vol_obj)

    pts = bpy.data.objects.new(points_name, bpy.data.meshes.new(points_name))
    pts[TAG] = out
    pts["saucepan_colors"] = json.dumps({x["label"]: x["color"] for x in m.get("materials", [])})
    pts["saucepan_looks"] = json.dumps(looks(context, [x["label"] for x in m.get("materials", [])]))
    pts.display_type = "BOUNDS"  # a cloud of vertices: nothing to render, but evaluated in renders (not hidden)
    _link(context, pts)

    surf = bpy.data.objects.new(surface_name, bpy.data.meshes.new(surface_name))
    mod = surf.modifiers.new("Saucepan surface", "VOLUME_TO_MESH")
    mod.object = vol_obj
    mod.grid_name = "surface"
    mod.threshold = 0.0  # the level set's zero crossing
    mod.resolution_mode = "GRID"
    mod.use_smooth_shade = True  # flat-shaded, the voxel-sized facets show as a fine grain
    gn = surf.modifiers.new("Saucepan mixture colour", "NODES")
    gn.node_group = _colour_nodes(pts)
    surf.data.materials.append(shading.sauce_material(f"{domain.name} sauce", unit))
    _link(context, surf)
    for o in (vol_obj, pts, surf):
        o.scale = (1 / unit,) * 3  # files are in metres
    domain.display_type = "WIRE"
    domain.hide_render = True
    for o in context.scene.objects:  # the sauce now renders through its mesh; its sources step aside
        if o.saucepan.type in ("SAUCE", "EMITTER"):
            o.display_type = "WIRE"
            o.hide_render = True
    load_particles(pts, context.scene.frame_current)
    return surf


def _band_colour_points(surface_path):
    """Positions [m] and mixture ratios (n by k) at the band voxels within one voxel of the zero crossing of a
    surface file, with the labels of its mix_<label> grids; None if the file has no mix grids to read."""
    import numpy as np
    from saucepan import _core

    labels = [g[4:] for g in _core.vdb_grid_names(surface_path) if g.startswith("mix_")]
    if not labels:
        return None
    s = _core.read_level_set(surface_path, "surface")
    keep = np.abs(s.values) <= s.voxel_size
    mix = np.zeros((int(keep.sum()), len(labels)))
    for j, label in enumerate(labels):
        d = _core.read_level_set(surface_path, f"mix_{label}")
        if d.positions.shape != s.positions.shape or not np.array_equal(d.positions, s.positions):
            return None  # not written on the surface's band (an older file): the particles give the colour
        mix[:, j] = d.values[keep]
    mix = np.clip(mix, 0.0, None)
    some = mix.sum(1) > 1e-3  # voxels with no sauce nearby carry no mixture: their neighbours colour the surface
    return s.positions[keep][some], mix[some], labels


def load_particles(pts, frame):
    """Put frame ``frame``'s colour points (the surface band's smoothed mixture, else the particles) and their
    mixture colours into the helper mesh (empty if the frame has no file); returns the number of points."""
    import numpy as np

    from saucepan import _core
    from saucepan.cache.folder import frame_path
    from saucepan.materials import hex_rgb, srgb_to_linear

    out = pts.get(TAG)
    mesh = pts.data
    surface = str(frame_path(out, "surface", frame)) if out else ""
    points = str(frame_path(out, "particles", frame)) if out else ""

    band = _band_colour_points(surface) if surface and os.path.isfile(surface) else None
    if band is not None:
        x, mix, labels = band
    elif points and os.path.isfile(points):
        d = _core.read_points(points)
        x, mix, labels = d.positions, d.mixture, d.labels
    else:
        mesh.clear_geometry()
        return 0
    colors = json.loads(pts.get("saucepan_colors", "{}"))
    rgb = np.zeros((len(x), 3))
    for j, label in enumerate(labels):
        rgb += mix[:, j:j + 1] * np.array(srgb_to_linear(hex_rgb(colors.get(label, ""))))
    w = mix.sum(1, keepdims=True)
    rgb /= np.where(w > 0, w, 1)
    mesh.clear_geometry()
    mesh.vertices.add(len(x))
    mesh.vertices.foreach_set("co", x.astype(np.float32).ravel())
    attr = mesh.attributes.get(COLOR_ATTR) or mesh.attributes.new(COLOR_ATTR, "FLOAT_COLOR", "POINT")
    rgba = np.concatenate([rgb, np.ones((len(x), 1))], 1).astype(np.float32)
    attr.data.foreach_set("color", rgba.ravel())
    looks_of = json.loads(pts.get("saucepan_looks", "{}"))
    look = shading.mix_looks(mix, [looks_of.get(label, "") for label in labels]).astype(np.float32)
    attr = mesh.attributes.get(LOOK_ATTR) or mesh.attributes.new(LOOK_ATTR, "FLOAT_VECTOR", "POINT")
    attr.data.foreach_set("vector", look.ravel())
    mesh.update()
    return len(x)


@persistent
def on_frame_change(scene, depsgraph=None):
    for obj in scene.objects:
        if TAG in obj.keys() and obj.type == "MESH":
            try:
                load_particles(obj, scene.frame_current)
            except user_errors() as e:  # a damaged frame file must not break playback; the console says why
                print(f"saucepan: frame {scene.frame_current}: {e}")


def register():
    if on_frame_change not in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.append(on_frame_change)


def unregister():
    if on_frame_change in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.remove(on_frame_change)
