# The panel: 3-D view > sidebar (N) > tab "Elumination".

import bpy

from . import elum_cli, live, operators, rig_build, run


class ElumPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Elumination"


class VIEW3D_PT_elumination(ElumPanel, bpy.types.Panel):
    bl_label = "Elumination"

    def draw(self, context):
        layout = self.layout
        s = context.scene.elumination
        try:
            run.elum_path(context)
        except elum_cli.ElumError as e:
            box = layout.box()
            box.alert = True
            for i, part in enumerate(str(e).split("; ")):
                box.label(text=part, icon="ERROR" if i == 0 else "BLANK1")
        layout.prop(s, "reference", text="")
        row = layout.row(align=True)
        row.scale_y = 1.4
        row.operator("elumination.light_from_reference", icon="LIGHT_SPOT")
        row = layout.row(align=True)
        row.operator("elumination.clear_rig", icon="X")
        if operators._busy is not None or s.status:
            layout.label(text=s.status, icon="TIME" if operators._busy else "INFO")
        if s.last_error:
            box = layout.box()
            box.alert = True
            box.label(text=s.last_error, icon="ERROR")
        lights = rig_build.rig_objects(context.scene)
        if lights:
            col = layout.column(align=True)
            for o in lights:
                unit = "cd" if o.get("elumination_gltf_unit") == "cd" else "lx"
                col.label(text=f"{o.name}: {o.data.type.lower()} {o.data.energy:.0f} W "
                               f"({o.get('elumination_gltf_intensity', 0):.0f} {unit})",
                          icon="LIGHT")


class VIEW3D_PT_elumination_tweaks(ElumPanel, bpy.types.Panel):
    bl_label = "Tweaks"
    bl_parent_id = "VIEW3D_PT_elumination"

    def draw(self, context):
        layout = self.layout
        s = context.scene.elumination
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "setup")
        for use, value in (("use_key_fill_ratio", "key_fill_ratio"), ("use_theta", "theta"),
                           ("use_beta", "beta"), ("use_key_colour", "key_colour"),
                           ("use_fill_colour", "fill_colour"), ("use_back_colour", "back_colour"),
                           ("use_light_size", "light_size")):
            row = layout.row(heading=s.bl_rna.properties[use].name)
            row.prop(s, use, text="")
            sub = row.row()
            sub.active = getattr(s, use)
            sub.prop(s, value, text="")
        layout.prop(s, "fit_scene_lights")


class VIEW3D_PT_elumination_alternatives(ElumPanel, bpy.types.Panel):
    bl_label = "Alternatives"
    bl_parent_id = "VIEW3D_PT_elumination"

    def draw(self, context):
        layout = self.layout
        s = context.scene.elumination
        layout.prop(s, "alternatives", text="Rigs to make (stills)")
        col = layout.column(align=True)
        for i, a in enumerate(s.alternative_list):
            setup = "three-point" if a.setup == "ThreePoint" else "cross keys" if a.setup == "CrossKeys" else a.setup
            ratio = f" {a.key_fill_ratio:.2f}:1" if a.setup == "ThreePoint" and a.key_fill_ratio else ""
            op = col.operator("elumination.use_alternative", text=f"#{a.rank} {setup}{ratio}",
                              depress=i == s.alternative_index,
                              icon="RADIOBUT_ON" if i == s.alternative_index else "RADIOBUT_OFF")
            op.rank = a.rank


class VIEW3D_PT_elumination_live(ElumPanel, bpy.types.Panel):
    bl_label = "Live link"
    bl_parent_id = "VIEW3D_PT_elumination"

    def draw(self, context):
        layout = self.layout
        s = context.scene.elumination
        running = live.link is not None and live.link.running
        row = layout.row()
        op = row.operator("elumination.live_link", text="Live link: on" if running else "Live link: off",
                          icon="LINKED" if running else "UNLINKED", depress=running)
        op.action = "STOP" if running else "START"
        prefs = run.preferences(context)
        if running:
            h, p = live.link.address
            layout.label(text=f"tcp://{h}:{p}" + ("  (token)" if live.link.token else ""))
        elif prefs is not None:
            layout.label(text=f"tcp://{prefs.live_host}:{prefs.live_port}")
        a = live.pending()
        if a is not None:
            box = layout.box()
            box.label(text="New lighting arrived", icon="IMPORT")
            box.label(text=a.summary)
            box.label(text=f"from {a.peer}")
            box.operator("elumination.live_link", text="Apply", icon="CHECKMARK").action = "APPLY"
        elif s.live_applied:
            layout.label(text=f"Applied: {s.live_applied}")


classes = (VIEW3D_PT_elumination, VIEW3D_PT_elumination_tweaks,
           VIEW3D_PT_elumination_alternatives, VIEW3D_PT_elumination_live)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
