"""Properties > Physics > Saucepan: the object's type and its settings, the mixture editor (constituents with
sliders shown as normalised percentages, the live blended read-out and flow curves), and Bake / Resume / Free Bake.
Settings that shape a bake are locked while one exists, as Blender's own caches are."""

import os

import bpy

from . import export, mixture, ops, paths
from . import job as job_mod
from .errors import user_errors


# The panel's lines fit a Properties editor of Blender's default layout (1920 x 1080, UI scale 1): its region is 303
# px wide and a panel's layout 272 px of that (measured: 38 digits fit on a label, 39 are cut). A label of n
# characters takes 7 n + 8 px: 7 px is a digit of the 11 px UI font and above the mean upper-case (6.9) and
# lower-case (5.6) letter; 8 px is the label's padding. A box takes 8 px off its width, a split or row 8 px between
# its columns. tests/addon/blender/addon_scene.py holds every line of the panel to this (the recording-layout test).
REGION_WIDTH = 303   # px: the default Properties editor's main region at UI scale 1
PANEL_INSET = 31     # px: the region's width less the panel's layout width (303 - 272)
CHAR_PX = 7          # px per character (see above)
LABEL_PAD = 8        # px of a label's padding
BOX_INSET = 8        # px a box takes off its layout's width
GAP = 8              # px between a split's or a row's columns
LIST_INSET = 48      # px a UI list's items lose to its side buttons (+/-), scroll bar and frame
ICON_PX = 20         # px an icon takes before a label's text
NAME_FACTOR = 0.78   # the list row's share for the name; the rest is the percentage


def chars(width_px, icon=False):
    """How many characters a label fits in a cell of ``width_px`` (at UI scale 1)."""
    return int((width_px - LABEL_PAD - (ICON_PX if icon else 0)) // CHAR_PX)


def layout_width(context):
    """The panel layout's width in px at UI scale 1: the region's own width where a window draws it."""
    region = getattr(context, "region", None)
    scale = getattr(getattr(getattr(context, "preferences", None), "system", None), "ui_scale", 1.0) or 1.0
    width = getattr(region, "width", 0) / scale if region is not None else 0
    return max(width or REGION_WIDTH, REGION_WIDTH) - PANEL_INSET


def wrap(text, n):
    """``text`` cut at spaces into lines of at most ``n`` characters; a longer word (a path) is cut into pieces."""
    lines, line = [], ""
    for word in text.split():
        pieces = [word[i:i + n] for i in range(0, len(word), n)]
        for piece in pieces:
            if line and len(line) + 1 + len(piece) > n:
                lines.append(line)
                line = piece
            else:
                line = f"{line} {piece}" if line else piece
    if line:
        lines.append(line)
    return lines or [""]


def wrapped(layout, text, width_px, icon="NONE"):
    """``text`` as labels that each fit ``width_px``; the first line carries the icon."""
    col = layout.column(align=True)
    first = chars(width_px, icon=icon != "NONE")
    lines = wrap(text, first)
    rest = wrap(" ".join(lines[1:]), chars(width_px)) if len(lines) > 1 else []
    col.label(text=lines[0], icon=icon)
    for ln in rest:
        col.label(text=ln)
    return col


def fit(text, n):
    """``text`` if it has at most ``n`` characters; else without a parenthesised variant ("honey (26 degC)" is
    "honey", the hint says the rest), else cut with "…"."""
    if len(text) <= n:
        return text
    base = text.split(" (")[0]
    return base if len(base) <= n else base[:n - 1] + "…"


def list_name_chars(width_px):
    """Characters for a constituent's name in the list's row of a box of ``width_px``."""
    item = width_px - BOX_INSET - LIST_INSET
    return chars(NAME_FACTOR * (item - GAP), icon=True)


class SAUCEPAN_UL_constituents(bpy.types.UIList):
    """A constituent per row: its colour, its preset's name and its share of the mixture's mass."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        total = sum(c.weight for c in data.constituents) or 1.0
        split = layout.split(factor=NAME_FACTOR)
        name = fit(mixture.constituent_name(item), list_name_chars(layout_width(context)))
        swatch = mixture.swatch(mixture.constituent_color(item))
        if swatch:
            split.label(text=name, icon_value=swatch)
        else:
            split.label(text=name, icon="MATERIAL" if not item.custom else "EXPERIMENTAL")
        split.label(text=f"{100 * item.weight / total:.0f} %")


def _locked(domain):
    return domain is not None and ops.has_bake(domain)


#: The read-out's rows: (label with its unit, key of mixture.readout's result). Units as in docs/addon.md.
READOUT_ROWS = (
    ("h [-]", "h"),
    ("η [Pa·s^h]", "eta"),
    ("σY [Pa]", "sigma_y"),
    ("ρ [kg/m³]", "density"),
    ("γ [N/m]", "surface_tension"),
    ("Viscosity at 10/s [Pa·s]", "viscosity"),
)
READOUT_FACTOR = 0.7  # the label column's share of a read-out row


def _readout(layout, r, width_px):
    col = layout.column(align=True)
    names = {"nonlinear": "nonlinear (paper)", "linear": "linear"}
    col.label(text=f"Blend: {names.get(r['model'], r['model'])}")
    if r.get("temperature_c") is not None:  # the Domain's Temperature on: the read-out is at the sauce's
        row = col.split(factor=READOUT_FACTOR)
        row.label(text="At [°C]")
        row.label(text=f"{r['temperature_c']:.4g}")
        hint = col.row()
        hint.active = False
        moved = ", ".join(r["shifted"])
        hint.label(text=fit(f"by temperature law: {moved}" if moved else "no temperature law: as measured",
                            chars(width_px)))
    for text, key in READOUT_ROWS:
        row = col.split(factor=READOUT_FACTOR)
        row.label(text=text)
        row.label(text=f"{r[key]:.4g}")


def _plot(layout, obj, r):
    img = bpy.data.images.get(f"Saucepan flow {obj.name}")  # drawn by the sliders' update (draw() must not write)
    if img is None or img.preview is None:
        return
    layout.label(text="Flow curves, 1-200 /s, log-log")
    layout.template_icon(icon_value=img.preview.icon_id, scale=8)
    legend = layout.column(align=True)
    for m in r["materials"]:
        legend.label(text=fit(m.name, 30), icon_value=mixture.swatch(mixture.plot_color(m)))
    legend.label(text="the mixture", icon_value=mixture.swatch(mixture.BLEND_COLOR))


def _mixture_editor(layout, context, obj, locked):
    s = obj.saucepan
    width = layout_width(context)
    inner = width - BOX_INSET
    box = layout.box()
    box.label(text="Mixture (by mass)")
    col = box.column()
    col.enabled = not locked
    row = col.row()
    row.template_list("SAUCEPAN_UL_constituents", "", s, "constituents", s, "active_constituent", rows=3)
    side = row.column(align=True)
    side.menu("SAUCEPAN_MT_constituent_add", text="", icon="ADD")
    side.operator("saucepan.constituent_remove", text="", icon="REMOVE")
    if 0 <= s.active_constituent < len(s.constituents):
        c = s.constituents[s.active_constituent]
        sub = col.column(align=True)
        sub.label(text=fit(mixture.constituent_name(c), chars(inner, icon=True)),
                  icon_value=mixture.swatch(mixture.constituent_color(c)))
        hint = sub.row()
        hint.active = False  # greyed: a hint, not a setting
        hint.label(text=fit(mixture.constituent_hint(c), chars(inner)))
        sub.prop(c, "weight", slider=True)
        if c.custom:
            sub.prop(c, "label", text="Label")
            sub.prop(c, "h", text="h [-]")
            sub.prop(c, "eta", text="η [Pa·s^h]")
            sub.prop(c, "sigma_y", text="σY [Pa]")
            sub.prop(c, "density", text="ρ [kg/m³]")
            sub.prop(c, "color")
            sub.prop(c, "look")
    blending = mixture.domain_blending(context)
    r = mixture.readout(obj, blending, mixture.domain_temperature(context, obj))
    if "error" in r:
        wrapped(box, r["error"], inner, icon="ERROR")
        return
    _readout(box, r, inner)
    _plot(box, obj, r)


class SAUCEPAN_MT_constituent_add(bpy.types.Menu):
    """The preset picker: every preset under its group (sweet, savoury, condiments) with its colour, a search of
    them all, and a custom constituent of measured parameters."""

    bl_idname = "SAUCEPAN_MT_constituent_add"
    bl_label = "Add Constituent"

    def draw(self, context):
        layout = self.layout
        err = paths.ensure_importable()
        if err:
            layout.label(text=err, icon="ERROR")
            return
        layout.operator_context = "INVOKE_DEFAULT"
        layout.operator("saucepan.constituent_add", text="Search Presets…", icon="VIEWZOOM").search = True
        try:
            groups = mixture.grouped()
        except user_errors() as e:  # a broken preset file of the user's: the menu says which
            layout.label(text=f"presets unavailable: {e}", icon="ERROR")
            return
        layout.operator_context = "EXEC_DEFAULT"
        row = layout.row()
        for heading, ms in groups:
            col = row.column()
            col.label(text=heading)
            for m in ms:
                col.operator("saucepan.constituent_add", text=m.name, icon_value=mixture.swatch(m.color)).preset = \
                    m.label
        layout.separator()
        layout.operator("saucepan.constituent_add", text="Custom: measured parameters",
                        icon="EXPERIMENTAL").preset = "__custom__"


class SAUCEPAN_PT_physics(bpy.types.Panel):
    bl_label = "Saucepan"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "physics"

    @classmethod
    def poll(cls, context):
        return context.object is not None

    def draw(self, context):
        layout = self.layout
        obj = context.object
        s = obj.saucepan
        err = paths.ensure_importable()
        if err:
            wrapped(layout, err, layout_width(context), icon="ERROR")
            return
        try:
            domain = export.find_domain(context)
        except export.ExportError:
            domain = None
        locked = _locked(domain)
        row = layout.row()
        row.enabled = not locked
        row.prop(s, "type")
        if s.type == "DOMAIN":
            col = layout.column()
            col.enabled = not locked
            col.prop(s, "cell_size")
            col.prop(s, "use_scene_frames")
            if not s.use_scene_frames:
                r = col.row(align=True)
                r.prop(s, "frame_start")
                r.prop(s, "frame_end")
            col.prop(s, "blending")
            col.prop(s, "moduli_scale")
            col.prop(s, "integrator")
            col.prop(s, "surface_tension")
            col.prop(s, "use_temperature")
            if s.use_temperature:
                col.prop(s, "air_temperature")
                col.prop(s, "air_heat_transfer")
            col.prop(s, "voxel_size")
            col.prop(s, "smoothing_radius")
            col.prop(s, "checkpoint_every")
            if s.use_temperature:
                col.prop(s, "preview_color")
            layout.prop(s, "cache_dir")
            job = ops.JOBS.get(obj.name)
            row = layout.row(align=True)
            if job is not None and job.running:
                row.label(text="Baking")
                row.operator("saucepan.cancel", icon="CANCEL")
                col = layout.column(align=True)
                for line in job_mod.progress_lines(job):  # frame, ETA, substeps/s, particles
                    col.label(text=line)
            else:
                row.operator("saucepan.bake", icon="PHYSICS")
                row.operator("saucepan.bake", text="Resume", icon="PLAY").resume = True
                row = layout.row(align=True)
                row.operator("saucepan.free_bake", icon="TRASH")
                row.operator("saucepan.import_cache", icon="IMPORT")
                if job is not None and job.error:
                    wrapped(layout, job.error, layout_width(context), icon="ERROR")
            if locked:
                folder = os.path.basename(export.cache_dir(obj).rstrip(os.sep))
                wrapped(layout, f"Baked in {folder}: Free Bake to change the settings", layout_width(context),
                        icon="LOCKED")
        elif s.type in ("SAUCE", "EMITTER"):
            if s.type == "EMITTER":
                col = layout.column()
                col.enabled = not locked
                col.prop(s, "speed")
                r = col.row(align=True)
                r.prop(s, "emit_start")
                r.prop(s, "emit_end")
            if mixture.domain_temperature(context, obj) is not None:
                col = layout.column()
                col.enabled = not locked
                col.prop(s, "temperature")
            _mixture_editor(layout, context, obj, locked)
        elif s.type == "COLLIDER":
            col = layout.column()
            col.enabled = not locked
            col.prop(s, "boundary")
            col.prop(s, "friction")
            col.prop(s, "wetting")
            if s.wetting == "neutral":
                r = col.row()
                r.prop(s, "use_contact_angle")
                sub = r.row()
                sub.enabled = s.use_contact_angle
                sub.prop(s, "contact_angle", text="")
            if mixture.domain_temperature(context, obj) is not None:
                col.prop(s, "hold_temperature")
                if s.hold_temperature:
                    col.prop(s, "temperature")
                    col.prop(s, "heat_transfer")


CLASSES = (SAUCEPAN_UL_constituents, SAUCEPAN_MT_constituent_add, SAUCEPAN_PT_physics)

register, _unregister = bpy.utils.register_classes_factory(CLASSES)


def unregister():
    _unregister()
    mixture.release_icons()
