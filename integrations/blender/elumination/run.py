# One "light from reference" run, in three parts: `Run(...)` on the main thread exports the
# open scene with Blender's own glTF exporter and lines up the elum processes; the
# processes run (blocking for scripts, polled by a modal operator in the UI); `finish` on
# the main thread replaces the rig collection with the new rig's lights.

import atexit
import json
import os
import shutil
import tempfile
import time

import bpy

from . import elum_cli, gltf_io, rig_build
from .elum_cli import ElumError

_work_dirs = set()


@atexit.register
def _remove_work_dirs():
    for d in list(_work_dirs):
        shutil.rmtree(d, ignore_errors=True)


def forget_work_dir(path):
    if path and path in _work_dirs:
        shutil.rmtree(path, ignore_errors=True)
        _work_dirs.discard(path)


def preferences(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def elum_path(context):
    prefs = preferences(context)
    return elum_cli.find_elum(prefs.elum_path if prefs else "")


def _numpy_bool():
    # Debian's numpy removed np.bool, which Blender 3.4's bundled glTF add-on still uses.
    try:
        import numpy
        if "bool" not in vars(numpy):
            numpy.bool = bool
    except ImportError:
        pass


def export_scene(context, path):
    """The open scene as GLB through Blender's glTF exporter (+Y up, cameras, lights, what
    renders, modifiers applied), then marked for elum: the scene's camera is the active one,
    and the lights of an earlier rig are not the scene's."""
    _numpy_bool()
    scene = context.scene
    try:
        result = bpy.ops.export_scene.gltf(
            filepath=path, check_existing=False, export_format="GLB", use_active_scene=True,
            use_renderable=True, export_cameras=True, export_lights=True, export_yup=True,
            export_apply=True, export_extras=True, export_animations=False)
    except Exception as e:  # the exporter's own failures, one line
        raise ElumError(f"Blender's glTF exporter failed on the scene '{scene.name}': "
                        f"{str(e).strip().splitlines()[-1] if str(e).strip() else e}") from None
    if "FINISHED" not in result or not os.path.isfile(path):
        raise ElumError(f"Blender's glTF exporter did not write the scene '{scene.name}'")
    ours = {o.name for o in rig_build.rig_objects(scene)}
    camera = scene.camera.name if scene.camera is not None else None
    gltf_io.patch_export(path, camera, ours)


def tweak_flags(s):
    flags = []
    if s.setup == "THREE_POINT":
        flags += ["--setup", "three-point"]
    elif s.setup == "CROSS_KEYS":
        flags += ["--setup", "cross-keys"]
    if s.use_key_fill_ratio:
        flags += ["--key-fill-ratio", f"{s.key_fill_ratio:g}"]
    if s.use_theta:
        flags += ["--theta", f"{s.theta:g}"]
    if s.use_beta:
        flags += ["--beta", f"{s.beta:g}"]
    if s.use_light_size:
        flags += ["--light-size", f"{s.light_size:g}"]
    for use, value, flag in ((s.use_key_colour, s.key_colour, "--key-colour"),
                             (s.use_fill_colour, s.fill_colour, "--fill-colour"),
                             (s.use_back_colour, s.back_colour, "--back-colour")):
        if use:
            flags += [flag, "#" + "".join(f"{round(max(0.0, min(1.0, c)) * 255):02x}" for c in value)]
    return flags


def scene_fps(scene):
    return scene.render.fps / (scene.render.fps_base or 1.0)


def restore_scaled_lights(scene):
    """Undoes a `--scene-lights fit` scale the add-on applied to the artist's lights."""
    s = scene.elumination
    if not s.scaled_lights:
        return 0
    try:
        record = json.loads(s.scaled_lights)
    except ValueError:
        record = {}
    n = 0
    for name, original in record.items():
        light = bpy.data.lights.get(name)
        if light is not None:
            light.energy = original
            n += 1
    s.scaled_lights = ""
    return n


class Run:
    def __init__(self, context, reference=None, lighting=None):
        self.scene = context.scene
        s = self.scene.elumination
        self.elum = elum_path(context)
        if lighting:
            self.reference = lighting
            self.kind = "lighting"
        else:
            ref = reference if reference else s.reference
            if not ref:
                raise ElumError("no reference: choose a still or a clip in the Elumination "
                                "panel (Reference), or pass filepath=")
            self.reference = os.path.abspath(bpy.path.abspath(ref))
            self.kind = elum_cli.reference_kind(self.reference)
        self.work = tempfile.mkdtemp(prefix="elumination-")
        _work_dirs.add(self.work)
        try:
            self.scene_glb = os.path.join(self.work, "scene.glb")
            self.rig_path = os.path.join(self.work, "rig.gltf")
            restore_scaled_lights(self.scene)
            export_scene(context, self.scene_glb)
            extra = []
            flags = elum_cli.rig_flags(self.elum)
            self.fit_asked = s.fit_scene_lights
            self.fit_note = ""
            if s.fit_scene_lights:
                if "--scene-lights" in flags:
                    extra += ["--scene-lights", "fit"]
                else:
                    self.fit_note = "this elum has no --scene-lights: your lights are kept as they are"
            elif "--scene-lights" in flags:
                # The artist's lights stay as they are, so the fit must count them at
                # their own level (elum's default, fit, would lower them).
                extra += ["--scene-lights", "keep"]
            self.fps = scene_fps(self.scene)
            self.frame_start = self.scene.frame_start
            steps = elum_cli.rig_steps(self.elum, self.scene_glb, self.reference, self.kind,
                                       self.rig_path, self.work, tweak_flags(s),
                                       s.alternatives, self.fps, extra)
            self.job = elum_cli.Job(steps, self.work)
        except Exception:
            forget_work_dir(self.work)
            raise
        self.started = time.monotonic()

    def run_blocking(self):
        try:
            self.job.run()
        except Exception:
            forget_work_dir(self.work)
            raise

    def cancel(self):
        self.job.cancel()
        forget_work_dir(self.work)

    def finish(self, context):
        """Replaces the rig with the new one; the message for the report."""
        scene = self.scene
        s = scene.elumination
        try:
            rig = gltf_io.Gltf(self.rig_path)
        except gltf_io.GltfError as e:
            forget_work_dir(self.work)
            raise ElumError(str(e)) from None
        rig_build.clear(scene)
        summary = apply_rig(scene, rig, 0, self.frame_start, self.fps, self.reference)
        previous = s.last_run_dir
        s.last_run_dir = self.work
        s.last_reference = self.reference
        if previous and previous != self.work:
            forget_work_dir(previous)
        s.alternative_list.clear()
        for rank, score, setup, ratio in ([] if summary.get("track") else rig_build.alternatives(rig.doc)):
            a = s.alternative_list.add()
            a.rank, a.score, a.setup, a.key_fill_ratio = rank, score, setup, ratio
        s.alternative_index = 0
        notes = []
        factor = rig_build.scene_light_factor(rig.doc)
        if self.fit_asked and factor is not None:
            notes.append(scale_scene_lights(scene, factor))
        elif self.fit_note:
            notes.append(self.fit_note)
        msg = describe(summary, os.path.basename(self.reference), time.monotonic() - self.started)
        if summary["collection"] != rig_build.RIG_NAME:
            notes.append(f"a collection of yours is named {rig_build.RIG_NAME}: the rig is in "
                         f"{summary['collection']}")
        if self.job.warnings:
            notes.append(f"{len(self.job.warnings)} warning(s) from elum, the first: "
                         f"{self.job.warnings[0]}")
        s.status = msg
        s.last_error = ""
        return msg, notes


def apply_rig(scene, rig, alternative_index, frame_start, fps, source):
    return rig_build.build(scene, rig, alternative_index, frame_start, fps, source)


def describe(summary, name, seconds):
    msg = f"{summary['lights']} lights from {name}"
    track = summary.get("track")
    if track:
        msg += (f", keyed over frames {track['first_frame']:g}-{track['last_frame']:g}"
                f" ({len(track['cut_frames'])} cuts)")
    return msg + f" ({seconds:.1f} s)"


def scale_scene_lights(scene, factor):
    """Scales the artist's own lights by the fit's factor, remembering their energies so
    Clear rig (or the next run) puts them back."""
    record = {}
    for obj in scene.objects:
        if obj.type == "LIGHT" and not rig_build.is_ours(obj) and obj.data.name not in record:
            record[obj.data.name] = obj.data.energy
            obj.data.energy *= factor
    scene.elumination.scaled_lights = json.dumps(record)
    return f"your {len(record)} light(s) scaled by {factor:.3g}, as elum's fit reports"
