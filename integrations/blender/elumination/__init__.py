# Elumination for Blender: light the open scene from a reference still or clip with `elum`,
# and receive lighting over the live link (docs/blender.md).

bl_info = {
    "name": "Elumination",
    "author": "elumination",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Elumination",
    "description": "Light the scene from a reference still or clip with elum; live link",
    "category": "Lighting",
}

if "bpy" in locals():  # reloaded (F3 > Reload Scripts)
    import importlib
    for _m in ("elum_cli", "gltf_io", "live", "rig_build", "run", "props", "operators", "ui"):
        if _m in locals():
            importlib.reload(locals()[_m])

import bpy  # noqa: E402,F401

from . import elum_cli, gltf_io, live, operators, props, rig_build, run, ui  # noqa: E402,F401


def register():
    props.register()
    operators.register()
    ui.register()


def unregister():
    ui.unregister()
    operators.unregister()
    props.unregister()
