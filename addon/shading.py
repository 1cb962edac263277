"""The sauce's material: one Principled BSDF whose colour, transmission, roughness and subsurface follow the mixture.

Each constituent has a look, from its preset (the ``look`` field, docs/presets.md; a custom constituent or a preset
without one is glossy):

    clear   translucent, like honey and syrups: transmission 1, roughness 0.05, no subsurface
    creamy  opaque and soft, like mayonnaise: transmission 0, roughness 0.3 (subsurface 0: see SUBSURFACE_RADIUS_M)
    glossy  opaque and glossy, like ketchup: transmission 0, roughness 0.2, no subsurface

At every point of the surface the colour (the mixture-weighted mean of the presets' display colours, linear RGB)
and the look (transmission, roughness and subsurface, blended by mix_looks: opaque constituents cloud a clear one)
come from the mixture, as
two point attributes: ``sauce_color`` (a colour) and ``sauce_look`` (a vector: transmission, roughness,
subsurface; not a colour, so the viewport's Solid > Attribute shading shows the sauce's colour). The importer
writes them on its colour points and a geometry-nodes modifier carries them to the surface (importer.py). IOR 1.47
(honey 1.49, sugar syrups and the oil of mayonnaise about 1.47). The subsurface radius (red, green, blue) is
SUBSURFACE_RADIUS_M: light goes about a millimetre into mayonnaise, so a sauce a few millimetres thick does not
let a backlight through. docs/addon.md, "Materials", has the table.
"""

import bpy

COLOR_ATTR = "sauce_color"
LOOK_ATTR = "sauce_look"

#: (transmission, roughness, subsurface) [-] of each look; "" (no look given) is glossy.
LOOKS = {
    "clear": (1.0, 0.05, 0.0),
    "creamy": (0.0, 0.3, 0.0),
    "glossy": (0.0, 0.2, 0.0),
}
DEFAULT_LOOK = "glossy"
IOR = 1.47
#: How far light scatters under the surface of a creamy sauce, per channel [m] (red farthest, as in milk). The
#: looks leave the subsurface weight at 0: at the samples saucepan render uses (16-32, and Debian's Blender 3.4 has
#: no denoiser) subsurface scattering speckled the surface, its fine-scale energy 2.1e-3 against 4.6e-5 without
#: (tests/render, bound 1.5e-4). An artist who renders with more samples can raise Subsurface in the material.
SUBSURFACE_RADIUS_M = (0.0010, 0.0006, 0.0004)


def look_values(look):
    """(transmission, roughness, subsurface) of a look's name; an unknown or empty one is glossy."""
    return LOOKS.get(look or DEFAULT_LOOK, LOOKS[DEFAULT_LOOK])


#: The share of opaque constituents (creamy or glossy) that makes a mixture opaque [-]: an emulsion's droplets or
#: a sauce's solids scatter light wherever they are, so a tenth of mayonnaise in honey is already milky.
OPAQUE_SHARE = 0.1


def mix_looks(mix, looks):
    """The looks blended by mixture: ``mix`` (n by k mixing ratios, numpy) and ``looks`` (k look names) give n by
    3 values (transmission, roughness, subsurface) for the ``sauce_look`` attribute. Roughness is the mixture's
    mean. Transmission is not: the opaque constituents' share o (creamy and glossy ones) clouds it, so it is
    (1 - min(1, o / OPAQUE_SHARE)) of the clear constituents' mean, and the subsurface is the creamy ones' part of
    the rest. Pure honey stays clear, half honey and half mayonnaise is creamy and opaque, as in a bowl."""
    import numpy as np

    table = np.array([look_values(x) for x in looks], float).reshape(len(looks), 3)
    w = mix.sum(1, keepdims=True)
    share = mix / np.where(w > 0, w, 1)  # n by k, rows summing to 1
    clear = np.array([1.0 if (x or DEFAULT_LOOK) == "clear" else 0.0 for x in looks])
    opaque = share @ (1 - clear)  # [-]
    cloud = np.minimum(1.0, opaque / OPAQUE_SHARE)
    clear_mean = (share * clear) @ table[:, 0]  # the clear constituents' transmission, by share
    clear_mean = np.divide(clear_mean, share @ clear, out=np.zeros_like(clear_mean), where=share @ clear > 0)
    trans = (1 - cloud) * clear_mean * (share @ clear > 0)
    sub = np.divide(share @ table[:, 2], opaque, out=np.zeros_like(opaque), where=opaque > 0) * cloud
    vals = np.stack([trans, share @ table[:, 1], sub], 1)
    vals[w[:, 0] <= 0] = look_values(DEFAULT_LOOK)
    return vals


def _input(bsdf, *names):
    """The first of ``names`` that the Principled BSDF of this Blender has (4.0 renamed several inputs)."""
    for n in names:
        if n in bsdf.inputs:
            return bsdf.inputs[n]
    raise RuntimeError(f"Principled BSDF has none of the inputs {names}")


def principled(name):
    """A new node material and its Principled BSDF (the one a new material starts with)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    return mat, next(nd for nd in mat.node_tree.nodes if nd.type == "BSDF_PRINCIPLED")


def attribute_node(mat, attr):
    """A node of @a mat that reads the geometry's attribute @a attr (the import's ``sauce_color``, ``sauce_look``)."""
    node = mat.node_tree.nodes.new("ShaderNodeAttribute")
    node.attribute_name = attr
    node.attribute_type = "GEOMETRY"
    return node


def sauce_material(name, unit=1.0):
    """A new material that reads ``sauce_color`` and ``sauce_look``; ``unit`` is the scene's metres per Blender
    unit (the subsurface radius is in Blender units)."""
    mat, bsdf = principled(name)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    color, look = attribute_node(mat, COLOR_ATTR), attribute_node(mat, LOOK_ATTR)
    split = nodes.new("ShaderNodeSeparateXYZ")  # x transmission, y roughness, z subsurface
    links.new(color.outputs["Color"], bsdf.inputs["Base Color"])
    links.new(look.outputs["Vector"], split.inputs[0])
    links.new(split.outputs[0], _input(bsdf, "Transmission Weight", "Transmission"))
    links.new(split.outputs[1], bsdf.inputs["Roughness"])
    links.new(split.outputs[2], _input(bsdf, "Subsurface Weight", "Subsurface"))
    bsdf.inputs["IOR"].default_value = IOR
    if hasattr(bsdf, "subsurface_method"):
        # Christensen-Burley: the diffusion profile, without the random walk's noise (at 16-32 samples and no
        # denoiser, as in Debian's Blender 3.4, a random walk left the surface speckled)
        bsdf.subsurface_method = "BURLEY"
    radius = [r / unit for r in SUBSURFACE_RADIUS_M]
    if "Subsurface Scale" in bsdf.inputs:  # Blender 4: the radius is a colour times a scale
        scale = max(radius)
        bsdf.inputs["Subsurface Radius"].default_value = [r / scale for r in radius]
        bsdf.inputs["Subsurface Scale"].default_value = scale
    else:  # Blender 3: the radius itself (times the subsurface weight)
        bsdf.inputs["Subsurface Radius"].default_value = radius
        links.new(color.outputs["Color"], bsdf.inputs["Subsurface Color"])
    if hasattr(mat, "diffuse_color"):  # the viewport's solid colour until the mixture's is known
        mat.diffuse_color = (0.8, 0.55, 0.25, 1.0)
    return mat
