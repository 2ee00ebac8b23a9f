# Ground-truth benchmark for reading the light from one frame (issue 18).
#
#   nice -n 10 blender -b --factory-startup --python generators/blender/light_bench.py -- \
#       [--out fixtures/bench/light] [--scenes brick,wallpaper,plaster] [--frames 0-23] \
#       [--samples 64] [--no-render] [--check-units]
#
# Debian 12's Blender 3.4, Cycles on the CPU. Deterministic: every random choice comes from
# `random.Random(SEED + scene index)`, drawn before anything is rendered, and Cycles' seed is
# fixed, so the same command gives the same truth.json and the same pixels (up to Cycles'
# thread scheduling, which does not change the sampling pattern).
#
# Builds three sets (modelled here, procedural textures) and renders 24 frames of each with
# known lights, 512x384, 64 samples (brick) or 16 (wallpaper, plaster; see SAMPLES), denoising
# off, 4 bounces:
#   brick      V-shaped room corner of red brick, LIGHT wooden plank floor, a wooden shelf with
#              boxes and books, a table with boxes, a saturated blue poster; skin-toned
#              character (albedo 0.80, 0.60, 0.50), head turned 15 degrees to its left.
#   wallpaper  striped wallpaper with a small motif, DARK carpet, a plinth with a green
#              plant-like blob in a pot, stacked boxes, a shelf; grey clay character (0.55),
#              head turned the other way and tilted.
#   plaster    warm plaster with noise and bump, DARK slate tiles, a plinth with a red vase,
#              boxes, a shelf; darker skin (0.45, 0.30, 0.22), head slightly raised.
# Each character: `char_<scene>_head` (generators/blender/head_model.py: a UV sphere of
# 96 x 64 segments, 12,096 triangles, sculpted with Gaussian displacements: nose bridge and
# tip, brow ridge, eye sockets with eyeballs, cheekbones, lips, chin, narrowed jaw, ears),
# `char_<scene>_neck`,
# `char_<scene>_torso` (shoulders, chest, arms) and `char_<scene>_legs`; the camera `cam_main`
# (50 mm lens, 36 mm sensor width) looks at it from about 2.05 m at head height, pitched
# about 3.5 degrees down (aimed 0.12 m below the head centre).
#
# Lights per frame (frame nn = 12 * alpha index + phi index):
#   key    one Cycles area light, DISK, aimed at the head centre, at a distance d drawn in
#          [2.2, 2.8] m from the head centre along L. L is given in camera coordinates
#          (Blender's camera frame: x right, y up, z towards the camera; L points FROM the
#          head centre TOWARDS the light):
#              L = (sin a cos p, sin a sin p, cos a)
#          p (phi) in 0, 30, ..., 330 degrees (0 = from the right of the frame, 90 = from
#          above, counter-clockwise as the viewer sees it), a (alpha) in 45, 75 degrees.
#          World position = head centre + d * (camera rotation @ L).
#   size   hard: 0.05 m disk; soft: 1.2 m disk (12 of each per scene, 6 of each per alpha,
#          seeded shuffle). Angular diameter = 2 atan(size / 2 / d).
#   colour a Planckian radiator at T drawn uniformly in [2700, 8000] K: Planck's law at
#          380..780 nm in 10 nm steps, summed against the CIE 1931 2-degree colour-matching
#          functions (table below), XYZ -> linear sRGB (IEC 61966-2-1 matrix: Rec.709
#          primaries, D65 white), divided by its largest channel. Tint 0 (on the locus).
#   fill   in 12 frames per scene (seeded): a 1.6 m disk at 2.5 m, phi + 180, alpha 60,
#          aimed at the head centre, colour either 5500 K or the key's (seeded, recorded),
#          key/fill ratio from {2, 4, 8} (4 frames each) = E_key / E_fill, the illuminances
#          the two lights deliver at the head centre on a surface facing each light.
#   level  E_key drawn log-uniformly over 3 stops (a factor of 8) centred on
#          LEVEL_LUX * 0.6 / Y(skin albedo): 756 lux (brick), 873 (wallpaper), 1472 (plaster).
#
# Illuminance, as Cycles 3.4 really renders it (measured by --check-units: a white Lambertian
# plane 2 m under a 100 W area light renders E/pi = 1.989 = 100 / 4 / 2^2 / pi): a Cycles area
# light of power P watts and colour c has, on its axis, the radiant intensity P / 4 W/sr (NOT
# P / pi; its radiance is P / (4 A)). Its on-axis irradiance at distance d, exact for a disk
# of radius R, is E_W = P / (4 (R^2 + d^2)) (-> P / (4 d^2) for a small disk). Lux =
# 683 lm/W * E_W * Y(c), Y(c) = 0.2126 r + 0.7152 g + 0.0722 b (the luminance of the colour
# set: a white (1, 1, 1) watt is 683 lm). Powers are set from the lux wanted, so the ratio and
# the lux in truth.json hold for what is rendered. A white diffuse surface at the head centre
# facing the key renders linear E_W / pi (`white_linear_key`). EV100 (incident, C = 250) =
# log2(lux / 2.5).
#
# The floor casts no shadows (Cycles `visible_shadow` off): the lowest keys (phi 270 at alpha
# 45, phi 240..300 at alpha 75) and fills sit under the floor at 2-3 m and still reach the
# subject, like footlights in a pit. Walls
# and props are behind the character, never between a light and the head. Lights are
# invisible to the camera (they are out of the frame anyway; `key_in_view` says so).
#
# `key_unoccluded_fraction` says how much of the key's disk the head's surface point facing it
# sees (ray casts): keys from low below (phi 240-300, alpha 75) are partly hidden by the
# character's own chest and shoulders, so the head gets less than `key_lux_at_subject`, which
# is the unoccluded illuminance.
#
# Output (in --out): <scene>_<nn>.png (8-bit sRGB PNG, view transform Standard, look None,
# exposure 0), <scene>_mask.png (white = the character's objects, flat emission, one sample
# position per pixel: a 0.01-pixel filter; about 10 edge pixels are grey), truth.json (all
# 72 frames; written even with --no-render). The
# subject box is the projected bounding box (pixels, top-left origin, clipped to the frame)
# of the head, neck and the torso's vertices above 0.40 m below the head centre (shoulders
# and upper chest); the head box is the head's alone.
import sys

import numpy

numpy.bool = bool  # Debian's numpy removed np.bool, which the bundled glTF add-on uses

import bpy  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import random  # noqa: E402
import time  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from head_model import make_head  # noqa: E402  (the shared head, also in the default set)

SEED = 1800
WIDTH, HEIGHT = 512, 384
# Cycles samples per pixel per scene. The brick scene was rendered at 64; the machine's load
# that afternoon (2 shared cores, renders under nice, 2-3 minutes a frame at 64) made 64 too
# slow to finish the other two in the session, so they are at 16. `--samples N` overrides all
# three; truth.json records the count each frame was rendered with (`samples`).
SAMPLES = {"brick": 64, "wallpaper": 16, "plaster": 16}
PHIS = [30 * i for i in range(12)]
ALPHAS = [45, 75]
HARD_SIZE, SOFT_SIZE = 0.05, 1.2
FILL_SIZE, FILL_DIST, FILL_ALPHA = 1.6, 2.5, 60
LEVEL_LUX = 800.0  # centre of the key's illuminance range (3 stops) for a skin of luminance 0.6
# Skin albedo per scene (linear); the level range of a scene is scaled by 0.6 / Y(skin), so a
# darker character gets more light and every frame stays reasonably exposed.
SKINS = {"brick": (0.80, 0.60, 0.50), "wallpaper": (0.55, 0.55, 0.55), "plaster": (0.45, 0.30, 0.22)}
LUMENS_PER_WATT = 683.0

# CIE 1931 2-degree standard observer colour-matching functions x, y, z at 380..780 nm,
# 10 nm steps (41 rows). Source: CIE 015:2004 "Colorimetry", Table T.4 (the same values as
# the CIE 1931 2-degree table distributed by the CVRL, cvrl.org, and ISO/CIE 11664-1).
CMF_1931_2DEG = [
    (0.001368, 0.000039, 0.006450), (0.004243, 0.000120, 0.020050),
    (0.014310, 0.000396, 0.067850), (0.043510, 0.001210, 0.207400),
    (0.134380, 0.004000, 0.645600), (0.283900, 0.011600, 1.385600),
    (0.348280, 0.023000, 1.747060), (0.336200, 0.038000, 1.772110),
    (0.290800, 0.060000, 1.669200), (0.195360, 0.090980, 1.287640),
    (0.095640, 0.139020, 0.812950), (0.032010, 0.208020, 0.465180),
    (0.004900, 0.323000, 0.272000), (0.009300, 0.503000, 0.158200),
    (0.063270, 0.710000, 0.078250), (0.165500, 0.862000, 0.042160),
    (0.290400, 0.954000, 0.020300), (0.433450, 0.994950, 0.008750),
    (0.594500, 0.995000, 0.003900), (0.762100, 0.952000, 0.002100),
    (0.916300, 0.870000, 0.001650), (1.026300, 0.757000, 0.001100),
    (1.062200, 0.631000, 0.000800), (1.002600, 0.503000, 0.000340),
    (0.854450, 0.381000, 0.000190), (0.642400, 0.265000, 0.000050),
    (0.447900, 0.175000, 0.000020), (0.283500, 0.107000, 0.000000),
    (0.164900, 0.061000, 0.000000), (0.087400, 0.032000, 0.000000),
    (0.046770, 0.017000, 0.000000), (0.022700, 0.008210, 0.000000),
    (0.011359, 0.004102, 0.000000), (0.005790, 0.002091, 0.000000),
    (0.002899, 0.001047, 0.000000), (0.001440, 0.000520, 0.000000),
    (0.000690, 0.000249, 0.000000), (0.000332, 0.000120, 0.000000),
    (0.000166, 0.000060, 0.000000), (0.000083, 0.000030, 0.000000),
    (0.000042, 0.000015, 0.000000),
]
# XYZ -> linear sRGB (IEC 61966-2-1:1999; Rec.709 primaries, D65 white).
XYZ_TO_SRGB = [
    (3.2406, -1.5372, -0.4986),
    (-0.9689, 1.8758, 0.0415),
    (0.0557, -0.2040, 1.0570),
]


def planck_rgb(kelvin):
    """Linear sRGB of a blackbody at `kelvin`, largest channel 1; also its xy."""
    h, c, k = 6.62607015e-34, 2.99792458e8, 1.380649e-23
    X = Y = Z = 0.0
    for i, (xb, yb, zb) in enumerate(CMF_1931_2DEG):
        lam = (380 + 10 * i) * 1e-9
        m = 2 * h * c * c / lam ** 5 / (math.exp(h * c / (lam * k * kelvin)) - 1.0)
        X += m * xb
        Y += m * yb
        Z += m * zb
    rgb = [max(0.0, r[0] * X + r[1] * Y + r[2] * Z) for r in XYZ_TO_SRGB]
    top = max(rgb)
    return [v / top for v in rgb], (X / (X + Y + Z), Y / (X + Y + Z))


def luminance(rgb):
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]


def disk_irradiance_w(power, size, d):
    """On-axis irradiance (Blender W/m^2) of a Cycles disk area light, white colour."""
    r = size / 2.0
    return power / (4.0 * (r * r + d * d))


def power_for_lux(lux, size, d, rgb):
    r = size / 2.0
    return lux / LUMENS_PER_WATT / luminance(rgb) * 4.0 * (r * r + d * d)


# ---------------------------------------------------------------------------------------
# Arguments
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def arg(name, default):
    if name in argv:
        return argv[argv.index(name) + 1]
    return default


OUT = os.path.abspath(arg("--out", "fixtures/bench/light"))
SCENE_NAMES = ["brick", "wallpaper", "plaster"]
RENDER_SCENES = arg("--scenes", ",".join(SCENE_NAMES)).split(",")
frames_arg = arg("--frames", "0-23")
if "-" in frames_arg:
    lo, hi = frames_arg.split("-")
    RENDER_FRAMES = list(range(int(lo), int(hi) + 1))
else:
    RENDER_FRAMES = [int(f) for f in frames_arg.split(",")]
if "--samples" in argv:
    SAMPLES = {k: int(arg("--samples", 0)) for k in SAMPLES}
NO_RENDER = "--no-render" in argv
os.makedirs(OUT, exist_ok=True)


# ---------------------------------------------------------------------------------------
# Materials
def new_material(name):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    bsdf.inputs["Specular"].default_value = 0.3
    return m, nt, bsdf


def flat(name, rgb, roughness=0.6):
    m, nt, bsdf = new_material(name)
    bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return m


def ramp(nt, fac, stops):
    r = nt.nodes.new("ShaderNodeValToRGB")
    els = r.color_ramp.elements
    els[0].position, els[0].color = stops[0][0], (*stops[0][1], 1.0)
    els[1].position, els[1].color = stops[-1][0], (*stops[-1][1], 1.0)
    for pos, col in stops[1:-1]:
        e = els.new(pos)
        e.color = (*col, 1.0)
    nt.links.new(fac, r.inputs["Fac"])
    return r.outputs["Color"]


def uv_vector(nt, scale=(1.0, 1.0, 1.0)):
    tc = nt.nodes.new("ShaderNodeTexCoord")
    mp = nt.nodes.new("ShaderNodeMapping")
    mp.inputs["Scale"].default_value = scale
    nt.links.new(tc.outputs["UV"], mp.inputs["Vector"])
    return mp.outputs["Vector"]


def noise(nt, vec, scale, detail=4.0, roughness=0.5):
    n = nt.nodes.new("ShaderNodeTexNoise")
    n.inputs["Scale"].default_value = scale
    n.inputs["Detail"].default_value = detail
    n.inputs["Roughness"].default_value = roughness
    nt.links.new(vec, n.inputs["Vector"])
    return n.outputs["Fac"]


def mix(nt, fac, a, b, blend="MIX"):
    m = nt.nodes.new("ShaderNodeMixRGB")
    m.blend_type = blend
    if isinstance(fac, float):
        m.inputs["Fac"].default_value = fac
    else:
        nt.links.new(fac, m.inputs["Fac"])
    for i, v in ((1, a), (2, b)):
        if isinstance(v, tuple):
            m.inputs[i].default_value = (*v, 1.0)
        else:
            nt.links.new(v, m.inputs[i])
    return m.outputs["Color"]


def bump(nt, bsdf, height, strength, distance=0.01):
    b = nt.nodes.new("ShaderNodeBump")
    b.inputs["Strength"].default_value = strength
    b.inputs["Distance"].default_value = distance
    nt.links.new(height, b.inputs["Height"])
    nt.links.new(b.outputs["Normal"], bsdf.inputs["Normal"])


def brick_material(name, c1, c2, mortar, brick_w, row_h, mortar_size, offset=0.5,
                   roughness=0.85, grain=0.15, bump_strength=0.3):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    b = nt.nodes.new("ShaderNodeTexBrick")
    b.offset = offset
    b.inputs["Scale"].default_value = 1.0
    b.inputs["Brick Width"].default_value = brick_w
    b.inputs["Row Height"].default_value = row_h
    b.inputs["Mortar Size"].default_value = mortar_size
    b.inputs["Mortar Smooth"].default_value = 0.2
    b.inputs["Bias"].default_value = 0.0
    b.inputs["Color1"].default_value = (*c1, 1.0)
    b.inputs["Color2"].default_value = (*c2, 1.0)
    b.inputs["Mortar"].default_value = (*mortar, 1.0)
    nt.links.new(vec, b.inputs["Vector"])
    g = noise(nt, vec, 40.0, 2.0, 0.6)
    col = mix(nt, grain, b.outputs["Color"], g, "MULTIPLY")
    col = mix(nt, 0.5, b.outputs["Color"], col)
    nt.links.new(col, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = roughness
    bump(nt, bsdf, b.outputs["Fac"], bump_strength)
    return m


def wood_floor(name):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    planks = nt.nodes.new("ShaderNodeTexBrick")
    planks.offset = 0.37
    planks.inputs["Scale"].default_value = 1.0
    planks.inputs["Brick Width"].default_value = 1.4
    planks.inputs["Row Height"].default_value = 0.16
    planks.inputs["Mortar Size"].default_value = 0.004
    planks.inputs["Color1"].default_value = (1.0, 1.0, 1.0, 1.0)
    planks.inputs["Color2"].default_value = (0.82, 0.82, 0.82, 1.0)
    planks.inputs["Mortar"].default_value = (0.35, 0.35, 0.35, 1.0)
    nt.links.new(vec, planks.inputs["Vector"])
    stretch = nt.nodes.new("ShaderNodeMapping")
    stretch.inputs["Scale"].default_value = (0.15, 6.0, 1.0)
    nt.links.new(vec, stretch.inputs["Vector"])
    grain = noise(nt, stretch.outputs["Vector"], 6.0, 3.0, 0.6)
    wood = ramp(nt, grain, [(0.3, (0.50, 0.36, 0.22)), (0.5, (0.66, 0.50, 0.33)),
                            (0.7, (0.58, 0.43, 0.27))])
    col = mix(nt, 1.0, wood, planks.outputs["Color"], "MULTIPLY")
    nt.links.new(col, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.45
    return m


def carpet(name):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    fine = noise(nt, vec, 300.0, 2.0, 0.5)
    coarse = noise(nt, vec, 4.0, 3.0, 0.5)
    col = ramp(nt, fine, [(0.35, (0.035, 0.025, 0.03)), (0.65, (0.075, 0.045, 0.05))])
    col = mix(nt, coarse, col, (0.05, 0.03, 0.035))
    nt.links.new(col, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Specular"].default_value = 0.1
    return m


def wallpaper(name):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    w = nt.nodes.new("ShaderNodeTexWave")
    w.wave_type = "BANDS"
    w.bands_direction = "X"
    w.wave_profile = "SIN"
    w.inputs["Scale"].default_value = 2.2
    w.inputs["Distortion"].default_value = 0.0
    nt.links.new(vec, w.inputs["Vector"])
    stripes = ramp(nt, w.outputs["Fac"], [(0.45, (0.66, 0.62, 0.46)), (0.55, (0.36, 0.46, 0.36))])
    vor = nt.nodes.new("ShaderNodeTexVoronoi")
    vor.feature = "F1"
    vor.inputs["Scale"].default_value = 9.0
    vor.inputs["Randomness"].default_value = 0.0
    nt.links.new(vec, vor.inputs["Vector"])
    dots = ramp(nt, vor.outputs["Distance"], [(0.12, (0.0, 0.0, 0.0)), (0.16, (1.0, 1.0, 1.0))])
    col2 = mix(nt, dots, (0.72, 0.58, 0.28), stripes)
    grain = noise(nt, vec, 60.0, 2.0, 0.5)
    col3 = mix(nt, 0.12, col2, grain, "MULTIPLY")
    nt.links.new(col3, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.7
    return m


def plaster(name):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    big = noise(nt, vec, 1.5, 3.0, 0.55)
    col = ramp(nt, big, [(0.3, (0.56, 0.52, 0.46)), (0.7, (0.74, 0.70, 0.62))])
    fine = noise(nt, vec, 25.0, 3.0, 0.6)
    col = mix(nt, 0.2, col, fine, "MULTIPLY")
    nt.links.new(col, bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.9
    bump(nt, bsdf, fine, 0.25, 0.004)
    return m


def skin(name, rgb, roughness=0.5):
    m, nt, bsdf = new_material(name)
    bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular"].default_value = 0.35
    return m


def poster(name, rgb):
    m, nt, bsdf = new_material(name)
    vec = uv_vector(nt)
    c = nt.nodes.new("ShaderNodeTexChecker")
    c.inputs["Scale"].default_value = 1.0
    c.inputs["Color1"].default_value = (*rgb, 1.0)
    c.inputs["Color2"].default_value = (rgb[0] * 0.6, rgb[1] * 0.6, rgb[2] * 0.75, 1.0)
    nt.links.new(vec, c.inputs["Vector"])
    nt.links.new(c.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.55
    return m


# ---------------------------------------------------------------------------------------
# Geometry
def link(obj):
    bpy.context.scene.collection.objects.link(obj)
    return obj


def quad(name, corners, uvs, mat):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(c) for c in corners], [], [(0, 1, 2, 3)])
    uv = me.uv_layers.new(name="UVMap")
    for loop in me.loops:
        uv.data[loop.index].uv = uvs[loop.vertex_index]
    me.materials.append(mat)
    return link(bpy.data.objects.new(name, me))


def wall(name, p0, p1, height, mat, z0=0.0):
    (x0, y0), (x1, y1) = p0, p1
    length = math.hypot(x1 - x0, y1 - y0)
    return quad(name, [(x0, y0, z0), (x1, y1, z0), (x1, y1, z0 + height), (x0, y0, z0 + height)],
                [(0, 0), (length, 0), (length, height), (0, height)], mat)


def floor(name, size, mat):
    s = size / 2
    o = quad(name, [(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)],
             [(0, 0), (size, 0), (size, size), (0, size)], mat)
    o.visible_shadow = False
    return o


def box(name, size, location, mat, rot_z=0.0, bevel=0.0):
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location, rotation=(0, 0, rot_z))
    o = bpy.context.object
    o.name = o.data.name = name
    o.scale = size
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    if bevel > 0:
        mod = o.modifiers.new("bevel", "BEVEL")
        mod.width = bevel
        mod.segments = 2
    if mat is not None:
        o.data.materials.append(mat)
    return o


def cylinder(name, radius, depth, location, mat, vertices=32, rotation=(0, 0, 0)):
    bpy.ops.mesh.primitive_cylinder_add(vertices=vertices, radius=radius, depth=depth,
                                        location=location, rotation=rotation)
    o = bpy.context.object
    o.name = o.data.name = name
    bpy.ops.object.shade_smooth()
    if mat is not None:
        o.data.materials.append(mat)
    return o


def ellipsoid(name, axes, location, mat, segments=32, rings=16):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0,
                                         location=location)
    o = bpy.context.object
    o.name = o.data.name = name
    o.scale = axes
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    bpy.ops.object.shade_smooth()
    if mat is not None:
        o.data.materials.append(mat)
    return o


def join(name, objs):
    bpy.ops.object.select_all(action="DESELECT")
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0]
    bpy.ops.object.join()
    o = bpy.context.object
    o.name = o.data.name = name
    bpy.ops.object.select_all(action="DESELECT")
    return o


def shelf(prefix, x, y, rot_z, width, height, depth, wood_mat, box_mats, rng):
    """A bookshelf against a wall: two uprights, four boards, boxes and books on them."""
    parts = []
    c, s = math.cos(rot_z), math.sin(rot_z)

    def at(u, v, z):  # shelf-local (u along the shelf, v away from the wall) -> world
        return (x + c * u - s * v, y + s * u + c * v, z)

    t = 0.025
    for side in (-1, 1):
        parts.append(box(f"{prefix}_upright", (t, depth, height), at(side * width / 2, 0, height / 2),
                         wood_mat, rot_z))
    levels = [0.08, 0.55, 1.02, 1.49, height - t / 2]
    for i, zb in enumerate(levels):
        parts.append(box(f"{prefix}_board", (width, depth, t), at(0, 0, zb), wood_mat, rot_z))
    frame = join(f"{prefix}_frame", parts)
    items = []
    for zb in levels[:-1]:
        u = -width / 2 + 0.06
        while u < width / 2 - 0.12:
            if rng.random() < 0.55:  # a run of books
                n = rng.randint(3, 7)
                for _ in range(n):
                    bw = rng.uniform(0.025, 0.045)
                    bh = rng.uniform(0.18, 0.30)
                    if u + bw > width / 2 - 0.04:
                        break
                    items.append(box(f"{prefix}_book", (bw, depth * 0.8, bh),
                                     at(u + bw / 2, 0.0, zb + t / 2 + bh / 2),
                                     rng.choice(box_mats), rot_z))
                    u += bw + 0.003
            else:  # a box
                bw = rng.uniform(0.12, 0.22)
                bh = rng.uniform(0.10, 0.30)
                if u + bw > width / 2 - 0.04:
                    break
                items.append(box(f"{prefix}_box", (bw, depth * 0.85, bh),
                                 at(u + bw / 2, 0.0, zb + t / 2 + bh / 2), rng.choice(box_mats),
                                 rot_z + rng.uniform(-0.15, 0.15), bevel=0.004))
                u += bw
            u += rng.uniform(0.03, 0.10)
    if items:
        join(f"{prefix}_items", items)
    return frame


def make_character(prefix, head_centre, skin_mat, shirt_mat, trousers_mat, head_rot):
    hx, hy, hz = head_centre
    head = make_head(f"{prefix}_head", skin_mat)
    head.location = head_centre
    head.rotation_euler = head_rot
    neck = cylinder(f"{prefix}_neck", 0.058, 0.18, (hx, hy + 0.012, hz - 0.14), skin_mat)
    sh = hz - 0.235
    parts = [
        ellipsoid("shoulders", (0.205, 0.11, 0.07), (hx, hy + 0.01, sh), None, 48, 24),
        ellipsoid("chest", (0.175, 0.110, 0.34), (hx, hy + 0.01, sh - 0.26), None, 48, 24),
    ]
    for side in (-1, 1):
        parts.append(ellipsoid("deltoid", (0.058, 0.062, 0.065), (hx + side * 0.19, hy + 0.01, sh - 0.02),
                               None, 24, 12))
        parts.append(cylinder("arm", 0.048, 0.62, (hx + side * 0.215, hy + 0.015, sh - 0.33), None, 24,
                              (0, side * 0.06, 0)))
    torso = join(f"{prefix}_torso", parts)
    torso.data.materials.append(shirt_mat)
    legs = [cylinder("leg", 0.07, hz - 0.80, (hx + side * 0.09, hy + 0.01, (hz - 0.80) / 2), None, 24)
            for side in (-1, 1)]
    legs.append(ellipsoid("hips", (0.17, 0.105, 0.12), (hx, hy + 0.01, hz - 0.82), None, 32, 16))
    legs = join(f"{prefix}_legs", legs)
    legs.data.materials.append(trousers_mat)
    return head, neck, torso, legs


# ---------------------------------------------------------------------------------------
# Scenes
def v_corner(prefix, apex, angle_deg, mat, height=3.2, length=6.5):
    a = math.radians(angle_deg)
    ax, ay = apex
    left = (ax - length * math.cos(a), ay - length * math.sin(a))
    right = (ax + length * math.cos(a), ay - length * math.sin(a))
    wall(f"{prefix}_wall_left", left, apex, height, mat)
    wall(f"{prefix}_wall_right", apex, right, height, mat)


def wall_point(apex, angle_deg, side, dist):
    """A point on the V corner's wall, `dist` m from the apex (side -1 left, +1 right), the
    wall's direction angle (radians, to align objects with it) and its normal into the room."""
    a = math.radians(angle_deg)
    x = apex[0] + side * dist * math.cos(a)
    y = apex[1] - dist * math.sin(a)
    rot = -a if side > 0 else a
    normal = (-side * math.sin(a), -math.cos(a))
    return x, y, rot, normal


def build_brick(rng):
    apex, ang = (0.35, 1.9), 28
    brick = brick_material("brick", (0.42, 0.14, 0.08), (0.30, 0.10, 0.06), (0.62, 0.60, 0.55),
                           0.25, 0.075, 0.012)
    v_corner("set", apex, ang, brick)
    floor("set_floor", 14.0, wood_floor("wood_floor"))
    wood = flat("shelf_wood", (0.30, 0.18, 0.10), 0.5)
    boxes = [flat("cardboard", (0.45, 0.32, 0.18), 0.8), flat("book_red", (0.45, 0.05, 0.04), 0.6),
             flat("book_cream", (0.7, 0.66, 0.55), 0.6), flat("book_green", (0.08, 0.22, 0.12), 0.6)]
    x, y, rot, nrm = wall_point(apex, ang, -1, 1.25)
    shelf("prop_shelf", x + 0.17 * nrm[0], y + 0.17 * nrm[1], rot, 1.0, 1.95, 0.3,
          wood, boxes, rng)
    # poster on the right wall, saturated blue
    x, y, rot, nrm = wall_point(apex, ang, 1, 0.9)
    pw, ph = 0.62, 0.88
    cx, cy = x + 0.006 * nrm[0], y + 0.006 * nrm[1]  # just in front of the wall
    ca, sa = math.cos(math.radians(ang)), math.sin(math.radians(ang))
    corners = [(cx - ca * pw / 2, cy + sa * pw / 2, 1.15), (cx + ca * pw / 2, cy - sa * pw / 2, 1.15),
               (cx + ca * pw / 2, cy - sa * pw / 2, 1.15 + ph), (cx - ca * pw / 2, cy + sa * pw / 2, 1.15 + ph)]
    quad("prop_poster", corners, [(0, 0), (pw * 3, 0), (pw * 3, ph * 3), (0, ph * 3)],
         poster("poster_blue", (0.015, 0.06, 0.70)))
    # table with boxes, right of the character
    tx, ty = 1.05, 0.75
    twood = flat("table_wood", (0.36, 0.22, 0.12), 0.45)
    table = [box("top", (1.0, 0.6, 0.04), (tx, ty, 0.76), None)]
    for dx in (-0.45, 0.45):
        for dy in (-0.25, 0.25):
            table.append(box("leg", (0.045, 0.045, 0.74), (tx + dx, ty + dy, 0.37), None))
    join("prop_table", table).data.materials.append(twood)
    box("prop_box_1", (0.42, 0.34, 0.30), (tx - 0.15, ty + 0.05, 0.93), boxes[0], 0.2, 0.005)
    box("prop_box_2", (0.30, 0.26, 0.22), (tx - 0.12, ty + 0.02, 1.19), boxes[0], -0.1, 0.005)
    box("prop_box_3", (0.22, 0.18, 0.16), (tx + 0.3, ty - 0.05, 0.86), boxes[2], 0.5, 0.004)
    return dict(head_centre=(0.0, 0.0, 1.58), head_rot=(math.radians(-4), 0, math.radians(15)),
                skin=SKINS["brick"], shirt=(0.20, 0.24, 0.32), trousers=(0.10, 0.10, 0.12),
                cam_offset=(0.10, -2.05, 0.01))


def build_wallpaper(rng):
    apex, ang = (-0.4, 2.0), 22
    paper = wallpaper("wallpaper")
    v_corner("set", apex, ang, paper)
    floor("set_floor", 14.0, carpet("carpet"))
    wood = flat("white_paint", (0.75, 0.74, 0.70), 0.4)
    boxes = [flat("cardboard", (0.45, 0.32, 0.18), 0.8), flat("box_teal", (0.05, 0.30, 0.32), 0.6),
             flat("box_white", (0.72, 0.72, 0.70), 0.6), flat("book_ochre", (0.55, 0.38, 0.08), 0.6)]
    x, y, rot, nrm = wall_point(apex, ang, 1, 1.55)
    shelf("prop_shelf", x + 0.18 * nrm[0], y + 0.18 * nrm[1], rot, 0.9, 1.9, 0.32,
          wood, boxes, rng)
    # plinth with a plant-like green blob, left of the character
    px, py = -0.95, 0.9
    box("prop_plinth", (0.4, 0.4, 1.05), (px, py, 0.525), flat("plinth_grey", (0.5, 0.5, 0.5), 0.6),
        0.3, 0.004)
    cylinder("prop_pot", 0.14, 0.22, (px, py, 1.16), flat("terracotta", (0.50, 0.22, 0.12), 0.7), 32)
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=5, radius=0.26, location=(px, py, 1.50))
    blob = bpy.context.object
    blob.name = blob.data.name = "prop_plant"
    blob.scale = (1.0, 1.0, 1.25)
    tex = bpy.data.textures.new("plant_clouds", "CLOUDS")
    tex.noise_scale = 0.12
    tex.noise_depth = 3
    d = blob.modifiers.new("displace", "DISPLACE")
    d.texture = tex
    d.strength = 0.12
    d.mid_level = 0.5
    d.texture_coords = "GLOBAL"
    bpy.ops.object.shade_smooth()
    blob.data.materials.append(flat("plant_green", (0.05, 0.30, 0.04), 0.6))
    box("prop_box_1", (0.5, 0.4, 0.4), (1.1, 0.95, 0.2), boxes[0], -0.25, 0.006)
    box("prop_box_2", (0.4, 0.35, 0.32), (1.12, 0.92, 0.56), boxes[1], -0.1, 0.006)
    box("prop_box_3", (0.3, 0.28, 0.26), (1.1, 0.95, 0.85), boxes[0], 0.15, 0.006)
    return dict(head_centre=(0.0, 0.0, 1.52), head_rot=(math.radians(3), math.radians(7), math.radians(-20)),
                skin=SKINS["wallpaper"], shirt=(0.55, 0.55, 0.55), trousers=(0.55, 0.55, 0.55),
                cam_offset=(-0.06, -2.0, 0.0))


def build_plaster(rng):
    apex, ang = (0.0, 1.7), 32
    v_corner("set", apex, ang, plaster("plaster"))
    floor("set_floor", 14.0, brick_material("slate_tiles", (0.07, 0.07, 0.075), (0.05, 0.05, 0.055),
                                            (0.22, 0.21, 0.20), 0.45, 0.45, 0.006, 0.0, 0.35, 0.3, 0.2))
    wood = flat("shelf_oak", (0.42, 0.30, 0.17), 0.5)
    boxes = [flat("cardboard", (0.45, 0.32, 0.18), 0.8), flat("book_navy", (0.06, 0.08, 0.22), 0.6),
             flat("book_rust", (0.45, 0.16, 0.06), 0.6), flat("book_grey", (0.35, 0.35, 0.33), 0.6)]
    x, y, rot, nrm = wall_point(apex, ang, -1, 1.3)
    shelf("prop_shelf", x + 0.17 * nrm[0], y + 0.17 * nrm[1], rot, 1.1, 1.9, 0.3,
          wood, boxes, rng)
    px, py = 0.95, 0.6
    box("prop_plinth", (0.35, 0.35, 1.1), (px, py, 0.55), flat("plinth_white", (0.7, 0.7, 0.68), 0.5),
        0.1, 0.004)
    vase = cylinder("prop_vase", 0.09, 0.34, (px, py, 1.27), flat("vase_red", (0.55, 0.05, 0.04), 0.3), 48)
    bev = vase.modifiers.new("bevel", "BEVEL")
    bev.width = 0.03
    bev.segments = 4
    box("prop_box_1", (0.45, 0.38, 0.36), (1.45, 0.2, 0.18), boxes[0], 0.35, 0.006)
    box("prop_box_2", (0.35, 0.3, 0.28), (1.45, 0.22, 0.5), boxes[0], 0.1, 0.006)
    return dict(head_centre=(0.0, 0.0, 1.62), head_rot=(math.radians(-8), math.radians(-4), math.radians(5)),
                skin=SKINS["plaster"], shirt=(0.50, 0.42, 0.30), trousers=(0.15, 0.15, 0.17),
                cam_offset=(0.0, -2.1, -0.01))


BUILDERS = {"brick": build_brick, "wallpaper": build_wallpaper, "plaster": build_plaster}


def setup_render(scene):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 64
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.seed = 18
    scene.cycles.use_animated_seed = False
    scene.cycles.max_bounces = 4
    scene.cycles.diffuse_bounces = 4
    scene.cycles.glossy_bounces = 4
    scene.cycles.transmission_bounces = 4
    scene.cycles.transparent_max_bounces = 4
    scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.sample_clamp_direct = 0.0
    scene.cycles.blur_glossy = 0.0
    scene.cycles.caustics_reflective = False
    scene.cycles.caustics_refractive = False
    scene.render.use_persistent_data = True
    scene.render.resolution_x = WIDTH
    scene.render.resolution_y = HEIGHT
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 100
    scene.display_settings.display_device = "sRGB"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.sequencer_colorspace_settings.name = "sRGB"
    world = bpy.data.worlds.new("world")
    scene.world = world
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bg.inputs["Strength"].default_value = 0.01


def projected_box(scene, cam, points):
    xs, ys = [], []
    for p in points:
        c = world_to_camera_view(scene, cam, p)
        if c.z <= 0:
            continue
        xs.append(c.x * WIDTH)
        ys.append((1.0 - c.y) * HEIGHT)
    x0, x1 = max(0.0, min(xs)), min(float(WIDTH), max(xs))
    y0, y1 = max(0.0, min(ys)), min(float(HEIGHT), max(ys))
    return {"x": round(x0, 1), "y": round(y0, 1), "w": round(x1 - x0, 1), "h": round(y1 - y0, 1)}


def area_light(name, size, colour, power, location, target):
    ld = bpy.data.lights.new(name, "AREA")
    ld.shape = "DISK"
    ld.size = size
    ld.color = colour
    ld.energy = power
    ld.cycles.max_bounces = 1024
    o = link(bpy.data.objects.new(name, ld))
    o.location = location
    o.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    o.visible_camera = False
    return o


def key_unoccluded_fraction(scene, head, hc, key_pos, size):
    """The fraction of the key's disk visible from the head's surface point facing it (where
    the ray from the head centre towards the key's centre leaves the head): 1 point for the
    hard key, 61 (the centre and rings of 6, 12, 18, 24) for the soft one. The floor, which
    casts no shadows, is skipped."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    to_key = (key_pos - hc).normalized()
    inv = head.matrix_world.inverted()
    origin_local = inv @ (hc + 0.5 * to_key)
    dir_local = (inv.to_3x3() @ -to_key).normalized()
    ok, loc, _, _ = head.ray_cast(origin_local, dir_local)
    surface = head.matrix_world @ loc if ok else hc
    u = to_key.orthogonal().normalized()
    v = to_key.cross(u).normalized()
    points = [key_pos]
    if size > HARD_SIZE:
        for ring, n in ((1, 6), (2, 12), (3, 18), (4, 24)):
            r = size / 2 * ring / 4.0
            for k in range(n):
                t = 2 * math.pi * (k + 0.5 * (ring % 2)) / n
                points.append(key_pos + r * (math.cos(t) * u + math.sin(t) * v))
    free = 0
    for p in points:
        start = surface + 0.002 * (p - surface).normalized()
        while True:
            d = (p - start).length
            hit, loc, _, _, obj, _ = scene.ray_cast(depsgraph, start, (p - start).normalized(),
                                                     distance=d)
            if hit and obj is not None and obj.name == "set_floor":
                start = loc + 0.001 * (p - start).normalized()
                continue
            break
        free += 0 if hit else 1
    return free / len(points)


def r6(v):
    return round(float(v), 6)


def plan_scene(index, name):
    """The seeded choices for one scene's 24 frames."""
    rng = random.Random(SEED + index)
    hardness = []
    for _ in ALPHAS:
        h = ["hard"] * 6 + ["soft"] * 6
        rng.shuffle(h)
        hardness += h
    fill_on = [True] * 12 + [False] * 12
    rng.shuffle(fill_on)
    ratios = [2, 2, 2, 2, 4, 4, 4, 4, 8, 8, 8, 8]
    rng.shuffle(ratios)
    plan = []
    ri = 0
    for a_i, alpha in enumerate(ALPHAS):
        for p_i, phi in enumerate(PHIS):
            n = 12 * a_i + p_i
            f = None
            kelvin = rng.uniform(2700.0, 8000.0)
            dist = rng.uniform(2.2, 2.8)
            lux = LEVEL_LUX * 0.6 / luminance(SKINS[name]) * 2.0 ** rng.uniform(-1.5, 1.5)
            fill_same = rng.random() < 0.5
            if fill_on[n]:
                f = {"ratio": ratios[ri], "same_colour": fill_same}
                ri += 1
            plan.append(dict(n=n, phi=phi, alpha=alpha, kelvin=kelvin, dist=dist, lux=lux,
                             hardness=hardness[n], fill=f))
    return plan


def check_units():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_render(scene)
    scene.cycles.max_bounces = 0
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.render.resolution_x = scene.render.resolution_y = 16
    m, nt, bsdf = new_material("white")
    nt.nodes.remove(bsdf)
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (1, 1, 1, 1)
    nt.links.new(d.outputs[0], nt.nodes["Material Output"].inputs[0])
    quad("plane", [(-5, -5, 0), (5, -5, 0), (5, 5, 0), (-5, 5, 0)], [(0, 0)] * 4, m)
    cd = bpy.data.cameras.new("c")
    cd.type = "ORTHO"
    cd.ortho_scale = 0.05
    co = link(bpy.data.objects.new("c", cd))
    co.location = (0, 0, 1)
    scene.camera = co
    for size in (HARD_SIZE, SOFT_SIZE):
        for o in [o for o in scene.objects if o.type == "LIGHT"]:
            bpy.data.objects.remove(o)
        area_light("k", size, (1, 1, 1), 100.0, (0, 0, 2), (0, 0, 0))
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.filepath = os.path.join(OUT, "_units.exr")
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(scene.render.filepath, check_existing=False)
        px = numpy.array(img.pixels[:]).reshape(-1, 4)
        print(f"check-units: disk {size} m, 100 W at 2 m: rendered {px[:, 0].mean():.4f}, "
              f"expected E/pi = {disk_irradiance_w(100.0, size, 2.0) / math.pi:.4f}")
        os.remove(scene.render.filepath)


def run_scene(index, name):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    setup_render(scene)
    rng = random.Random(SEED + 100 + index)
    spec = BUILDERS[name](rng)
    scene.cycles.samples = SAMPLES[name]
    hc = Vector(spec["head_centre"])
    skin_mat = skin(f"skin_{name}", spec["skin"])
    head, neck, torso, legs = make_character(
        f"char_{name}", hc, skin_mat, flat(f"shirt_{name}", spec["shirt"], 0.7),
        flat(f"trousers_{name}", spec["trousers"], 0.7), spec["head_rot"])
    # camera: at head height, aimed a little below the head centre (pitch about -3.5 deg)
    cd = bpy.data.cameras.new("cam_main")
    cd.lens = 50.0
    cd.sensor_width = 36.0
    cd.sensor_fit = "HORIZONTAL"
    cam = link(bpy.data.objects.new("cam_main", cd))
    cam.location = hc + Vector(spec["cam_offset"])
    target = hc + Vector((0.0, 0.0, -0.12))
    look = target - cam.location
    cam.rotation_euler = look.to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    bpy.context.view_layer.update()
    cam_rot = cam.matrix_world.to_3x3().normalized()
    cam_inv = cam.matrix_world.inverted()

    head_pts = [head.matrix_world @ v.co for v in head.data.vertices]
    shoulder_floor = hc.z - 0.40
    body_pts = [neck.matrix_world @ v.co for v in neck.data.vertices]
    body_pts += [p for p in (torso.matrix_world @ v.co for v in torso.data.vertices)
                 if p.z >= shoulder_floor]
    head_box = projected_box(scene, cam, head_pts)
    subject_box = projected_box(scene, cam, head_pts + body_pts)
    head_cam = cam_inv @ hc

    plan = plan_scene(index, name)
    frames = []
    for fr in plan:
        phi, alpha = math.radians(fr["phi"]), math.radians(fr["alpha"])
        L = Vector((math.sin(alpha) * math.cos(phi), math.sin(alpha) * math.sin(phi), math.cos(alpha)))
        rgb, xy = planck_rgb(fr["kelvin"])
        size = HARD_SIZE if fr["hardness"] == "hard" else SOFT_SIZE
        d = fr["dist"]
        key_pos = hc + d * (cam_rot @ L)
        power = power_for_lux(fr["lux"], size, d, rgb)
        e_w = disk_irradiance_w(power, size, d)
        lux = LUMENS_PER_WATT * e_w * luminance(rgb)
        unoccluded = key_unoccluded_fraction(scene, head, hc, key_pos, size)
        kc = world_to_camera_view(scene, cam, key_pos)
        in_view = bool(kc.z > 0 and 0 <= kc.x <= 1 and 0 <= kc.y <= 1)
        fill = None
        fill_obj = None
        total_lux = lux
        if fr["fill"] is not None:
            fphi, falpha = phi + math.pi, math.radians(FILL_ALPHA)
            Lf = Vector((math.sin(falpha) * math.cos(fphi), math.sin(falpha) * math.sin(fphi),
                         math.cos(falpha)))
            fk = fr["kelvin"] if fr["fill"]["same_colour"] else 5500.0
            frgb, fxy = planck_rgb(fk)
            flux = lux / fr["fill"]["ratio"]
            fpower = power_for_lux(flux, FILL_SIZE, FILL_DIST, frgb)
            fpos = hc + FILL_DIST * (cam_rot @ Lf)
            total_lux += flux
            fill = {"kelvin": r6(fk), "rgb_linear": [r6(v) for v in frgb], "ratio": fr["fill"]["ratio"],
                    "same_colour_as_key": fr["fill"]["same_colour"],
                    "direction_camera": [r6(v) for v in Lf], "phi_deg": (fr["phi"] + 180) % 360,
                    "alpha_deg": FILL_ALPHA, "distance_m": FILL_DIST, "emitter_size_m": FILL_SIZE,
                    "power_w": r6(fpower), "lux_at_subject": r6(flux),
                    "position_world": [r6(v) for v in fpos]}
            fill_obj = (FILL_SIZE, frgb, fpower, fpos)
        fname = f"{name}_{fr['n']:02d}.png"
        frames.append({
            "file": fname, "scene": name, "frame": fr["n"],
            "key_direction_camera": [r6(v) for v in L],
            "phi_deg": fr["phi"], "alpha_deg": fr["alpha"],
            "kelvin": r6(fr["kelvin"]), "key_rgb_linear": [r6(v) for v in rgb],
            "key_xy": [r6(v) for v in xy], "tint": 0,
            "fill": fill, "key_fill_ratio": fill["ratio"] if fill else None,
            "emitter_shape": "disk", "emitter_size_m": size,
            "emitter_angular_diameter_deg": r6(math.degrees(2 * math.atan(size / 2 / d))),
            "hardness": fr["hardness"],
            "key_distance_m": r6(d), "key_power_w": r6(power),
            "key_position_world": [r6(v) for v in key_pos], "key_in_view": in_view,
            "key_unoccluded_fraction": r6(unoccluded),
            "key_lux_at_subject": r6(lux), "total_lux_at_subject": r6(total_lux),
            "ev100_key": r6(math.log2(lux / 2.5)), "ev100_total": r6(math.log2(total_lux / 2.5)),
            "white_linear_key": r6(e_w * luminance(rgb) / math.pi),
            "head_centre_camera": [r6(v) for v in head_cam],
            "head_centre_world": [r6(v) for v in hc],
            "subject_box": subject_box, "head_box": head_box,
            "mask": f"{name}_mask.png", "samples": SAMPLES[name],
            "_render": (size, rgb, power, key_pos, fill_obj),
        })

    if not NO_RENDER and name in RENDER_SCENES:
        for f in frames:
            if f["frame"] not in RENDER_FRAMES:
                continue
            for o in [o for o in scene.objects if o.type == "LIGHT"]:
                bpy.data.objects.remove(o)
            size, rgb, power, key_pos, fill_obj = f["_render"]
            area_light("lgt_key", size, rgb, power, key_pos, hc)
            if fill_obj is not None:
                fsize, frgb, fpower, fpos = fill_obj
                area_light("lgt_fill", fsize, frgb, fpower, fpos, hc)
            scene.render.filepath = os.path.join(OUT, f["file"])
            t0 = time.time()
            bpy.ops.render.render(write_still=True)
            print(f"light_bench: {f['file']} in {time.time() - t0:.1f} s", flush=True)
        # the subject mask: flat white emission on the character, nothing else
        for o in [o for o in scene.objects if o.type == "LIGHT"]:
            bpy.data.objects.remove(o)
        white = bpy.data.materials.new("mask_white")
        white.use_nodes = True
        nt = white.node_tree
        nt.nodes.remove(nt.nodes["Principled BSDF"])
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Strength"].default_value = 1.0
        nt.links.new(em.outputs[0], nt.nodes["Material Output"].inputs[0])
        for o in scene.objects:
            if o.type == "MESH":
                if o.name.startswith("char_"):
                    o.data.materials.clear()
                    o.data.materials.append(white)
                else:
                    o.hide_render = True
        scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
        scene.cycles.samples = 4
        scene.cycles.max_bounces = 0
        scene.cycles.filter_width = 0.01
        scene.render.image_settings.color_mode = "BW"
        scene.render.filepath = os.path.join(OUT, f"{name}_mask.png")
        bpy.ops.render.render(write_still=True)
    for f in frames:
        del f["_render"]
    return frames


if "--check-units" in argv:
    check_units()
else:
    truth = []
    for i, name in enumerate(SCENE_NAMES):
        truth += run_scene(i, name)
    path = os.path.join(OUT, "truth.json")
    tmp = path + f".tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(truth, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)
    print(f"light_bench: wrote {path} ({len(truth)} frames)")
