"""Properties > Physics > Saucepan: the object's type and its settings, the mixture editor (constituents with
sliders shown as normalised percentages, the live blended read-out and flow curves), and Bake / Resume / Free Bake.
Settings that shape a bake are locked while one exists, as Blender's own caches are."""

import os

import bpy

from . import export, mixture, ops, paths


class SAUCEPAN_UL_constituents(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0):
        total = sum(c.weight for c in data.constituents) or 1.0
        row = layout.row(align=True)
        row.label(text=item.label or "?", icon="MATERIAL" if not item.custom else "EXPERIMENTAL")
        row.prop(item, "weight", text="", slider=True)
        row.label(text=f"{100 * item.weight / total:.1f} %")


def _locked(domain):
    return domain is not None and ops.has_bake(domain)


def _mixture_editor(layout, context, obj, locked):
    s = obj.saucepan
    box = layout.box()
    box.label(text="Mixture (mass)")
    col = box.column()
    col.enabled = not locked
    row = col.row()
    row.template_list("SAUCEPAN_UL_constituents", "", s, "constituents", s, "active_constituent", rows=3)
    side = row.column(align=True)
    side.operator("saucepan.constituent_add", text="", icon="ADD")
    side.operator("saucepan.constituent_remove", text="", icon="REMOVE")
    if 0 <= s.active_constituent < len(s.constituents):
        c = s.constituents[s.active_constituent]
        sub = col.column(align=True)
        sub.prop(c, "weight", slider=True)
        if c.custom:
            sub.prop(c, "label", text="Label")
            sub.prop(c, "h")
            sub.prop(c, "eta", text="η [Pa s^h]")
            sub.prop(c, "sigma_y", text="σY [Pa]")
            sub.prop(c, "density", text="Density [kg/m³]")
            sub.prop(c, "color")
    blending = mixture.domain_blending(context)
    r = mixture.readout(obj, blending)
    out = box.column(align=True)
    if "error" in r:
        out.label(text=r["error"], icon="ERROR")
        return
    out.label(text=f"{r['model']} blend: h = {r['h']:.4g}, η = {r['eta']:.4g} Pa s^h")
    out.label(text=f"σY = {r['sigma_y']:.4g} Pa, density = {r['density']:.4g} kg/m³")
    img = bpy.data.images.get(f"Saucepan flow {obj.name}")  # drawn by the sliders' update (draw() must not write)
    if img is not None and img.preview is not None:
        box.label(text="flow curves: constituents and blend (white), 1-200 /s, log-log")
        box.template_icon(icon_value=img.preview.icon_id, scale=8)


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
            layout.label(text=err, icon="ERROR")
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
            col.prop(s, "voxel_size")
            col.prop(s, "smoothing_radius")
            col.prop(s, "checkpoint_every")
            layout.prop(s, "cache_dir")
            job = ops.JOBS.get(obj.name)
            row = layout.row(align=True)
            if job is not None and job.running:
                row.label(text=f"Baking frame {job.frame} ({job.done}/{job.total})")
                row.operator("saucepan.cancel", icon="CANCEL")
            else:
                row.operator("saucepan.bake", icon="PHYSICS")
                row.operator("saucepan.bake", text="Resume", icon="PLAY").resume = True
                row.operator("saucepan.free_bake", icon="TRASH")
                layout.operator("saucepan.import_cache", icon="IMPORT")
                if job is not None and job.error:
                    layout.label(text=job.error, icon="ERROR")
            if locked:
                layout.label(text=f"Baked in {os.path.basename(export.cache_dir(obj).rstrip(os.sep))}: "
                                  "Free Bake to change settings", icon="LOCKED")
        elif s.type in ("SAUCE", "EMITTER"):
            if s.type == "EMITTER":
                col = layout.column()
                col.enabled = not locked
                col.prop(s, "speed")
                r = col.row(align=True)
                r.prop(s, "emit_start")
                r.prop(s, "emit_end")
            _mixture_editor(layout, context, obj, locked)
        elif s.type == "COLLIDER":
            col = layout.column()
            col.enabled = not locked
            col.prop(s, "boundary")
            col.prop(s, "friction")


CLASSES = (SAUCEPAN_UL_constituents, SAUCEPAN_PT_physics)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
