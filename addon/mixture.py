"""The mixture editor's model: an object's constituents as saucepan materials, the blended read-out (the same
``saucepan.blending.blend`` the command line's ``saucepan blend`` prints) and the flow-curve image."""

import bpy

from . import paths
from .errors import user_errors

_library = None


def library():
    global _library
    if _library is None:
        from saucepan.presets import load_library

        _library = load_library()
    return _library


def preset_items():
    """(label, "label: name", description) for every preset: the search list of the Add operator."""
    return [(m.label, f"{m.label}: {m.name}", f"h {m.h:.3g}, eta {m.eta:.3g} Pa s^h, sigma_Y {m.sigma_y:.3g} Pa")
            for m in library()]


def _hex(rgb):
    return "#" + "".join(f"{max(0, min(255, round(c * 255))):02X}" for c in rgb)


def materials(settings):
    """[(Material, weight)] of an object's settings; custom constituents become inline materials."""
    from saucepan.materials import Material

    out = []
    for c in settings.constituents:
        if c.custom:
            label = c.label or "custom"
            m = Material(label=label, name=label, h=c.h, eta=c.eta, sigma_y=c.sigma_y, density=c.density,
                         color=_hex(c.color))
        else:
            m = library().resolve(c.label)
        out.append((m, c.weight))
    return out


def readout(obj, blending="nonlinear"):
    """The blended parameters the panel shows: {h, eta, sigma_y, density, model} or {error}."""
    err = paths.ensure_importable()
    if err:
        return {"error": err}
    from saucepan.blending import blend

    s = obj.saucepan
    try:
        pairs = materials(s)
        if not pairs:
            return {"error": "add a constituent"}
        if sum(w for _, w in pairs) <= 0:
            return {"error": "the weights are all zero"}
        model = "linear" if blending == "labels" else blending
        b = blend([m for m, _ in pairs], [w for _, w in pairs], model)
    except user_errors() as e:  # an unknown preset, a value outside the model's domain: the panel shows it
        return {"error": str(e)}
    return {"h": b.h, "eta": b.eta, "sigma_y": b.sigma_y, "density": b.density, "model": b.model, "blend": b,
            "materials": [m for m, _ in pairs]}


def domain_blending(context):
    scene = getattr(context, "scene", None)  # None while a file loads
    for o in scene.objects if scene is not None else ():
        if o.saucepan.type == "DOMAIN":
            return o.saucepan.blending
    return "nonlinear"


def invalidate(obj):
    """Forget the object's read-out and redraw its flow curves (a slider moved)."""
    if obj is None or not hasattr(obj, "saucepan"):
        return
    update_plot(obj, domain_blending(bpy.context))  # readout() catches the user's errors: no exception here


def update_plot(obj, blending="nonlinear", width=256, height=160):
    """Draw the constituents' and the blend's flow curves into the image 'Saucepan flow <object>'."""
    from saucepan.plotting import flow_curve_image

    r = readout(obj, blending)
    name = f"Saucepan flow {obj.name}"
    img = bpy.data.images.get(name)
    if img is None or tuple(img.size) != (width, height):
        if img is not None:
            bpy.data.images.remove(img)
        img = bpy.data.images.new(name, width, height, alpha=True)
    curves = []
    if "error" not in r:
        curves = [(m, m.color if m.color.lower() != "#f2e6b8" else "#d8c878") for m in r["materials"]]
        curves.append((r["blend"], "#FFFFFF"))
    pixels = flow_curve_image(curves, width, height)
    img.pixels.foreach_set(pixels.ravel())
    img.update()
    if hasattr(img, "preview_ensure"):
        img.preview_ensure()
        if img.preview is not None and hasattr(img.preview, "reload"):
            img.preview.reload()
    return img
