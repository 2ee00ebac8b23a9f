# The project's face-like head for Blender scripts (generators/blender/light_bench.py,
# fixtures/scenes/default-set/make_default_set.py): a UV sphere (96 x 64 segments, 12,096
# triangles) shaped into a head by Gaussian displacements along the radial direction: nose
# bridge and tip, nostril wings, brow ridge, eye sockets with eyeballs, cheekbones, lips and
# mouth line, chin, a narrowed jaw, ears. Deterministic (no randomness).
#
# Local frame: the face looks towards -Y, up is +Z, the origin is the head centre, metres;
# about 0.15 m wide (0.19 with the ears), 0.20 m deep, 0.24 m tall.
import math

import bpy

HEAD_AXES = (0.076, 0.096, 0.118)
FEATURES = [
    # (centre x, y, z), (sigma x, y, z), amplitude (m, along the radial direction)
    ((0.0, -0.096, 0.006), (0.008, 0.03, 0.020), 0.013),     # nose bridge
    ((0.0, -0.096, -0.024), (0.012, 0.03, 0.015), 0.032),    # nose tip
    ((0.014, -0.09, -0.030), (0.007, 0.03, 0.006), 0.007),   # nostril wings
    ((-0.014, -0.09, -0.030), (0.007, 0.03, 0.006), 0.007),
    ((0.0, -0.096, 0.036), (0.045, 0.03, 0.009), 0.012),     # brow ridge
    ((0.031, -0.088, 0.014), (0.014, 0.03, 0.012), -0.020),  # eye sockets
    ((-0.031, -0.088, 0.014), (0.014, 0.03, 0.012), -0.020),
    ((0.031, -0.088, 0.010), (0.008, 0.03, 0.007), 0.008),   # eyeballs / lids in the sockets
    ((-0.031, -0.088, 0.010), (0.008, 0.03, 0.007), 0.008),
    ((0.046, -0.070, -0.012), (0.016, 0.03, 0.014), 0.006),  # cheekbones
    ((-0.046, -0.070, -0.012), (0.016, 0.03, 0.014), 0.006),
    ((0.0, -0.094, -0.050), (0.020, 0.03, 0.006), 0.006),    # upper lip
    ((0.0, -0.092, -0.058), (0.018, 0.03, 0.003), -0.004),   # mouth line
    ((0.0, -0.090, -0.066), (0.017, 0.03, 0.006), 0.005),    # lower lip
    ((0.0, -0.085, -0.094), (0.020, 0.03, 0.014), 0.015),    # chin
    ((0.074, 0.004, 0.002), (0.012, 0.013, 0.030), 0.020),   # ears
    ((-0.074, 0.004, 0.002), (0.012, 0.013, 0.030), 0.020),
]


def make_head(name, mat):
    """A new head object `name` at the origin, smooth shaded, with material `mat`."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=96, ring_count=64, radius=1.0)
    o = bpy.context.object
    o.name = o.data.name = name
    ax, ay, az = HEAD_AXES
    for v in o.data.vertices:
        ux, uy, uz = v.co
        # jaw: the lower face narrows; the back of the skull is a little fuller and higher
        jaw = 1.0 - 0.22 * max(0.0, -uz - 0.1) / 0.9
        x, y, z = ux * ax * jaw, uy * ay * (1.0 if uy < 0 else 1.06), uz * az
        if uz < -0.2 and uy < 0:  # flatten the front under the chin into the neck
            y *= 1.0 - 0.15 * (-uz - 0.2)
        r = math.sqrt(x * x + y * y + z * z)
        disp = 0.0
        for (cx, cy, cz), (sx, sy, sz), amp in FEATURES:
            q = ((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2 + ((z - cz) / sz) ** 2
            if q < 30:
                disp += amp * math.exp(-0.5 * q)
        k = (r + disp) / r
        v.co = (x * k, y * k, z * k)
    bpy.ops.object.shade_smooth()
    o.data.materials.append(mat)
    return o
