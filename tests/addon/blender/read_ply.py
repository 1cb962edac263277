"""Run inside a Blender (blender -b --python THIS -- PLY OUT, or bpy's Python: python THIS -- PLY OUT): import a PLY
with Blender's own importer (4.x: wm.ply_import, C++; 3.x: the io_mesh_ply add-on) and write what came through to
OUT (JSON) and OUT.npy (the vertex positions, in Blender's order)."""

import json
import sys

import bpy
import bmesh  # after bpy: as a PyPI module, bpy is what makes bmesh importable
import numpy as np

ply, out = sys.argv[sys.argv.index("--") + 1:][:2]
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
if bpy.app.version >= (4, 0, 0):
    result = bpy.ops.wm.ply_import(filepath=ply)
else:
    result = bpy.ops.import_mesh.ply(filepath=ply)
(obj,) = bpy.context.selected_objects
me = obj.data
co = np.zeros(len(me.vertices) * 3)
me.vertices.foreach_get("co", co)
np.save(out + ".npy", co.reshape(-1, 3))
attributes = {}
for a in me.attributes:
    if a.name.startswith(".") or a.domain != "POINT" or a.data_type != "FLOAT":
        continue
    values = np.zeros(len(a.data))
    a.data.foreach_get("value", values)
    np.save(f"{out}.{a.name}.npy", values)
    attributes[a.name] = a.data_type
bm = bmesh.new()
bm.from_mesh(me)
info = {
    "blender": bpy.app.version_string, "result": sorted(result), "vertices": len(me.vertices),
    "polygons": len(me.polygons), "sides": sorted({len(p.vertices) for p in me.polygons}),
    "matrix_is_identity": [list(r) for r in obj.matrix_world] == [[float(i == j) for j in range(4)] for i in range(4)],
    "float_point_attributes": attributes,
    "volume": bm.calc_volume(signed=True),  # Blender's own signed volume [m^3]: > 0 if the normals point out
    "non_manifold_edges": sum(1 for e in bm.edges if not e.is_manifold),
}
with open(out, "w") as f:
    json.dump(info, f)
