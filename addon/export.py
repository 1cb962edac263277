"""Blender objects to a scene file (saucepan.scene/1, docs/scenes.md) and its meshes, in the domain's cache folder.

This module reads Blender (objects, their evaluated meshes, poses and settings); io_scene.py, which needs no bpy,
turns what it read into the scene's dict and writes it. Lengths are converted to metres with the scene's unit scale.
Sauce volumes are written as world-space OBJ meshes at the start frame. Colliders are written as OBJ meshes in their
local frame (object scale applied); when they move, their pose is sampled at every frame of the range. Emitters are
nozzles at the object's origin, pointing along its -Z axis, with the radius of its extent in X and Y.
"""

import os

import bpy

from . import io_scene, mixture
from .io_scene import SCENE_FILE, ExportError  # noqa: F401 (the add-on's names for them)


def cache_dir(domain):
    d = bpy.path.abspath(domain.saucepan.cache_dir or "//saucepan_cache/")
    if not d:
        raise ExportError(f"{domain.name}: Cache: no folder set")
    return os.path.normpath(d)


def frame_range(scene, domain):
    s = domain.saucepan
    return (scene.frame_start, scene.frame_end) if s.use_scene_frames else (s.frame_start, s.frame_end)


def find_domain(context):
    obj = context.object
    if obj is not None and obj.saucepan.type == "DOMAIN":
        return obj
    domains = [o for o in context.scene.objects if o.saucepan.type == "DOMAIN"]
    if not domains:
        raise ExportError("no Saucepan domain: set an object's Physics > Saucepan type to Domain")
    return domains[0]


def _triangles(obj, depsgraph, world):
    """Vertices (n by 3, scene units) and triangles (m by 3) of the evaluated mesh (modifiers applied), in world or
    local (scaled) space; read in bulk with foreach_get, not vertex by vertex."""
    import numpy as np

    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    try:
        mesh.calc_loop_triangles()
        verts = np.empty(3 * len(mesh.vertices), np.float64)
        mesh.vertices.foreach_get("co", verts)
        verts = verts.reshape(-1, 3)
        tris = np.empty(3 * len(mesh.loop_triangles), np.int64)
        mesh.loop_triangles.foreach_get("vertices", tris)
        tris = tris.reshape(-1, 3)
    finally:
        ev.to_mesh_clear()
    m = np.array(obj.matrix_world)
    if world:
        verts = verts @ m[:3, :3].T + m[:3, 3]
    else:
        verts = verts * np.array(obj.matrix_world.to_scale())
    if not len(tris):
        raise ExportError(f"{obj.name}: the mesh has no faces")
    return verts, tris


def _export_mesh(obj, depsgraph, out, unit, kind, world):
    """Write the object's mesh to ``out/meshes/<kind>_<name>.obj`` (world or local frame); returns the relative path."""
    if obj.type != "MESH":
        raise ExportError(f"{obj.name}: a {kind.capitalize()} must be a mesh object")
    rel = f"meshes/{kind}_{io_scene.safe_name(obj.name)}.obj"
    verts, tris = _triangles(obj, depsgraph, world=world)
    from saucepan.meshio import write_obj

    frame = "world" if world else "local"
    write_obj(os.path.join(out, rel), verts * unit, tris,
              [f"{kind} {obj.name} ({frame} frame)", "units: metres; written by the Saucepan add-on"])
    return rel


def _mixture(obj, labels):
    s = obj.saucepan
    if not len(s.constituents):
        raise ExportError(f"{obj.name}: Mixture: add at least one constituent")
    mix = {}
    for m, w in mixture.materials(s):
        mix[m.label] = mix.get(m.label, 0.0) + w
        labels.setdefault(m.label, m)
    if sum(mix.values()) <= 0:
        raise ExportError(f"{obj.name}: Mixture: the weights must not all be zero")
    return mix


def build_scene(context, domain):
    """The scene dict for ``domain`` and the folder it belongs in; writes the mesh files there."""
    scene = context.scene
    unit = scene.unit_settings.scale_length or 1.0  # metres per Blender unit
    s = domain.saucepan
    out = cache_dir(domain)
    os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
    fs, fe = frame_range(scene, domain)
    if fe < fs:
        raise ExportError(f"{domain.name}: Frame End: must be >= Frame Start ({fs}), got {fe}")
    fps = scene.render.fps / scene.render.fps_base
    box = io_scene.domain_box([domain.matrix_world @ _vec(c) for c in domain.bound_box], unit, s.cell_size)

    frame_now = scene.frame_current
    scene.frame_set(fs)
    depsgraph = context.evaluated_depsgraph_get()
    labels = {}
    fills, emitters, colliders, moving = [], [], [], []
    try:
        for obj in scene.objects:
            t = obj.saucepan.type
            if t == "SAUCE":
                rel = _export_mesh(obj, depsgraph, out, unit, "sauce", world=True)
                fills.append({"shape": "mesh", "file": rel, "mixture": _mixture(obj, labels),
                              **_temperature(s, obj)})
            elif t == "EMITTER":
                m = obj.matrix_world
                axis = m.to_3x3() @ _vec((0.0, 0.0, -1.0))
                if axis.length == 0:
                    raise ExportError(f"{obj.name}: the emitter's scale is zero")
                axis.normalize()
                dims = obj.dimensions
                radius = max(dims.x, dims.y) / 2 * unit
                es = obj.saucepan
                emitters.append({**io_scene.emitter(obj.name, [c * unit for c in m.translation], axis, radius,
                                                    es.speed, es.emit_start, es.emit_end, fs, fps),
                                 "mixture": _mixture(obj, labels), **_temperature(s, obj)})
            elif t == "COLLIDER":
                rel = _export_mesh(obj, depsgraph, out, unit, "collider", world=False)
                c = {"shape": "mesh", "file": rel, "boundary": obj.saucepan.boundary,
                     "friction": obj.saucepan.friction, "wetting": obj.saucepan.wetting}
                if obj.saucepan.wetting == "neutral" and obj.saucepan.use_contact_angle:
                    c["contact_angle"] = obj.saucepan.contact_angle  # [degree]
                if s.use_temperature and obj.saucepan.hold_temperature:
                    c.update(_temperature(s, obj), heat_transfer=obj.saucepan.heat_transfer)
                colliders.append(c)
                moving.append((obj, c))
        # poses: one per frame; a collider whose pose never changes keeps one
        poses = {obj.name: [] for obj, _ in moving}
        for f in range(fs, fe + 1):
            if moving and f != fs:
                scene.frame_set(f)
            for obj, _ in moving:
                m = obj.matrix_world
                q = m.to_quaternion()
                poses[obj.name].append(([c * unit for c in m.translation], [q.w, q.x, q.y, q.z]))
        for obj, c in moving:
            c["motion"] = io_scene.motion(poses[obj.name], fs)
    finally:
        scene.frame_set(frame_now)
    if not fills and not emitters:
        raise ExportError("no sauce: give a mesh the type Sauce or Emitter, with a mixture")

    custom = {c.label or "custom" for o in scene.objects for c in o.saucepan.constituents if c.custom}
    presets = {p.label for p in mixture.library()} if labels else set()
    d = io_scene.scene_dict(
        name=f"{bpy.path.basename(bpy.data.filepath) or 'untitled'}: {domain.name}", fps=fps, frames=(fs, fe),
        box=box, gravity=[g * 1.0 for g in scene.gravity] if scene.use_gravity else [0.0, 0.0, 0.0],
        materials=io_scene.materials(labels, presets, custom), blending=s.blending, moduli_scale=s.moduli_scale,
        integrator=s.integrator, surface_tension=s.surface_tension, fills=fills, emitters=emitters, colliders=colliders,
        surfacing=io_scene.surfacing(s.voxel_size, s.smoothing_radius, unit), checkpoint_every=s.checkpoint_every,
        air=io_scene.air(s.air_temperature, s.air_heat_transfer) if s.use_temperature else None)
    return d, out


def _temperature(domain_settings, obj):
    """{"temperature": [K]} of a sauce, an emitter or a held collider (its °C), with the Domain's Temperature on."""
    if not domain_settings.use_temperature:
        return {}
    return {"temperature": io_scene.kelvin(obj.saucepan.temperature)}


def _vec(c):
    from mathutils import Vector

    return Vector(c)


def write_scene(context, domain):
    """Write ``<cache>/scene.json`` (and meshes); returns its path. It re-bakes with ``saucepan bake``."""
    d, out = build_scene(context, domain)
    return io_scene.write_scene_file(out, d)
