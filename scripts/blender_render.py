# Render glTF files with Blender (headless Cycles) as a user would see them after importing
# them with the glTF importer's default settings, and write a mask of one object.
#
#   blender -b --factory-startup --python scripts/blender_render.py -- JOBS.json
#
# JOBS.json is a list of jobs:
#   {"input": "lit.glb", "camera": "cam_main", "character": "char_monkey",
#    "width": 320, "height": 180, "samples": 16,
#    "png": "out.png",        # the picture: default view transform (Filmic), sRGB PNG
#    "exr": "out.exr",        # the same render, scene-linear OpenEXR (no view transform)
#    "mask": "mask.png",      # alpha = where `character` (and its children) is visible
#    "direct_only": false}    # true: direct light only (max_bounces 0) and hard shadows
#                             # (every light's shadow_soft_size 0), for the renderer
#                             # cross-check; "png" and "mask" may then be left out
# Each job starts from an empty scene. Cycles on the CPU, default light paths and exposure
# 0; Debian's Blender 3.4 has no OpenImageDenoise, so denoising is off. Used by the test
# suite (tests/suite/rig/blender.rs) to check the rig's exposure in Blender.
import json
import sys

import numpy

numpy.bool = bool  # Debian's numpy removed np.bool, which the bundled glTF add-on uses

import bpy  # noqa: E402

jobs = json.load(open(sys.argv[sys.argv.index("--") + 1]))


def descends_from(obj, name):
    while obj is not None:
        if obj.name == name:
            return True
        obj = obj.parent
    return False


for job in jobs:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=job["input"])
    scene = bpy.context.scene
    cameras = [o for o in scene.objects if o.type == "CAMERA"]
    wanted = [o for o in cameras if o.name == job.get("camera")]
    if not (wanted or cameras):
        raise SystemExit(f"{job['input']}: no camera")
    scene.camera = (wanted or cameras)[0]
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = job.get("samples", 16)
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.resolution_x = job.get("width", 320)
    scene.render.resolution_y = job.get("height", 180)
    scene.render.resolution_percentage = 100
    scene.render.threads_mode = "AUTO"
    if job.get("direct_only"):
        scene.cycles.max_bounces = 0
        for light in bpy.data.lights:
            light.shadow_soft_size = 0.0

    # The picture, scene-linear.
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = job["exr"]
    bpy.ops.render.render(write_still=True)
    if "png" not in job:
        continue
    # The same render through the default view transform, as an 8-bit sRGB PNG.
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    bpy.data.images["Render Result"].save_render(job["png"], scene=scene)

    if "mask" not in job:
        continue
    # The mask: everything but the character held out, on a transparent film.
    character = job["character"]
    found = False
    for o in scene.objects:
        if o.type == "MESH":
            mine = descends_from(o, character)
            found = found or mine
            o.is_holdout = not mine
    if not found:
        raise SystemExit(f"{job['input']}: no mesh object named {character}")
    scene.render.film_transparent = True
    scene.cycles.samples = 4
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = job["mask"]
    bpy.ops.render.render(write_still=True)
