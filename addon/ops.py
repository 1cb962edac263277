"""Operators: Bake (Resume is Bake with resume=True), Free Bake, Cancel, Import, and the mixture editor's Add and
Remove. A bake runs in its own process (job.py). In the UI a modal timer follows it (progress in the panel and the
status bar, Esc cancels); in background mode (blender -b) it runs to the end before the operator returns. Either
way each frame, as it is written, shows in the viewport as a light preview of its particles (preview.py), which the
import at the end replaces."""

import os
import time

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from . import export, importer, mixture, paths, preview
from .errors import user_errors
from .job import BakeJob, progress_lines, ui_message

JOBS = {}  # domain name -> BakeJob


def _prefs(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def has_bake(domain):
    try:
        return os.path.isfile(os.path.join(export.cache_dir(domain), "bake.json"))
    except export.ExportError:
        return False


def _domain(op, context):
    """The domain to act on, once saucepan imports; None (reported) otherwise."""
    err = paths.ensure_importable()
    if err:
        op.report({"ERROR"}, err)
        return None
    try:
        return export.find_domain(context)
    except export.ExportError as e:
        op.report({"ERROR"}, str(e))
        return None


def _on_domain(op, context, action, what, errors=()):
    """An operator's work on the domain: ``action(domain)`` returns None when done, or a refusal to report as it
    is; a user's error (a setting, a file, ``errors``) is reported after ``what``. Either cancels."""
    domain = _domain(op, context)
    if domain is None:
        return {"CANCELLED"}
    try:
        refusal = action(domain)
    except (export.ExportError, *errors, *user_errors()) as e:
        op.report({"ERROR"}, f"{what}: {e}")
        return {"CANCELLED"}
    if refusal:
        op.report({"ERROR"}, refusal)
        return {"CANCELLED"}
    return {"FINISHED"}


def _start(op, context, resume):
    err = paths.ensure_importable()
    if err:
        op.report({"ERROR"}, err)
        return None, None
    try:
        domain = export.find_domain(context)
        scene_path = export.write_scene(context, domain)
    except (export.ExportError, *user_errors()) as e:  # a setting, an unknown preset, an unwritable folder
        op.report({"ERROR"}, ui_message(str(e)))
        return None, None
    if domain.name in JOBS and JOBS[domain.name].running:
        op.report({"ERROR"}, f"{domain.name}: a bake is running; cancel it first")
        return None, None
    python, python_path = paths.bake_interpreter(_prefs(context))
    job = BakeJob(python, scene_path, export.cache_dir(domain), resume=resume, python_path=python_path)
    JOBS[domain.name] = job.start()
    if job.error:
        op.report({"ERROR"}, job.error)
        return None, None
    return domain, job


def status_text(job):
    """The status bar during a bake: the frame, the count, the bake's own estimate of the time left (from its recent
    frames' rate), its substeps per second and particles."""
    return "Saucepan: " + ", ".join(progress_lines(job)) + "; Esc cancels"


def _preview(context, domain, job, shown):
    """Show the bake's latest written frame in the viewport (preview.py), once per frame; returns the frame shown."""
    frame = job.frame
    if domain is None or frame is None or frame == shown:
        return shown
    try:
        if preview.show(context, domain, export.cache_dir(domain), frame) is not None:
            return frame
    except (export.ExportError, *user_errors()) as e:  # a frame being written, a damaged file: the next one shows
        print(f"saucepan: preview of frame {frame}: {e}")
    return shown


def _wait(context, domain, job):
    """Background mode: follow the bake to its end, with the preview of each written frame."""
    shown = None
    while job.running:
        time.sleep(0.1)
        shown = _preview(context, domain, job, shown)
    job.wait()
    _preview(context, domain, job, shown)  # the last frame's events may arrive as the process ends


def _finish(op, context, domain, job):
    rc = job.wait()
    wm = context.window_manager
    if hasattr(wm, "progress_end") and not bpy.app.background:
        wm.progress_end()
    if context.workspace is not None and not bpy.app.background:
        context.workspace.status_text_set(None)
    out = export.cache_dir(domain)
    if os.path.isfile(os.path.join(out, "bake.json")):
        try:
            importer.import_cache(context, domain, out)
        except (importer.CacheError, *user_errors()) as e:
            op.report({"WARNING"}, f"Saucepan: the frames are baked, but loading them failed: {e}")
    if rc == 0:
        op.report({"INFO"}, f"Saucepan: baked into {out}")
        return {"FINISHED"}
    if rc == 130 or job.cancelled:
        op.report({"WARNING"}, f"Saucepan: {job.error or 'cancelled'}")
        return {"CANCELLED"}
    op.report({"ERROR"}, f"Saucepan: {job.error}")
    return {"CANCELLED"}


class SAUCEPAN_OT_bake(bpy.types.Operator):
    """Write the scene file and bake it in a separate process (Esc cancels; finished frames are kept)"""

    bl_idname = "saucepan.bake"
    bl_label = "Bake"
    resume: BoolProperty(name="Resume", default=False, options={"SKIP_SAVE"})

    _timer = None
    _domain = None
    _job = None
    _shown = None  # the frame the viewport preview shows

    def execute(self, context):
        domain, job = _start(self, context, self.resume)
        if job is None:
            return {"CANCELLED"}
        if bpy.app.background or context.window is None:
            _wait(context, domain, job)
            return _finish(self, context, domain, job)
        self._domain, self._job, self._shown = domain.name, job, None
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        domain = bpy.data.objects.get(self._domain)
        if event.type == "ESC" or getattr(job, "cancel_requested", False):
            job.cancel()
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        wm = context.window_manager
        wm.progress_update(int(100 * job.progress))
        if context.workspace is not None:
            context.workspace.status_text_set(status_text(job))
        shown = _preview(context, domain, job, self._shown)  # the latest frame's particles, as it is written
        for area in context.screen.areas if context.screen else ():
            if area.type == "PROPERTIES" or (area.type == "VIEW_3D" and shown != self._shown):
                area.tag_redraw()
        self._shown = shown
        if job.running:
            return {"PASS_THROUGH"}
        wm.event_timer_remove(self._timer)
        return _finish(self, context, domain, job)


class SAUCEPAN_OT_cancel(bpy.types.Operator):
    """Stop the running bake; finished frames are kept and Resume continues"""

    bl_idname = "saucepan.cancel"
    bl_label = "Cancel Bake"

    def execute(self, context):
        for job in JOBS.values():
            if job.running:
                job.cancel_requested = True
                job.cancel()
        return {"FINISHED"}


class SAUCEPAN_OT_free_bake(bpy.types.Operator):
    """Delete the bake's frames, checkpoints and manifest (nothing else in the folder)"""

    bl_idname = "saucepan.free_bake"
    bl_label = "Free Bake"

    def execute(self, context):
        def free(domain):
            from saucepan.cache.folder import clear_bake

            if domain.name in JOBS and JOBS[domain.name].running:
                return "a bake is running; cancel it first"
            importer.remove_import(domain)
            out = export.cache_dir(domain)
            if os.path.isdir(out):
                clear_bake(out)
            return None

        return _on_domain(self, context, free, "Free Bake")


class SAUCEPAN_OT_import(bpy.types.Operator):
    """Load the bake as a Volume object, a surface mesh (Volume to Mesh) and a mixture-coloured material"""

    bl_idname = "saucepan.import_cache"
    bl_label = "Import Bake"

    def execute(self, context):
        def load(domain):
            importer.import_cache(context, domain, export.cache_dir(domain))

        return _on_domain(self, context, load, "Saucepan: nothing to import", (importer.CacheError,))


def _preset_items(self, context):
    global _ITEMS  # Blender does not keep dynamic items alive: the last list is held here
    err = paths.ensure_importable()
    if err:
        _ITEMS = [("__error__", err, "")]
        return _ITEMS
    try:
        items = mixture.preset_items()
        _ITEMS = items + [("__custom__", "Custom: measured parameters", "h, η, σY and density yourself",
                           "EXPERIMENTAL", len(items))]
    except user_errors() as e:  # a broken preset file of the user's: the list says which
        _ITEMS = [("__error__", f"presets unavailable: {e}", "")]
    return _ITEMS


_ITEMS = []


class SAUCEPAN_OT_constituent_add(bpy.types.Operator):
    """Add a constituent (search the presets, yours included)"""

    bl_idname = "saucepan.constituent_add"
    bl_label = "Add Constituent"
    bl_property = "preset"
    preset: EnumProperty(name="Preset", items=_preset_items)
    search: BoolProperty(name="Search", description="Pick the preset from a search of them all", default=False,
                         options={"SKIP_SAVE", "HIDDEN"})

    def invoke(self, context, event):
        if not self.search:  # the picker's menu names the preset
            return self.execute(context)
        context.window_manager.invoke_search_popup(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        s = context.object.saucepan
        from saucepan._core import MAX_CONSTITUENTS  # the solver's limit

        if len(s.constituents) >= MAX_CONSTITUENTS:
            self.report({"ERROR"}, f"Mixture: at most {MAX_CONSTITUENTS} constituents")
            return {"CANCELLED"}
        if self.preset == "__error__":
            self.report({"ERROR"}, "Mixture: the presets are unavailable (see the list)")
            return {"CANCELLED"}
        if self.preset == "__custom__":
            c = s.constituents.add()
            c.custom, c.label = True, f"custom{len(s.constituents)}"
        else:
            from saucepan.materials import hex_rgb

            try:
                m = mixture.library().resolve(self.preset)
            except user_errors() as e:  # the preset vanished or its file broke since the list was made
                self.report({"ERROR"}, f"Mixture: {e}")
                return {"CANCELLED"}
            c = s.constituents.add()
            c.label = self.preset
            c.color = hex_rgb(m.color)
        s.active_constituent = len(s.constituents) - 1
        mixture.invalidate(context.object)
        return {"FINISHED"}


class SAUCEPAN_OT_constituent_remove(bpy.types.Operator):
    """Remove the selected constituent"""

    bl_idname = "saucepan.constituent_remove"
    bl_label = "Remove Constituent"
    index: IntProperty(default=-1)

    def execute(self, context):
        s = context.object.saucepan
        i = self.index if self.index >= 0 else s.active_constituent
        if 0 <= i < len(s.constituents):
            s.constituents.remove(i)
            s.active_constituent = max(0, min(s.active_constituent, len(s.constituents) - 1))
            mixture.invalidate(context.object)
        return {"FINISHED"}


CLASSES = (SAUCEPAN_OT_bake, SAUCEPAN_OT_cancel, SAUCEPAN_OT_free_bake, SAUCEPAN_OT_import,
           SAUCEPAN_OT_constituent_add, SAUCEPAN_OT_constituent_remove)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
