# The add-on's preferences (where elum is, the live link's address and token) and the
# per-scene settings the panel shows (the reference, the tweaks `elum rig` has, the
# alternatives of the last run, what happened).

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       FloatVectorProperty, IntProperty, StringProperty)


class ElumPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    elum_path: StringProperty(
        name="elum path", subtype="FILE_PATH",
        description="The elum executable. Empty: `elum` on PATH, else ~/.cargo/bin/elum")
    live_host: StringProperty(
        name="Live link address", default="127.0.0.1",
        description="Where the live link listens. Any address but loopback needs a token")
    live_port: IntProperty(
        name="Live link port", default=7879, min=0, max=65535,
        description="The live link's TCP port (elum studio's is 7878; 0 picks a free one)")
    live_token: StringProperty(
        name="Live link token", subtype="PASSWORD",
        description="When set, a document's first line must be `token: TOKEN` "
                    "(elum analyze --send ADDR --token TOKEN); 1-256 of A-Z a-z 0-9 - . _ ~")

    def draw(self, context):
        from . import elum_cli
        layout = self.layout
        layout.prop(self, "elum_path")
        try:
            layout.label(text=f"Using {elum_cli.find_elum(self.elum_path)}", icon="CHECKMARK")
        except elum_cli.ElumError as e:
            layout.label(text=str(e), icon="ERROR")
        col = layout.column(heading="Live link")
        col.prop(self, "live_host")
        col.prop(self, "live_port")
        col.prop(self, "live_token")


class ElumAlternative(bpy.types.PropertyGroup):
    rank: IntProperty()
    score: FloatProperty()
    setup: StringProperty()
    key_fill_ratio: FloatProperty()


def _colour(name, default):
    return FloatVectorProperty(name=name, subtype="COLOR_GAMMA", size=3, min=0.0, max=1.0,
                               default=default, description=f"The {name.lower()} (sRGB), "
                               f"as elum rig's --{name.lower().replace(' ', '-')}")


class ElumSettings(bpy.types.PropertyGroup):
    reference: StringProperty(
        name="Reference", subtype="FILE_PATH",
        description="A reference still or clip (or a light XML/JSON from elum analyze)")
    setup: EnumProperty(
        name="Setup", default="ANALYSED",
        items=[("ANALYSED", "As analysed", "The setup the analysis chose"),
               ("THREE_POINT", "Three-point", "--setup three-point"),
               ("CROSS_KEYS", "Cross keys", "--setup cross-keys")])
    use_key_fill_ratio: BoolProperty(name="Key/fill ratio", description="--key-fill-ratio")
    key_fill_ratio: FloatProperty(name="Ratio", default=2.0, min=0.5, max=16.0,
                                  description="The fill's illuminance is the key's divided by it")
    use_theta: BoolProperty(name="θ", description="--theta")
    theta: FloatProperty(name="θ (degrees)", default=135.0, min=-360.0, max=360.0,
                         description="Light direction, counter-clockwise from the image's right; "
                                     "for a clip a shift added to every analysis")
    use_beta: BoolProperty(name="β", description="--beta")
    beta: FloatProperty(name="β", default=0.5, min=-2.0, max=2.0,
                        description="0 frontal, 1 from the side θ names (a still: -1 to 1); "
                                    "for a clip a shift (-2 to 2)")
    use_key_colour: BoolProperty(name="Key colour", description="--key-colour")
    key_colour: _colour("Key colour", (1.0, 0.85, 0.7))
    use_fill_colour: BoolProperty(name="Fill colour", description="--fill-colour")
    fill_colour: _colour("Fill colour", (0.7, 0.8, 1.0))
    use_back_colour: BoolProperty(name="Back colour", description="--back-colour")
    back_colour: _colour("Back colour", (1.0, 1.0, 1.0))
    use_light_size: BoolProperty(name="Light size", description="--light-size")
    light_size: FloatProperty(name="Light size (degrees)", default=20.0, min=0.0, max=41.0,
                              description="The rig's lights as disk area lights this many "
                                          "degrees wide seen from the character: soft shadows "
                                          "(0: points)")
    alternatives: IntProperty(
        name="Alternatives", default=1, min=1, max=10,
        description="How many ranked rigs elum makes for a still (--alternatives)")
    fit_scene_lights: BoolProperty(
        name="Fit my lights", default=False,
        description="Ask elum to fit the scene's own lights (--scene-lights fit, when this elum "
                    "has it) and scale them by the one factor it reports; Clear rig puts them back")

    # What the last run left.
    alternative_list: CollectionProperty(type=ElumAlternative)
    alternative_index: IntProperty(default=0)
    last_run_dir: StringProperty(options={"HIDDEN"})
    last_reference: StringProperty(options={"HIDDEN"})
    status: StringProperty(options={"HIDDEN"})
    last_error: StringProperty(options={"HIDDEN"})
    scaled_lights: StringProperty(options={"HIDDEN"})
    live_applied: StringProperty(options={"HIDDEN"})


classes = (ElumPreferences, ElumAlternative, ElumSettings)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.elumination = bpy.props.PointerProperty(type=ElumSettings)


def unregister():
    del bpy.types.Scene.elumination
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
