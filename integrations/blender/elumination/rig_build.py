# The rig glTF elum writes, turned into Blender lights in the collection `elumination_rig`,
# and taken out again. Units follow Blender 3.4's own glTF importer in its default lighting
# mode ("Standard", physical: io_scene_gltf2/blender/imp/gltf2_blender_light.py):
#
#   point, spot:  W    = cd * 4 pi / 683
#   sun:          W/m2 = lux / 683
#   spot size     = 2 * outerConeAngle,  spot blend = 1 - innerConeAngle / outerConeAngle
#
# A rig node whose extras give an emitter size (`areaSize`, metres) becomes a disk area
# light of that size with W = cd * 4 / 683 (a Cycles 3.4 area light of P watts has the
# radiant intensity P / 4 W/sr along its normal, measured in fixtures/README.md), so it
# delivers the same light on its axis. elum writes `areaSize` with `--light-size` (the panel's
# Light size tweak); without it every rig light is a punctual spot, point or sun, as
# KHR_lights_punctual has them.
#
# Axes: glTF is +Y up, Blender +Z up; a point (x, y, z) is (x, -z, y) in Blender, which is a
# +90 degree turn about X. glTF lights and Blender lights both shine down their local -Z,
# so a light's Blender rotation is that turn times its glTF rotation.

import math

import bpy
from mathutils import Matrix, Quaternion, Vector

from . import gltf_io

LUMENS_PER_WATT = 683.0
RIG_NAME = "elumination_rig"
TAG = "elumination_rig"      # custom property on everything the add-on makes
TAG_VALUE = 1
CUT_HOLD = 1e-3              # elum writes the outgoing state this long before a cut
Y_UP_TO_Z_UP = Quaternion((math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0))
Y_UP_TO_Z_UP_M = Y_UP_TO_Z_UP.to_matrix().to_4x4()
KELVIN_KEYS = ("kelvin", "colourTemperature", "colorTemperature", "cct")
AREA_SIZE_KEYS = ("areaSize", "emitterSize")


def energy(kind, intensity, area=False):
    """Blender's light energy for a KHR_lights_punctual intensity (candela; lux for a
    directional light), as Blender's glTF importer computes it."""
    if kind == "directional":
        return intensity / LUMENS_PER_WATT
    if area:
        return intensity * 4.0 / LUMENS_PER_WATT
    return intensity * 4.0 * math.pi / LUMENS_PER_WATT


def spot_shape(spot):
    outer = spot.get("outerConeAngle", math.pi / 4)
    inner = spot.get("innerConeAngle", 0.0)
    size = 2.0 * outer
    blend = 1.0 - inner / outer if outer > 0 else 1.0
    return size, blend


def to_blender_point(p):
    return Vector((p[0], -p[2], p[1]))


def node_matrix(node):
    if "matrix" in node:
        m = node["matrix"]
        return Matrix([[m[c * 4 + r] for c in range(4)] for r in range(4)])
    t = node.get("translation", (0, 0, 0))
    r = node.get("rotation", (0, 0, 0, 1))
    s = node.get("scale", (1, 1, 1))
    return Matrix.LocRotScale(Vector(t), Quaternion((r[3], r[0], r[1], r[2])), Vector(s))


def world_matrices(doc, scene_index):
    """Node index -> (world matrix, parent's world matrix), glTF frame, for the nodes of one
    scene."""
    out = {}
    nodes = doc.get("nodes", [])

    def walk(i, parent):
        world = parent @ node_matrix(nodes[i])
        out[i] = (world, parent)
        for c in nodes[i].get("children", []):
            walk(c, world)

    scenes = doc.get("scenes", [])
    roots = scenes[scene_index].get("nodes", []) if scenes else range(len(nodes))
    for r in roots:
        walk(r, Matrix.Identity(4))
    return out


def alternatives(doc):
    """(rank, score, setup, keyFillRatio) of each scene of a still's rig, best first."""
    out = []
    for i, s in enumerate(doc.get("scenes", [])):
        e = s.get("extras", {}) or {}
        out.append((int(e.get("rank", i + 1)), float(e.get("score", 0.0)),
                    str(e.get("setup", "")), float(e.get("keyFillRatio", 0.0) or 0.0)))
    return out


def scene_light_factor(doc):
    """The one factor `elum rig --scene-lights fit` scaled the scene's own lights by, when
    the rig reports one (asset.extras: `sceneLights.factor` or `.scale`, or a flat
    `sceneLightFactor` / `sceneLightScale`, also under `elumination`); else None."""
    # elum writes `asset.extras.sceneLights.factor` (a --lights-only file) or
    # `asset.extras.elumination.sceneLights.factor` (the user's file with the rig).
    extras = doc.get("asset", {}).get("extras", {}) or {}
    places = [extras, extras.get("elumination", {}) or {}]
    for p in places:
        if not isinstance(p, dict):
            continue
        group = p.get("sceneLights")
        if isinstance(group, dict):
            for k in ("factor", "scale"):
                v = group.get(k)
                if isinstance(v, (int, float)) and math.isfinite(v) and v > 0:
                    return float(v)
        for k in ("sceneLightFactor", "sceneLightScale", "sceneLightsFactor", "sceneLightsScale"):
            v = p.get(k)
            if isinstance(v, (int, float)) and math.isfinite(v) and v > 0:
                return float(v)
    return None


def is_ours(idblock):
    return idblock is not None and idblock.get(TAG) == TAG_VALUE


def rig_collections(scene):
    return [c for c in scene.collection.children if is_ours(c)]


def rig_objects(scene):
    return [o for c in rig_collections(scene) for o in c.objects if is_ours(o)]


def clear(scene):
    """Removes what the add-on added to `scene`: its collection, the lights in it, their
    light datablocks and actions. An object of the artist's that was put into the collection
    is kept (moved to the scene's own collection when that was its only one). Returns the
    number of lights removed."""
    removed = 0
    for coll in rig_collections(scene):
        for obj in list(coll.objects):
            if not is_ours(obj):
                if len(obj.users_collection) == 1:
                    scene.collection.objects.link(obj)
                continue
            data = obj.data
            actions = []
            if obj.animation_data and is_ours(obj.animation_data.action):
                actions.append(obj.animation_data.action)
            if data is not None and data.animation_data and is_ours(data.animation_data.action):
                actions.append(data.animation_data.action)
            bpy.data.objects.remove(obj)
            if data is not None and is_ours(data) and data.users == 0:
                bpy.data.lights.remove(data)
            for a in actions:
                if a.users == 0:
                    bpy.data.actions.remove(a)
            removed += 1
        bpy.data.collections.remove(coll)
    return removed


def _tag(idblock):
    idblock[TAG] = TAG_VALUE
    return idblock


def build(scene, rig, alternative_index=0, frame_start=1, fps=24.0, source=""):
    """Puts the lights of `rig` (a gltf_io.Gltf) into a new collection `elumination_rig` in
    `scene`: the lights of scene `alternative_index` (a still's alternatives), animated when
    the file holds a track. Returns a summary dict."""
    doc = rig.doc
    scenes = doc.get("scenes", [])
    if scenes and not 0 <= alternative_index < len(scenes):
        raise gltf_io.GltfError(f"{rig.path}: has no alternative {alternative_index + 1}")
    defs = rig.lights()
    nodes = doc.get("nodes", [])
    worlds = world_matrices(doc, alternative_index)
    coll = _tag(bpy.data.collections.new(RIG_NAME))
    scene.collection.children.link(coll)

    made = {}  # glTF node index -> Blender object
    by_light = {}  # KHR light index -> Blender object
    for i in sorted(worlds):
        node = nodes[i]
        ref = node.get("extensions", {}).get("KHR_lights_punctual")
        if ref is None:
            continue
        light_index = ref["light"]
        d = defs[light_index]
        extras = node.get("extras", {}) or {}
        lextras = d.get("extras", {}) or {}
        name = node.get("name") or d.get("name") or "light"
        kind = d.get("type", "point")
        intensity = float(d.get("intensity", 1.0))
        area_size = next((extras[k] for k in AREA_SIZE_KEYS
                          if isinstance(extras.get(k), (int, float)) and extras[k] > 0), None)
        btype = {"directional": "SUN", "point": "POINT", "spot": "SPOT"}[kind]
        if area_size is not None and kind != "directional":
            btype = "AREA"
        light = _tag(bpy.data.lights.new(name, btype))
        light.color = d.get("color", (1.0, 1.0, 1.0))[:3]
        light.energy = energy(kind, intensity, area=btype == "AREA")
        if btype == "SPOT":
            light.spot_size, light.spot_blend = spot_shape(d.get("spot", {}))
        if btype == "AREA":
            light.shape = "DISK"
            light.size = float(area_size)
        obj = _tag(bpy.data.objects.new(name, light))
        coll.objects.link(obj)
        world, _ = worlds[i]
        loc, rot, _ = (Y_UP_TO_Z_UP_M @ world).decompose()
        obj.rotation_mode = "QUATERNION"
        obj.location = loc
        obj.rotation_quaternion = rot
        # What the rig says about the light, for the artist and for scripts.
        obj["elumination_role"] = str(extras.get("role", ""))
        obj["elumination_gltf_intensity"] = intensity
        obj["elumination_gltf_unit"] = "lx" if kind == "directional" else "cd"
        if isinstance(extras.get("illuminance"), (int, float)):
            obj["elumination_illuminance_lux"] = float(extras["illuminance"])
        if isinstance(extras.get("target"), list) and len(extras["target"]) == 3:
            obj["elumination_target"] = list(to_blender_point(extras["target"]))
        for k in KELVIN_KEYS:
            v = extras.get(k, lextras.get(k))
            if isinstance(v, (int, float)):
                obj["elumination_kelvin"] = float(v)
                break
        if source:
            obj["elumination_source"] = source
        made[i] = obj
        by_light[light_index] = obj

    summary = {"lights": len(made), "track": None, "collection": coll.name}
    animations = doc.get("animations", [])
    if animations:
        cuts = []
        if scenes:
            cuts = [float(c) for c in (scenes[alternative_index].get("extras", {}) or {}).get("cuts", [])]
        summary["track"] = _animate(rig, animations[0], made, by_light, worlds, cuts,
                                    frame_start, fps)
    return summary


def _pointer_target(channel):
    target = channel.get("target", {})
    ptr = target.get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer", "")
    parts = ptr.strip("/").split("/")
    if len(parts) >= 5 and parts[:3] == ["extensions", "KHR_lights_punctual", "lights"]:
        try:
            return int(parts[3]), "/".join(parts[4:])
        except ValueError:
            return None
    return None


def _animate(rig, animation, made, by_light, worlds, cuts, frame_start, fps):
    """Keyframes for a track: location and rotation on the light objects, energy, colour and
    spot cone on their lights. LINEAR inside shots (glTF's LINEAR samplers, as `elum render`
    plays a track); at a cut, the last key before it is CONSTANT, so the next shot's key
    starts cleanly on the cut (elum's 1 ms hold sample before each cut is that same state and
    is left out)."""
    doc = rig.doc
    samplers = animation.get("samplers", [])
    curves = {}  # Blender object -> {path: (times, values)}
    for ch in animation.get("channels", []):
        s = samplers[ch["sampler"]]
        times = [t[0] for t in rig.accessor(s["input"])]
        values = rig.accessor(s["output"])
        target = ch.get("target", {})
        if target.get("path") in ("translation", "rotation") and target.get("node") in made:
            curves.setdefault(made[target["node"]], {})[target["path"]] = (times, values, target["node"])
        else:
            pt = _pointer_target(ch)
            if pt and pt[0] in by_light:
                curves.setdefault(by_light[pt[0]], {})[pt[1]] = (times, values, None)

    def is_hold(t):
        return any(abs(t - (c - CUT_HOLD)) < 2e-4 for c in cuts)

    defs = rig.lights()
    all_frames = []
    for obj, paths in curves.items():
        light_index = next(k for k, v in by_light.items() if v is obj)
        kind = defs[light_index].get("type", "point")
        area = obj.data.type == "AREA"
        # One time base per object (elum shares one time accessor across samplers).
        times = next(iter(paths.values()))[0]
        keep = [k for k, t in enumerate(times) if not is_hold(t)]
        kt = [times[k] for k in keep]
        frames = [_frame(frame_start + t * fps) for t in kt]
        all_frames += frames
        constant = [any(kt[j] < c <= kt[j + 1] + 1e-6 for c in cuts) if j + 1 < len(kt) else False
                    for j in range(len(kt))]
        obj_action = _tag(bpy.data.actions.new(f"{obj.name}_{RIG_NAME}"))
        obj.animation_data_create().action = obj_action
        light_action = _tag(bpy.data.actions.new(f"{obj.data.name}_light_{RIG_NAME}"))
        obj.data.animation_data_create().action = light_action

        def sample(path):
            if path not in paths:
                return None
            ts, vs, _ = paths[path]
            if len(ts) != len(times):
                return None
            return [vs[k] for k in keep]

        tr = sample("translation")
        if tr is not None:
            _, parent = worlds[paths["translation"][2]]
            pts = [(Y_UP_TO_Z_UP_M @ parent @ Vector(v)).to_3d() for v in tr]
            for axis in range(3):
                _curve(obj_action, "location", axis, frames, [p[axis] for p in pts], constant, "Object Transforms")
        rot = sample("rotation")
        if rot is not None:
            _, parent = worlds[paths["rotation"][2]]
            pq = parent.to_quaternion()
            qs, prev = [], None
            for v in rot:
                q = Y_UP_TO_Z_UP @ pq @ Quaternion((v[3], v[0], v[1], v[2]))
                if prev is not None and prev.dot(q) < 0:
                    q.negate()
                qs.append(q)
                prev = q
            for axis in range(4):
                _curve(obj_action, "rotation_quaternion", axis, frames, [q[axis] for q in qs], constant, "Object Transforms")
        inten = sample("intensity")
        if inten is not None:
            _curve(light_action, "energy", 0, frames, [energy(kind, v[0], area) for v in inten], constant, "Light")
        col = sample("color")
        if col is not None:
            for axis in range(3):
                _curve(light_action, "color", axis, frames, [c[axis] for c in col], constant, "Light")
        outer, inner = sample("spot/outerConeAngle"), sample("spot/innerConeAngle")
        if outer is not None and obj.data.type == "SPOT":
            _curve(light_action, "spot_size", 0, frames, [2 * o[0] for o in outer], constant, "Light")
            if inner is not None:
                _curve(light_action, "spot_blend", 0, frames,
                       [1 - i[0] / o[0] if o[0] > 0 else 1.0 for i, o in zip(inner, outer)],
                       constant, "Light")
    if not all_frames:
        return None
    return {"keys": len(set(round(f, 4) for f in all_frames)), "first_frame": min(all_frames),
            "last_frame": max(all_frames),
            "cut_frames": [_frame(frame_start + c * fps) for c in cuts]}


def _frame(f):
    """A key's frame; on the frame when the track's time (a 32-bit float) is within 0.001
    frame of it (a clip analysed at the scene's rate: `elum analyze --fps`)."""
    r = round(f)
    return float(r) if abs(f - r) < 1e-3 else f


def _curve(action, path, index, frames, values, constant, group):
    fc = action.fcurves.new(path, index=index, action_group=group)
    fc.keyframe_points.add(len(frames))
    co = []
    for f, v in zip(frames, values):
        co += [f, v]
    fc.keyframe_points.foreach_set("co", co)
    for kp, c in zip(fc.keyframe_points, constant):
        kp.interpolation = "CONSTANT" if c else "LINEAR"
        kp.handle_left_type = kp.handle_right_type = "VECTOR"
    fc.update()
    return fc
