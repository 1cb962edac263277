"""Saucepan for Blender: measured Herschel-Bulkley sauces, mixed with the nonlinear model of "Mixing Sauces"
(Nagasawa et al. 2019), baked to OpenVDB by the saucepan package in a separate process.

The add-on is thin: it turns Blender objects into a scene file (export.py) and runs the same ``saucepan bake`` as
the command line (job.py, ops.py), then loads the frames (importer.py). It installs as a legacy add-on (bl_info,
Blender 3.4+) or as a Blender 4.2+ extension (blender_manifest.toml); every import is relative.
"""

bl_info = {
    "name": "Saucepan",
    "author": "Saucepan developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Physics > Saucepan",
    "description": "Sauce simulation: measured sauces, nonlinear mixing, OpenVDB bakes",
    "category": "Physics",
}

from . import paths  # noqa: E402

paths.ensure_importable()

from . import importer, ops, props, ui  # noqa: E402

_MODULES = (props, ops, ui, importer)


def register():
    for m in _MODULES:
        m.register()


def unregister():
    for m in reversed(_MODULES):
        m.unregister()
