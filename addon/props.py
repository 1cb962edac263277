"""The add-on's properties: one Saucepan settings group per object (its type and the settings of that type) and the
mixture's constituents. Units: Blender lengths are scene units (metres times the scene's unit scale); times are
frames; the mixture's weights are masses (shown normalised as percentages)."""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

from . import mixture

TYPES = [
    ("NONE", "None", "Not part of a Saucepan simulation"),
    ("DOMAIN", "Domain", "The simulation box: cell size, frames, blending, cache"),
    ("SAUCE", "Sauce", "The mesh volume is filled with a mixture at the start"),
    ("EMITTER", "Emitter", "A nozzle: a disk or circle mesh that extrudes a mixture along its -Z axis"),
    ("COLLIDER", "Collider", "A static or animated mesh the sauce cannot enter"),
]
BLENDING = [
    ("nonlinear", "Nonlinear (paper)", "The paper's nonlinear blending model, eqs. (28)-(31)"),
    ("linear", "Linear", "Linear blending of h, eta and sigma_Y, eq. (16)"),
    ("labels", "Random labels", "Standard MPM: each particle is one pure constituent"),
]
INTEGRATORS = [  # the scene's solver.integrator (docs/solver.md)
    ("projection", "Projection", "The default: the volumetric stress by a pressure solve on the grid, every shear "
                                 "modulus from the flow curve; the substep follows the shear wave speed (4-5 times "
                                 "fewer substeps)"),
    ("explicit", "Explicit", "The whole stress in the particles' force; the substep follows the bulk wave speed "
                             "(use Moduli Scale 0.1 with it: at 1 it takes 3 times the substeps and locks on "
                             "sticky floors)"),
]
LOOKS = [  # shading.LOOKS has their Principled settings
    ("clear", "Clear", "Translucent, like honey and syrups"),
    ("creamy", "Creamy", "Opaque with subsurface scattering, like mayonnaise"),
    ("glossy", "Glossy", "Opaque and glossy, like ketchup"),
]
BOUNDARY = [
    ("sticky", "Sticky", "No slip: the sauce moves with the collider"),
    ("slip", "Slip", "The sauce slides along the collider"),
    ("separate", "Separate", "The sauce slides and may let go"),
]

WETTING = [  # a collider's wetting (docs/solver.md, "Wetting"): what it is to the surface tension
    ("air", "Air", "The sauce beads on it (about 180 degrees)"),
    ("neutral", "Neutral", "The sauce meets it square (about 90 degrees)"),
    ("wet", "Wet", "The sauce spreads on it (under 90 degrees)"),
]


def _changed(self, context):
    mixture.invalidate(getattr(self, "id_data", None))


class SAUCEPAN_PG_constituent(bpy.types.PropertyGroup):
    label: StringProperty(name="Preset", description="Preset label (saucepan presets list)", update=_changed)
    weight: FloatProperty(name="Weight", description="Mass weight (normalised over the mixture)", default=1.0,
                          min=0.0, soft_max=1.0, precision=3, update=_changed)
    custom: BoolProperty(name="Custom", description="Measured parameters instead of a preset", default=False,
                         update=_changed)
    h: FloatProperty(name="h", description="Flow index h [-]", default=0.5, min=0.01, max=3.0, update=_changed)
    eta: FloatProperty(name="η", description="Consistency eta [Pa s^h]", default=10.0, min=1e-6, update=_changed)
    sigma_y: FloatProperty(name="σY", description="Yield stress sigma_Y [Pa]", default=10.0, min=0.0,
                           update=_changed)
    density: FloatProperty(name="Density", description="Density [kg/m^3]", default=1000.0, min=1.0,
                           update=_changed)
    color: bpy.props.FloatVectorProperty(name="Colour", subtype="COLOR", size=3, min=0, max=1,
                                         default=(0.8, 0.8, 0.8))
    look: EnumProperty(name="Look", items=LOOKS, default="glossy",
                       description="The material a custom constituent gets (a preset's comes from its file)")


class SAUCEPAN_PG_object(bpy.types.PropertyGroup):
    type: EnumProperty(name="Type", items=TYPES, default="NONE")
    # domain
    cell_size: FloatProperty(name="Cell Size", description="Grid cell width dx [scene length units]",
                             default=0.002, min=1e-5, precision=4, step=0.01, subtype="DISTANCE")
    use_scene_frames: BoolProperty(name="Scene Frame Range", default=True)
    frame_start: IntProperty(name="Start", default=1)
    frame_end: IntProperty(name="End", default=50)
    blending: EnumProperty(name="Blending", items=BLENDING, default="nonlinear", update=_changed)
    moduli_scale: FloatProperty(name="Moduli Scale", description="Factor on every bulk and shear modulus [-]",
                                default=1.0, min=1e-4, max=10.0)
    integrator: EnumProperty(name="Integrator", items=INTEGRATORS, default="projection",
                             description="How the solver integrates the sauce's volume change (solver.integrator)")
    surface_tension: BoolProperty(name="Surface Tension", default=False,
                                  description="Apply the sauces' surface tension, the mixture read-out's gamma "
                                              "(solver.surface_tension); off by default, as in Blender's fluids")
    use_temperature: BoolProperty(name="Temperature", default=False, update=_changed,
                                  description="Give the scene temperatures: the air's here, each sauce's and "
                                              "emitter's, a collider's if held at one; sauces with a temperature "
                                              "law flow by theirs (docs/scenes.md, Temperature)")
    air_temperature: FloatProperty(name="Air [°C]", description="The air's temperature [°C], and each sauce's "
                                   "and emitter's default", default=20.0, min=-273.0, max=700.0, update=_changed)
    air_heat_transfer: FloatProperty(name="Air Transfer [W/m²K]", description="Heat transfer coefficient from the "
                                     "sauce's free surface to the air [W/(m² K)]; 0 insulates", default=10.0,
                                     min=0.0, max=1e6)
    preview_color: EnumProperty(name="Preview Colour", items=[
        ("MIXTURE", "Mixture", "The bake's viewport preview coloured by the mixture"),
        ("TEMPERATURE", "Temperature", "Coloured by temperature: blue at the frame's coldest, red at its warmest")],
        default="MIXTURE", description="How the viewport preview of a running bake is coloured")
    cache_dir: StringProperty(name="Cache", subtype="DIR_PATH", default="//saucepan_cache/",
                              description="Bake folder (// is relative to the .blend file)")
    voxel_size: FloatProperty(name="Voxel Size", description="Surface voxel size; 0 is a quarter cell",
                              default=0.0, min=0.0, precision=5, subtype="DISTANCE")
    smoothing_radius: FloatProperty(name="Smoothing", description="Width of the surface's smoothing (the standard "
                                    "deviation of its Gaussian); 0 is 0.6 cells, 1.2 particle spacings",
                                    default=0.0, min=0.0, precision=5, subtype="DISTANCE")
    checkpoint_every: IntProperty(name="Checkpoint Every", description="Frames between solver checkpoints",
                                  default=10, min=1)
    # sauce and emitter
    constituents: CollectionProperty(type=SAUCEPAN_PG_constituent)
    active_constituent: IntProperty(default=0)
    # emitter
    speed: FloatProperty(name="Speed", description="Outflow speed [m/s]", default=0.15, min=1e-4,
                         unit="VELOCITY")
    emit_start: IntProperty(name="Start", description="First frame of emission", default=1)
    emit_end: IntProperty(name="End", description="Frame emission stops", default=25)
    # sauce, emitter and a collider held at a temperature (with the Domain's Temperature on)
    temperature: FloatProperty(name="Temperature [°C]", description="Its temperature [°C] (with the Domain's "
                               "Temperature on)", default=20.0, min=-273.0, max=700.0, update=_changed)
    # collider
    hold_temperature: BoolProperty(name="Held at a Temperature", default=False,
                                   description="The collider keeps its temperature (a cold plate, a warm pan); "
                                               "off: it insulates")
    heat_transfer: FloatProperty(name="Transfer [W/m²K]", description="Heat transfer coefficient to the sauce it "
                                 "touches [W/(m² K)]", default=1000.0, min=0.0, max=1e6)
    boundary: EnumProperty(name="Boundary", items=BOUNDARY, default="sticky")
    friction: FloatProperty(name="Friction", description="Coulomb friction coefficient [-]", default=0.0, min=0.0)
    wetting: EnumProperty(name="Wetting", items=WETTING, default="neutral",
                          description="What the collider is to the sauce's surface tension (with the Domain's "
                                      "Surface Tension on)")
    use_contact_angle: BoolProperty(name="Contact Angle", default=False,
                                    description="With Wetting Neutral: set the angle the sauce meets the collider "
                                                "at; off: the mirrored fraction alone (docs/solver.md, Wetting)")
    contact_angle: FloatProperty(name="Contact Angle [°]", default=90.0, min=20.0, max=160.0,
                                 description="With Wetting Neutral: the angle the sauce's surface meets the collider "
                                             "at, through the sauce, in degrees (90: square; under 90 it spreads, "
                                             "over 90 it beads)")


class SaucepanPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    python: StringProperty(name="Python", subtype="FILE_PATH",
                           description="The Python that has saucepan (empty: the one 'saucepan blender install' "
                                       "recorded)")

    def draw(self, context):
        self.layout.prop(self, "python")


CLASSES = (SAUCEPAN_PG_constituent, SAUCEPAN_PG_object, SaucepanPreferences)


_register, _unregister = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register()
    bpy.types.Object.saucepan = PointerProperty(type=SAUCEPAN_PG_object)


def unregister():
    del bpy.types.Object.saucepan
    _unregister()
