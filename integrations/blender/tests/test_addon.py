# The Blender add-on's tests, run inside Blender 3.4 headless against a real elum:
#
#   BLENDER_USER_SCRIPTS=$(mktemp -d) blender -b --factory-startup --python-exit-code 1 \
#       --python integrations/blender/tests/test_addon.py -- --elum PATH/TO/elum --out DIR \
#       [--only NAME,NAME]
#
# BLENDER_USER_SCRIPTS must be an empty temporary directory: the add-on is installed there
# (from the zip scripts/blender-addon-zip.sh builds, then from the repository's folder),
# never into the user's own Blender. Every test builds on one .blend made from the
# Blender-exported room fixtures/scenes/default-set/default-set-lamp.glb (floor, walls, the
# bust char_bust, the camera cam_main, the 400 W lamp lgt_lamp). Each test is a function
# `test_*`; a failure is an assertion with its measured values; the exit status is 1 when
# any test failed. tests/suite/integrations/blender_addon.rs runs this file.

import json
import math
import os
import shutil
import socket
import struct
import subprocess
import sys
import time
import traceback

import numpy

if "bool" not in vars(numpy):
    numpy.bool = bool  # Debian's numpy removed np.bool, which Blender 3.4's glTF add-on uses

import addon_utils  # noqa: E402
import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def arg(name, default=None):
    return ARGS[ARGS.index(name) + 1] if name in ARGS else default


ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
ELUM = os.path.abspath(arg("--elum", os.path.join(ROOT, "target", "debug", "elum")))
OUT = os.path.abspath(arg("--out", os.path.join(ROOT, "target", "blender-addon-tests")))
ONLY = [n for n in (arg("--only", "") or "").split(",") if n]
ROOM = os.path.join(ROOT, "fixtures", "scenes", "default-set", "default-set-lamp.glb")
STILL = os.path.join(ROOT, "fixtures", "stills", "default-still.jpg")
BENCH = os.path.join(ROOT, "fixtures", "bench", "light")
BLEND = os.path.join(OUT, "room.blend")
LUMENS_PER_WATT = 683.0
CUT_HOLD = 1e-3

# ---------------------------------------------------------------- helpers


def elum(*args, **kw):
    return subprocess.run([ELUM, *map(str, args)], capture_output=True, text=True, **kw)


def open_room():
    bpy.ops.wm.open_mainfile(filepath=BLEND)
    prefs().elum_path = ELUM
    return bpy.context.scene


def prefs():
    return bpy.context.preferences.addons["elumination"].preferences


def settings():
    return bpy.context.scene.elumination


def rig_collection():
    colls = [c for c in bpy.context.scene.collection.children if c.get("elumination_rig")]
    return colls


def rig_lights():
    colls = rig_collection()
    assert len(colls) == 1, f"expected one rig collection, found {[c.name for c in colls]}"
    return list(colls[0].objects)


def light_from(path, **kw):
    result = bpy.ops.elumination.light_from_reference(filepath=path, **kw)
    assert result == {"FINISHED"}, f"light_from_reference returned {result}"
    return rig_lights()


def expect_error(call, *needles):
    """Runs `call`, which must fail with an ERROR report (Blender raises it as RuntimeError
    in a script) whose text holds every needle."""
    try:
        result = call()
    except RuntimeError as e:
        text = str(e)
        for n in needles:
            assert n in text, f"the report {text!r} does not say {n!r}"
        return text
    raise AssertionError(f"expected an error report saying {needles}, got {result}")


def datablocks():
    """Every datablock's name, by kind."""
    kinds = ["objects", "lights", "collections", "actions", "meshes", "materials", "images",
             "cameras", "worlds", "node_groups", "textures", "scenes", "curves", "texts"]
    return {k: sorted(x.name for x in getattr(bpy.data, k)) for k in kinds}


def artist_state():
    """What the artist made, as numbers: every object's matrix, every light's settings,
    every collection's objects."""
    state = {}
    for o in bpy.data.objects:
        if o.get("elumination_rig"):
            continue
        state[o.name] = [round(v, 6) for row in o.matrix_world for v in row]
    for l in bpy.data.lights:
        if l.get("elumination_rig"):
            continue
        state["light:" + l.name] = [l.type, round(l.energy, 6), [round(c, 6) for c in l.color],
                                    round(l.shadow_soft_size, 6)]
    for c in bpy.data.collections:
        if c.get("elumination_rig"):
            continue
        state["coll:" + c.name] = sorted(o.name for o in c.objects)
    state["scene-keys"] = sorted(k for k in bpy.context.scene.keys() if k != "elumination")
    return state


def last_rig():
    path = os.path.join(settings().last_run_dir, "rig.gltf")
    assert os.path.isfile(path), f"the last run left no rig file at {path}"
    with open(path) as f:
        return json.load(f), path


def decode_buffer(doc):
    import base64
    return base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])


def accessor(doc, data, i):
    a = doc["accessors"][i]
    assert a["componentType"] == 5126, "elum's animation accessors are floats"
    v = doc["bufferViews"][a["bufferView"]]
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
    base = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    return [struct.unpack_from("<" + "f" * n, data, base + k * 4 * n) for k in range(a["count"])]


def blender_energy(kind, intensity):
    # Blender 3.4's glTF importer, lighting mode "Standard": gltf2_blender_light.py.
    if kind == "directional":
        return intensity / LUMENS_PER_WATT
    return intensity * 4 * math.pi / LUMENS_PER_WATT


def y_up_to_z_up(p):
    return Vector((p[0], -p[2], p[1]))


def render_exr(path, width, height, samples, direct_only=False):
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    sc.cycles.device = "CPU"
    sc.cycles.samples = samples
    sc.cycles.use_denoising = False
    sc.cycles.use_adaptive_sampling = False
    sc.cycles.seed = 7
    sc.render.resolution_x, sc.render.resolution_y = width, height
    sc.render.resolution_percentage = 100
    sc.render.film_transparent = False
    sc.cycles.max_bounces = 0 if direct_only else 4
    sc.render.image_settings.file_format = "OPEN_EXR"
    sc.render.image_settings.color_depth = "32"
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return read_pixels(path)


def save_png(path):
    sc = bpy.context.scene
    sc.render.image_settings.file_format = "PNG"
    sc.render.image_settings.color_mode = "RGB"
    sc.render.image_settings.color_depth = "8"
    bpy.data.images["Render Result"].save_render(path, scene=sc)


def read_pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = numpy.array(img.pixels[:], dtype=numpy.float64).reshape(h, w, 4)
    bpy.data.images.remove(img)
    return px


def luminance(px):
    return 0.2126 * px[..., 0] + 0.7152 * px[..., 1] + 0.0722 * px[..., 2]


def character_mask(width, height):
    """Where char_bust is seen: every other mesh held out, on a transparent film."""
    sc = bpy.context.scene
    held = {}
    for o in sc.objects:
        if o.type == "MESH":
            held[o.name] = o.is_holdout
            o.is_holdout = o.name != "char_bust"
    sc.render.film_transparent = True
    sc.cycles.samples = 4
    sc.render.resolution_x, sc.render.resolution_y = width, height
    sc.render.image_settings.file_format = "OPEN_EXR"
    path = os.path.join(OUT, "mask.exr")
    sc.render.filepath = path
    bpy.ops.render.render(write_still=True)
    for name, h in held.items():
        sc.objects[name].is_holdout = h
    sc.render.film_transparent = False
    return read_pixels(path)[..., 3] > 0.5


def make_clip():
    """A 2 s, 10 fps clip of real renders (fixtures/bench/light: the key moves between
    shots; brick, then plaster): four shots of 0.5 s, so three hard cuts, at 0.5, 1 and
    1.5 s."""
    path = os.path.join(OUT, "clip.mp4")
    if os.path.isfile(path):
        return path
    listing = os.path.join(OUT, "clip.txt")
    with open(listing, "w") as f:
        for frame in ("brick_00", "brick_03", "plaster_06", "plaster_09"):
            for _ in range(5):
                f.write(f"file '{os.path.join(BENCH, frame + '.png')}'\nduration 0.1\n")
        f.write(f"file '{os.path.join(BENCH, 'plaster_09.png')}'\n")
    done = subprocess.run(["ffmpeg", "-hide_banner", "-loglevel", "error", "-y", "-f", "concat",
                           "-safe", "0", "-i", listing, "-vf", "fps=10,scale=256:-2", "-c:v",
                           "libx264", "-preset", "ultrafast", "-pix_fmt", "yuv420p", "-crf", "20",
                           path], capture_output=True, text=True)
    assert done.returncode == 0, f"ffmpeg could not make the test clip: {done.stderr}"
    return path


def send_raw(port, payload, read=True):
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        try:
            s.sendall(payload)
            s.shutdown(socket.SHUT_WR)
        except OSError:
            pass  # refused before everything was sent
        answer = b""
        while read:
            chunk = s.recv(4096)
            if not chunk:
                break
            answer += chunk
        return answer.decode().strip()
    finally:
        s.close()

# ---------------------------------------------------------------- set-up


def setup():
    scripts = bpy.utils.user_resource("SCRIPTS")
    env = os.environ.get("BLENDER_USER_SCRIPTS", "")
    assert env and os.path.abspath(scripts) == os.path.abspath(env), (
        "set BLENDER_USER_SCRIPTS to an empty temporary directory: the tests install the "
        f"add-on there, not into {scripts}")
    installed = os.path.join(scripts, "addons", "elumination")
    if os.path.islink(installed):
        os.unlink(installed)  # an earlier run's link to the repository (never rmtree through it)
    assert not os.path.exists(installed), f"{installed} exists: use an empty BLENDER_USER_SCRIPTS"
    bpy.context.preferences.use_preferences_save = False
    os.makedirs(OUT, exist_ok=True)
    assert os.access(ELUM, os.X_OK), f"no elum binary at {ELUM} (--elum PATH)"


def build_room():
    """The room as an artist's .blend: the Blender-made GLB imported, its camera the
    scene's, a tiny Cycles render."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_enable(module="elumination")
    bpy.ops.import_scene.gltf(filepath=ROOM)
    sc = bpy.context.scene
    sc.camera = bpy.data.objects["cam_main"]
    sc.render.resolution_x, sc.render.resolution_y = 64, 36
    sc.render.fps = 24
    sc.frame_start = 1
    bpy.ops.wm.save_as_mainfile(filepath=BLEND)

# ---------------------------------------------------------------- tests


def test_installs_from_zip_and_from_folder():
    addons = os.path.join(bpy.utils.user_resource("SCRIPTS"), "addons")
    zip_path = os.path.join(OUT, "elumination-blender.zip")
    done = subprocess.run([os.path.join(ROOT, "scripts", "blender-addon-zip.sh"), zip_path],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"scripts/blender-addon-zip.sh failed: {done.stderr}"
    assert bpy.ops.preferences.addon_install(filepath=zip_path) == {"FINISHED"}
    installed = os.path.join(addons, "elumination")
    assert os.path.isfile(os.path.join(installed, "__init__.py")), f"nothing installed in {installed}"
    addon_utils.modules_refresh()
    bpy.ops.preferences.addon_enable(module="elumination")
    mod = sys.modules["elumination"]
    assert os.path.realpath(mod.__file__).startswith(os.path.realpath(installed)), mod.__file__
    assert mod.bl_info["blender"] == (3, 4, 0)
    for op in ("light_from_reference", "clear_rig", "live_link"):
        assert hasattr(bpy.ops.elumination, op), f"no operator elumination.{op}"
    bpy.ops.preferences.addon_disable(module="elumination")
    shutil.rmtree(installed)
    # From the repository's folder, as a developer installs it (a link in scripts/addons).
    os.symlink(os.path.join(ROOT, "integrations", "blender", "elumination"), installed)
    addon_utils.modules_refresh()
    bpy.ops.preferences.addon_enable(module="elumination")
    mod = sys.modules["elumination"]
    assert os.path.realpath(mod.__file__) == os.path.join(
        ROOT, "integrations", "blender", "elumination", "__init__.py"), mod.__file__
    assert "VIEW3D_PT_elumination" in dir(bpy.types), "no panel registered"
    assert bpy.types.VIEW3D_PT_elumination.bl_category == "Elumination"


def test_adds_a_rig_of_lights_and_leaves_the_artists_alone():
    open_room()
    before = artist_state()
    lights = light_from(STILL)
    assert len(lights) >= 2, f"a rig of {len(lights)} lights"
    assert all(o.type == "LIGHT" for o in lights), [o.type for o in lights]
    assert rig_collection()[0].name == "elumination_rig"
    roles = sorted(o["elumination_role"] for o in lights)
    assert "key" in roles and "fill" in roles, roles
    after = artist_state()
    changed = [k for k in before if before[k] != after.get(k)]
    assert not changed and set(before) == set(after), f"the artist's data changed: {changed}"
    assert bpy.data.objects["lgt_lamp"].data.energy == 400.0


def test_a_second_run_replaces_the_rig():
    open_room()
    s = settings()
    # Light from opposite sides (θ 200, then θ 20): the fit turns a key at most 60° from
    # the asked angle, so a re-made rig has its key on the other side.
    s.use_theta, s.theta = True, 200.0
    first = {o.name: tuple(o.location) for o in light_from(STILL)}
    s.theta = 20.0
    second = light_from(STILL)
    s.use_theta = False
    names = sorted(o.name for o in second)
    assert names == sorted(first), f"names {names} after a second run, {sorted(first)} before"
    assert not any("." in n for n in names), names
    artist_lights = [l for l in bpy.data.lights if not l.get("elumination_rig")]
    assert len(bpy.data.lights) == len(artist_lights) + len(second), \
        f"{len(bpy.data.lights)} lights in the file, {len(second)} in the rig"
    assert len([c for c in bpy.data.collections if c.get("elumination_rig")]) == 1
    key = bpy.data.objects["key"]
    moved = (Vector(key.location) - Vector(first["key"])).length
    assert moved > 0.2, f"θ 200 → 20 moved the key by only {moved:.3f} m: the rig was not re-made"


def test_clear_rig_removes_exactly_what_was_added():
    open_room()
    before, artist = datablocks(), artist_state()
    light_from(STILL)
    assert datablocks() != before
    assert bpy.ops.elumination.clear_rig() == {"FINISHED"}
    assert datablocks() == before, {k: (before[k], v) for k, v in datablocks().items() if before[k] != v}
    assert artist_state() == artist
    light_from(make_clip())
    assert bpy.ops.elumination.clear_rig() == {"FINISHED"}
    assert datablocks() == before, {k: (before[k], v) for k, v in datablocks().items() if before[k] != v}
    # Clearing again removes nothing.
    assert bpy.ops.elumination.clear_rig() == {"FINISHED"}
    assert datablocks() == before


def test_units_follow_blenders_gltf_importer():
    open_room()
    lights = light_from(STILL)
    doc, path = last_rig()
    defs = doc["extensions"]["KHR_lights_punctual"]["lights"]
    nodes = {n["name"]: n for n in doc["nodes"] if "extensions" in n}
    ours = {}
    for o in lights:
        d = defs[nodes[o.name]["extensions"]["KHR_lights_punctual"]["light"]]
        want = blender_energy(d["type"], d["intensity"])
        assert abs(o.data.energy - want) <= 1e-5 * want, \
            f"{o.name}: {o.data.energy} W, the formula gives {want} W from {d['intensity']} cd"
        if d["type"] == "spot":
            outer, inner = d["spot"]["outerConeAngle"], d["spot"]["innerConeAngle"]
            assert abs(o.data.spot_size - 2 * outer) < 1e-5, (o.data.spot_size, outer)
            assert abs(o.data.spot_blend - (1 - inner / outer)) < 1e-5, (o.data.spot_blend, inner, outer)
        assert all(abs(a - b) < 1e-6 for a, b in zip(o.data.color, d["color"])), (o.data.color[:], d["color"])
        ours[o.name] = (o.data.type, o.data.energy, o.data.spot_size, o.data.spot_blend,
                        tuple(o.data.color), Vector(o.matrix_world.translation),
                        (o.matrix_world.to_3x3() @ Vector((0, 0, -1))).normalized())
    # Blender's own importer, on the same file, in an empty file.
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_enable(module="elumination")
    bpy.ops.import_scene.gltf(filepath=path)
    for name, (kind, energy, size, blend, colour, at, aim) in ours.items():
        o = bpy.data.objects[name]
        assert o.data.type == kind, (name, o.data.type, kind)
        assert abs(o.data.energy - energy) <= 1e-4 * energy, (name, o.data.energy, energy)
        if kind == "SPOT":
            assert abs(o.data.spot_size - size) < 1e-5 and abs(o.data.spot_blend - blend) < 1e-5
        assert (o.matrix_world.translation - at).length < 1e-4, (name, o.matrix_world.translation, at)
        theirs = (o.matrix_world.to_3x3() @ Vector((0, 0, -1))).normalized()
        assert theirs.angle(aim) < 1e-3, f"{name} aims {aim}, the importer's {theirs}"
        assert all(abs(a - b) < 1e-6 for a, b in zip(o.data.color, colour))


def test_a_light_size_gives_disk_area_lights_of_the_files_size():
    open_room()
    s = settings()
    s.use_light_size, s.light_size = True, 15.0
    try:
        lights = light_from(STILL)
    finally:
        s.use_light_size = False
    doc, _ = last_rig()
    defs = doc["extensions"]["KHR_lights_punctual"]["lights"]
    nodes = {n["name"]: n for n in doc["nodes"] if "extensions" in n}
    disks = 0
    for o in lights:
        node = nodes[o.name]
        d = defs[node["extensions"]["KHR_lights_punctual"]["light"]]
        if d["type"] == "directional":
            continue
        size = node["extras"]["areaSize"]
        assert o.data.type == "AREA" and o.data.shape == "DISK", (o.name, o.data.type)
        assert abs(o.data.size - size) < 1e-5, (o.name, o.data.size, size)
        # 15 degrees seen from the target: 2 d tan 7.5 degrees.
        target = Vector(y_up_to_z_up(node["extras"]["target"]))
        dist = (o.matrix_world.translation - target).length
        assert abs(size - 2 * dist * math.tan(math.radians(7.5))) < 1e-3, (o.name, size, dist)
        # The same light on the axis: W = cd x 4 / 683 for an area light.
        want = d["intensity"] * 4.0 / 683.0
        assert abs(o.data.energy - want) <= 1e-5 * want, (o.name, o.data.energy, want)
        disks += 1
    assert disks >= 2, disks


def test_render_is_brighter_with_the_rig_beside_the_lamp():
    open_room()
    w, h = 64, 36
    mask = character_mask(w, h)
    assert mask.sum() > 40, f"the character covers only {mask.sum()} pixels"

    def mean():
        px = render_exr(os.path.join(OUT, "r.exr"), w, h, 8)
        return float(luminance(px)[mask].mean())

    lamp = mean()
    save_png(os.path.join(OUT, "before.png"))
    light_from(STILL)
    both = mean()
    save_png(os.path.join(OUT, "after.png"))
    bpy.data.objects["lgt_lamp"].hide_render = True
    rig_only = mean()
    bpy.data.objects["lgt_lamp"].hide_render = False
    print(f"  character mean linear luminance: lamp {lamp:.4f}, lamp + rig {both:.4f} "
          f"({both / lamp:.2f}x), rig alone {rig_only:.4f}")
    assert lamp > 0.02, f"the lamp alone gives {lamp}"
    assert both >= 1.2 * lamp, f"the rig raised the character from {lamp:.4f} to only {both:.4f}"
    assert both >= 1.05 * rig_only, f"the lamp adds nothing beside the rig: {rig_only:.4f} vs {both:.4f}"


def test_cycles_matches_elum_render_of_the_same_rig():
    """The issue-12 cross-check's tolerance: direct light, hard shadows; the luminances,
    each over its mean, correlate at 0.95 or more, and the means' ratio is 683 within 10 %."""
    open_room()
    w, h = 160, 90
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = w, h
    light_from(STILL)
    scene_glb = os.path.join(settings().last_run_dir, "scene.glb")
    ours_exr = os.path.join(OUT, "elum.exr")
    # The same rig as the add-on's: the artist's lamp kept as it is (the add-on's default).
    done = elum("render", "--scene", scene_glb, "--from", STILL, "--scene-lights", "keep",
                "--size", f"{w}x{h}", "--samples", "16", "-o", ours_exr)
    assert done.returncode == 0, done.stderr
    for l in bpy.data.lights:
        l.shadow_soft_size = 0.0
    theirs = luminance(render_exr(os.path.join(OUT, "cycles.exr"), w, h, 32, direct_only=True))
    ours = luminance(read_pixels(ours_exr))
    assert ours.shape == theirs.shape, (ours.shape, theirs.shape)
    ratio = ours.mean() / theirs.mean()
    a, b = (ours / ours.mean()).ravel(), (theirs / theirs.mean()).ravel()
    r = float(numpy.corrcoef(a, b)[0, 1])
    print(f"  cross-check: elum {ours.mean():.2f} cd/m2 / Cycles {theirs.mean():.5f} = {ratio:.1f} "
          f"(683 expected), correlation per pixel {r:.4f}")
    assert abs(ratio / LUMENS_PER_WATT - 1) <= 0.10, f"ratio of the means {ratio:.1f} is not 683 within 10 %"
    assert r >= 0.95, f"per-pixel correlation {r:.4f}"


def test_a_clip_gives_keyframes_over_its_span():
    open_room()
    sc = bpy.context.scene
    fps = sc.render.fps / sc.render.fps_base
    lights = light_from(make_clip())
    assert len(settings().alternative_list) == 0, "a track listed as alternatives"
    doc, _ = last_rig()
    data = decode_buffer(doc)
    anim = doc["animations"][0]
    cuts = doc["scenes"][0]["extras"]["cuts"]
    assert cuts == [0.5, 1.0, 1.5], f"the clip's cuts read as {cuts}"
    times = [t[0] for t in accessor(doc, data, anim["samplers"][0]["input"])]
    keys = [t for t in times if not any(abs(t - (c - CUT_HOLD)) < 2e-4 for c in cuts)]
    frames = [sc.frame_start + t * fps for t in keys]
    assert frames[0] == sc.frame_start and abs(frames[-1] - (sc.frame_start + 47)) < 1e-3, frames
    cut_frames = [sc.frame_start + c * fps for c in cuts]
    nodes = {i: n for i, n in enumerate(doc["nodes"])}
    defs = doc["extensions"]["KHR_lights_punctual"]["lights"]
    for o in lights:
        act, lact = o.animation_data.action, o.data.animation_data.action
        paths = {(fc.data_path, fc.array_index) for fc in act.fcurves}
        assert paths == {("location", i) for i in range(3)} | {("rotation_quaternion", i) for i in range(4)}, paths
        lpaths = {fc.data_path for fc in lact.fcurves}
        assert {"energy", "color"} <= lpaths, lpaths
        for fc in list(act.fcurves) + list(lact.fcurves):
            got = [kp.co[0] for kp in fc.keyframe_points]
            assert len(got) == len(frames) and all(abs(a - b) < 1e-3 for a, b in zip(got, frames)), \
                f"{o.name} {fc.data_path}: keys at {got[:5]}..., the track's at {frames[:5]}..."
            for k, kp in enumerate(fc.keyframe_points):
                before_cut = k + 1 < len(frames) and any(frames[k] < c <= frames[k + 1] + 1e-6 for c in cut_frames)
                want = "CONSTANT" if before_cut else "LINEAR"
                assert kp.interpolation == want, f"{o.name} {fc.data_path} key {k} at frame {frames[k]}: {kp.interpolation}"
        # Values: the glTF samples, decoded here, in Blender's units and axes.
        node = next(i for i, n in nodes.items() if n.get("name") == o.name and "extensions" in n)
        light_index = nodes[node]["extensions"]["KHR_lights_punctual"]["light"]
        kind = defs[light_index]["type"]
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            vals = accessor(doc, data, s["output"])
            vals = [v for t, v in zip(times, vals) if t in keys]
            t = ch["target"]
            if t.get("node") == node and t["path"] == "translation":
                fcs = sorted((fc for fc in act.fcurves if fc.data_path == "location"), key=lambda f: f.array_index)
                for k, v in enumerate(vals):
                    want = y_up_to_z_up(v)
                    got = Vector([fc.keyframe_points[k].co[1] for fc in fcs])
                    assert (got - want).length < 1e-5, (o.name, k, got, want)
            ptr = t.get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer", "")
            if ptr == f"/extensions/KHR_lights_punctual/lights/{light_index}/intensity":
                fc = next(fc for fc in lact.fcurves if fc.data_path == "energy")
                for k, v in enumerate(vals):
                    want = blender_energy(kind, v[0])
                    assert abs(fc.keyframe_points[k].co[1] - want) <= 1e-5 * max(want, 1e-9), (o.name, k, want)
    # Inside a shot the light blends; across a cut it holds, then switches on the cut.
    key = bpy.data.objects["key"]
    fx = next(fc for fc in key.animation_data.action.fcurves if fc.data_path == "location" and fc.array_index == 0)
    kp = fx.keyframe_points
    cut_key = next(k for k in range(len(frames) - 1) if frames[k] < cut_frames[1] <= frames[k + 1])
    mid = (frames[cut_key] + frames[cut_key + 1]) / 2
    assert abs(fx.evaluate(mid) - kp[cut_key].co[1]) < 1e-6, "the value blends across a cut"
    jump = abs(kp[cut_key + 1].co[1] - kp[cut_key].co[1])
    inside = (frames[2] + frames[3]) / 2
    assert abs(fx.evaluate(inside) - (kp[2].co[1] + kp[3].co[1]) / 2) < 1e-5, "not linear inside a shot"
    print(f"  {len(lights)} lights keyed at {len(frames)} frames ({frames[0]:g}-{frames[-1]:g}), "
          f"cuts at frames {[round(c, 2) for c in cut_frames]}; the key's x jumps {jump:.3f} m at the second")


def test_live_link_applies_only_on_apply():
    open_room()
    from elumination import live
    p = prefs()
    p.live_port, p.live_token, p.live_host = 0, "", "127.0.0.1"
    assert bpy.ops.elumination.live_link(action="START") == {"FINISHED"}
    port = live.link.address[1]
    try:
        s = settings()
        s.use_theta, s.theta = True, 30.0
        light_from(STILL)
        s.use_theta = False
        before = {o.name: tuple(o.location) for o in rig_lights()}
        other = os.path.join(BENCH, "plaster_03.png")
        sent = elum("analyze", other, "--send", f"127.0.0.1:{port}")
        assert sent.returncode == 0 and "ok: 1 analysis" in sent.stderr, sent.stderr
        time.sleep(0.2)
        assert {o.name: tuple(o.location) for o in rig_lights()} == before, "applied before APPLY"
        arrived = live.pending()
        assert arrived is not None and arrived.summary.startswith("1 analysis, first: theta "), arrived
        # What elum makes of the same document, independently.
        doc_path = os.path.join(OUT, "sent.xml")
        assert elum("analyze", other, "-o", doc_path).returncode == 0
        assert bpy.ops.elumination.live_link(action="APPLY") == {"FINISHED"}
        scene_glb = os.path.join(settings().last_run_dir, "scene.glb")
        want_path = os.path.join(OUT, "want.gltf")
        # With the flags the add-on passes: the artist's lights kept at their own level.
        done = elum("rig", "--scene", scene_glb, "--lighting", doc_path, "-o", want_path, "--lights-only",
                    "--scene-lights", "keep")
        assert done.returncode == 0, done.stderr
        with open(want_path) as f:
            want = {n["name"]: n for n in json.load(f)["nodes"] if "extensions" in n}
        for o in rig_lights():
            at = y_up_to_z_up(want[o.name]["translation"])
            assert (o.matrix_world.translation - at).length < 1e-4, (o.name, o.matrix_world.translation, at)
        after = {o.name: Vector(o.location) for o in rig_lights()}
        assert sorted(after) == sorted(want), (sorted(after), sorted(want))
        assert set(after) != set(before) or any((Vector(before[n]) - at).length > 0.05
                                               for n, at in after.items()), "APPLY left the rig as it was"
        assert live.pending() is None
        expect_error(lambda: bpy.ops.elumination.live_link(action="APPLY"), "no new lighting has arrived")
        # The studio's limits: size, garbage, idle senders.
        big = send_raw(port, b"<" + b"x" * (17 * 1024 * 1024))
        assert big == "error: the document is larger than 16 MiB", big
        junk = send_raw(port, b"\x89PNG not a light document")
        assert junk.startswith("error: is neither light XML"), junk
        t0 = time.monotonic()
        idle = socket.create_connection(("127.0.0.1", port), timeout=10)
        idle.sendall(b"<Lighting")
        answer = idle.recv(4096).decode().strip()
        idle.close()
        waited = time.monotonic() - t0
        assert answer.startswith("error: no data for 5 s") and 4.5 < waited < 8, (answer, waited)
        assert live.pending() is None, "a refused document was kept"
    finally:
        bpy.ops.elumination.live_link(action="STOP")
    # A token, as the studio has it.
    p.live_token = "s3cret-token"
    assert bpy.ops.elumination.live_link(action="START") == {"FINISHED"}
    port = live.link.address[1]
    try:
        no = elum("analyze", STILL, "--send", f"127.0.0.1:{port}")
        assert no.returncode != 0 and "unauthorised" in no.stderr, no.stderr
        wrong = elum("analyze", STILL, "--send", f"127.0.0.1:{port}", "--token", "other")
        assert wrong.returncode != 0 and "unauthorised" in wrong.stderr, wrong.stderr
        assert live.pending() is None
        yes = elum("analyze", STILL, "--send", f"127.0.0.1:{port}", "--token", "s3cret-token")
        assert yes.returncode == 0, yes.stderr
        assert live.pending() is not None
    finally:
        bpy.ops.elumination.live_link(action="STOP")
        p.live_token = ""
    # Any address but loopback needs a token.
    p.live_host = "0.0.0.0"
    expect_error(lambda: bpy.ops.elumination.live_link(action="START"), "token")
    p.live_host = "127.0.0.1"
    assert live.link is None


def test_missing_elum_is_reported_with_the_fix():
    open_room()
    before = datablocks()
    p = prefs()
    p.elum_path = "/nonexistent/elum"
    expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=STILL),
                 "elum not found", "elum_path", "/nonexistent/elum", "Preferences")
    p.elum_path = ""
    path, home = os.environ["PATH"], os.environ.get("HOME")
    os.environ["PATH"] = "/usr/bin:/bin"
    os.environ["HOME"] = OUT
    try:
        assert shutil.which("elum") is None, "an elum on /usr/bin:/bin: cannot test"
        expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=STILL),
                     "elum not found on PATH", "cargo install", "elum path")
    finally:
        os.environ["PATH"] = path
        if home is not None:
            os.environ["HOME"] = home
    assert datablocks() == before, "a failed run left something behind"
    assert settings().last_error.startswith("elum not found")


def test_bad_input_is_one_clear_report():
    open_room()
    light_from(STILL)
    kept = sorted(o.name for o in rig_lights())
    missing = os.path.join(OUT, "nowhere.jpg")
    expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=missing),
                 missing, "no such file")
    junk = os.path.join(OUT, "junk.jpg")
    with open(junk, "wb") as f:
        f.write(b"\x00\x01 this is not an image at all" * 10)
    text = expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=junk), "elum: ", junk)
    assert "\n" not in text.strip(), f"more than one line: {text!r}"
    assert sorted(o.name for o in rig_lights()) == kept, "a failed run touched the rig"
    # No camera.
    bpy.data.objects.remove(bpy.data.objects["cam_main"])
    expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=STILL), "elum: ", "camera")
    # No character.
    open_room()
    bust = bpy.data.objects["char_bust"]
    bust.name = bust.data.name = "bust"  # elum knows a character by its name's prefix
    expect_error(lambda: bpy.ops.elumination.light_from_reference(filepath=STILL), "elum: ", "character")
    # No reference at all.
    open_room()
    settings().reference = ""
    expect_error(lambda: bpy.ops.elumination.light_from_reference(), "no reference")


def test_alternatives_are_listed_and_switch_without_a_new_run():
    open_room()
    s = settings()
    s.alternatives = 3
    light_from(STILL)
    assert [a.rank for a in s.alternative_list] == [1, 2, 3], [a.rank for a in s.alternative_list]
    first = {o.name: Vector(o.location) for o in rig_lights()}
    assert bpy.ops.elumination.use_alternative(rank=2) == {"FINISHED"}
    second = {o.name: Vector(o.location) for o in rig_lights()}
    doc, _ = last_rig()
    group = next(n for n in doc["nodes"] if n.get("name") == "alternative_2")
    want = {doc["nodes"][c]["name"]: y_up_to_z_up(doc["nodes"][c]["translation"]) for c in group["children"]}
    for name, at in second.items():
        assert (at - want[name]).length < 1e-4, (name, at, want[name])
    assert set(first) != set(second) or any((first[n] - second[n]).length > 1e-3 for n in second), \
        "alternative 2 = alternative 1"
    assert s.alternative_index == 1
    expect_error(lambda: bpy.ops.elumination.use_alternative(rank=7), "3 alternative")

def test_fit_my_lights_scales_them_only_by_a_reported_factor():
    """`--scene-lights fit` comes from another change to elum rig: with an elum that lacks
    it, the option keeps the artist's lights (and says so); a factor the rig reports
    scales them, and Clear rig puts them back."""
    open_room()
    from elumination import rig_build, run
    lamp = bpy.data.objects["lgt_lamp"].data
    settings().fit_scene_lights = True
    has_flag = "--scene-lights" in subprocess.run([ELUM, "rig", "--help"], capture_output=True,
                                                  text=True).stdout
    light_from(STILL)
    if not has_flag:
        assert lamp.energy == 400.0, f"the lamp changed to {lamp.energy} W with no fit reported"
    assert rig_build.scene_light_factor({"asset": {"extras": {"sceneLights": {"factor": 0.5}}}}) == 0.5
    assert rig_build.scene_light_factor({"asset": {"extras": {"elumination": {"sceneLightScale": 2}}}}) == 2.0
    assert rig_build.scene_light_factor({"asset": {"extras": {"sceneLights": {"factor": -1}}}}) is None
    assert rig_build.scene_light_factor({"asset": {}}) is None
    energy = lamp.energy
    rig = {o.name: o.data.energy for o in rig_lights()}
    run.scale_scene_lights(bpy.context.scene, 0.5)
    assert abs(lamp.energy - energy * 0.5) < 1e-6, lamp.energy
    assert {o.name: o.data.energy for o in rig_lights()} == rig, "the fit scaled the rig's lights"
    assert bpy.ops.elumination.clear_rig() == {"FINISHED"}
    assert lamp.energy == energy, f"Clear rig left the lamp at {lamp.energy} W"


# ---------------------------------------------------------------- runner


def main():
    setup()
    tests = [(n, f) for n, f in globals().items() if n.startswith("test_") and callable(f)]
    install = tests[0]
    assert install[0] == "test_installs_from_zip_and_from_folder"
    if ONLY:
        tests = [(n, f) for n, f in tests if any(o in n for o in ONLY)]
    failed = []
    t_all = time.monotonic()
    if install not in tests:
        install[1]()  # every other test needs the add-on installed
    if os.path.isfile(BLEND):
        os.remove(BLEND)
    for name, f in tests:
        t0 = time.monotonic()
        try:
            if name != install[0] and not os.path.isfile(BLEND):
                build_room()
            f()
            print(f"ok   {name} ({time.monotonic() - t0:.1f} s)", flush=True)
        except Exception:
            failed.append(name)
            print(f"FAIL {name} ({time.monotonic() - t0:.1f} s)\n{traceback.format_exc()}", flush=True)
    print(f"{len(tests) - len(failed)} passed, {len(failed)} failed in "
          f"{time.monotonic() - t_all:.1f} s{': ' + ', '.join(failed) if failed else ''}", flush=True)
    sys.exit(1 if failed else 0)


main()
