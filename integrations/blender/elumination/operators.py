# The operators scripts, tests and the panel call:
#   bpy.ops.elumination.light_from_reference(filepath=...)
#   bpy.ops.elumination.clear_rig()
#   bpy.ops.elumination.live_link(action='START'|'STOP'|'APPLY')
#   bpy.ops.elumination.use_alternative(rank=N)
# From a script (and `blender -b`) each runs to completion before it returns {'FINISHED'}
# or {'CANCELLED'} (an ERROR report, which Blender raises as RuntimeError in a script).
# From the UI, the elum processes run in the background, polled by a modal timer, with the
# step and the time so far in the status bar; Esc cancels.

import os
import time

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty

from . import gltf_io, live, rig_build, run
from .elum_cli import ElumError

_busy = None  # the running modal operator's Run


def _fail(op, context, message):
    s = context.scene.elumination
    s.last_error = message
    op.report({"ERROR"}, message)
    _status(context, None)
    return {"CANCELLED"}


def _status(context, text):
    ws = getattr(context, "workspace", None)
    if ws is not None:
        try:
            ws.status_text_set(text)
        except Exception:
            pass


def _redraw():
    wm = bpy.context.window_manager
    if wm is None:
        return
    for w in wm.windows:
        for area in w.screen.areas:
            if area.type == "VIEW_3D":
                for region in area.regions:
                    if region.type == "UI":  # the sidebar only, not the viewport
                        region.tag_redraw()


def _finished(op, context, r):
    try:
        msg, notes = r.finish(context)
    except ElumError as e:
        return _fail(op, context, str(e))
    for n in notes:
        op.report({"WARNING"}, n)
    op.report({"INFO"}, msg)
    return {"FINISHED"}


class ELUM_OT_light_from_reference(bpy.types.Operator):
    """Read the lighting of a reference still or clip with elum and light the scene to match:
    the rig's lights go into the collection elumination_rig, which a second run replaces"""
    bl_idname = "elumination.light_from_reference"
    bl_label = "Light from reference"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Reference", subtype="FILE_PATH", options={"SKIP_SAVE"},
                             description="A still or a clip; empty: the panel's reference")
    lighting: StringProperty(options={"HIDDEN", "SKIP_SAVE"},
                             description="A light document to rig from instead (the live link)")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and _busy is None

    def execute(self, context):
        try:
            r = run.Run(context, self.filepath or None, self.lighting or None)
            r.run_blocking()
        except ElumError as e:
            return _fail(self, context, str(e))
        return _finished(self, context, r)

    def invoke(self, context, event):
        global _busy
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            self._run = run.Run(context, self.filepath or None, self.lighting or None)
            self._run.job.start()
        except ElumError as e:
            return _fail(self, context, str(e))
        _busy = self._run
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, len(self._run.job.steps))
        self._tick(context)
        return {"RUNNING_MODAL"}

    def _tick(self, context):
        r = self._run
        context.window_manager.progress_update(r.job.index)
        text = (f"Elumination: {r.job.label()} ({os.path.basename(r.reference)}), "
                f"{time.monotonic() - r.started:.0f} s, step {r.job.index + 1} of "
                f"{len(r.job.steps)}. Esc cancels")
        context.scene.elumination.status = f"{r.job.label()}, {time.monotonic() - r.started:.0f} s"
        _status(context, text)
        _redraw()

    def _end(self, context):
        global _busy
        _busy = None
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        _status(context, None)
        _redraw()

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._run.cancel()
            self._end(context)
            context.scene.elumination.status = "cancelled"
            self.report({"WARNING"}, "Light from reference: cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            done = self._run.job.poll()
        except ElumError as e:
            self._run.cancel()
            self._end(context)
            context.scene.elumination.status = ""
            return _fail(self, context, str(e))
        if not done:
            self._tick(context)
            return {"PASS_THROUGH"}
        self._end(context)
        return _finished(self, context, self._run)


class ELUM_OT_clear_rig(bpy.types.Operator):
    """Remove the rig the add-on made (the collection elumination_rig, its lights, their
    animation), and put back the artist's lights if a fit scaled them"""
    bl_idname = "elumination.clear_rig"
    bl_label = "Clear rig"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and _busy is None

    def execute(self, context):
        scene = context.scene
        n = rig_build.clear(scene)
        restored = run.restore_scaled_lights(scene)
        s = scene.elumination
        s.alternative_list.clear()
        run.forget_work_dir(s.last_run_dir)
        s.last_run_dir = ""
        s.status = f"rig cleared ({n} lights removed)"
        msg = f"Clear rig: {n} lights removed"
        if restored:
            msg += f", {restored} of your lights put back to their energy"
        self.report({"INFO"}, msg)
        _redraw()
        return {"FINISHED"}


class ELUM_OT_use_alternative(bpy.types.Operator):
    """Show another of the last run's ranked alternative rigs (no new elum run)"""
    bl_idname = "elumination.use_alternative"
    bl_label = "Use alternative"
    bl_options = {"REGISTER", "UNDO"}

    rank: IntProperty(name="Rank", min=1, default=1)

    @classmethod
    def description(cls, context, properties):
        for a in context.scene.elumination.alternative_list:
            if a.rank == properties.rank:
                return (f"Use alternative {a.rank} (score {a.score:.3f}; lower is better) of "
                        "the last run, without running elum again")
        return cls.__doc__

    def execute(self, context):
        scene = context.scene
        s = scene.elumination
        path = os.path.join(s.last_run_dir, "rig.gltf") if s.last_run_dir else ""
        if not path or not os.path.isfile(path):
            return _fail(self, context, "the last run's rig is gone (runs are kept until "
                                        "Blender quits): run Light from reference again")
        try:
            rig = gltf_io.Gltf(path)
            ranks = [a[0] for a in rig_build.alternatives(rig.doc)]
            if self.rank not in ranks:
                return _fail(self, context, f"the last run made {len(ranks)} alternative(s), "
                                            f"not {self.rank}")
            rig_build.clear(scene)
            index = ranks.index(self.rank)
            summary = rig_build.build(scene, rig, index, scene.frame_start, run.scene_fps(scene),
                                      s.last_reference)
        except gltf_io.GltfError as e:
            return _fail(self, context, str(e))
        s.alternative_index = index
        s.status = f"alternative {self.rank}: {summary['lights']} lights"
        self.report({"INFO"}, s.status)
        _redraw()
        return {"FINISHED"}


_announced = 0


def _live_timer():
    """Main thread: tells the artist a document arrived (status bar, panel); never applies."""
    global _announced
    if live.link is None:
        return None
    a = live.pending()
    if a is not None and a.seq != _announced:
        _announced = a.seq
        wm = bpy.context.window_manager
        for w in (wm.windows if wm else []):
            try:
                with bpy.context.temp_override(window=w, screen=w.screen):
                    w.workspace.status_text_set(
                        f"Elumination: New lighting arrived ({a.summary}) from {a.peer}: "
                        "Apply in the sidebar's Elumination tab")
            except Exception:
                pass
        _redraw()
    return 0.25


def _clear_live_status():
    wm = bpy.context.window_manager
    for w in (wm.windows if wm else []):
        try:
            with bpy.context.temp_override(window=w, screen=w.screen):
                w.workspace.status_text_set(None)
        except Exception:
            pass


class ELUM_OT_live_link(bpy.types.Operator):
    """The live link: listen for the light documents `elum analyze --send` sends (START,
    STOP), and rig the scene from the newest one that arrived (APPLY)"""
    bl_idname = "elumination.live_link"
    bl_label = "Live link"
    bl_options = {"REGISTER"}

    action: EnumProperty(items=[("START", "Start", "Listen on the preferences' address"),
                                ("STOP", "Stop", "Stop listening"),
                                ("APPLY", "Apply", "Rig the scene from the newest arrival")],
                         default="START")

    def execute(self, context):
        return self._do(context, False)

    def invoke(self, context, event):
        return self._do(context, not bpy.app.background and context.window is not None)

    def _do(self, context, ui):
        prefs = run.preferences(context)
        s = context.scene.elumination
        if self.action == "START":
            host = prefs.live_host if prefs else "127.0.0.1"
            port = prefs.live_port if prefs else 7879
            token = prefs.live_token if prefs else ""
            try:
                link = live.start(host, port, token)
            except ValueError as e:
                return _fail(self, context, f"live link: {e}")
            except OSError as e:
                return _fail(self, context, f"live link: {host}:{port}: {e.strerror or e}")
            if not bpy.app.timers.is_registered(_live_timer):
                bpy.app.timers.register(_live_timer, first_interval=0.25, persistent=True)
            h, p = link.address
            self.report({"INFO"}, f"Live link on tcp://{h}:{p}"
                        + (" (token needed)" if link.token else ""))
            _redraw()
            return {"FINISHED"}
        if self.action == "STOP":
            live.stop()
            if bpy.app.timers.is_registered(_live_timer):
                bpy.app.timers.unregister(_live_timer)
            _clear_live_status()
            self.report({"INFO"}, "Live link stopped")
            _redraw()
            return {"FINISHED"}
        # APPLY
        a = live.pending()
        if a is None:
            return _fail(self, context, "live link: no new lighting has arrived"
                         + ("" if live.link else " (the live link is not running: START it)"))
        work = run.tempfile.mkdtemp(prefix="elumination-live-")
        run._work_dirs.add(work)
        path = os.path.join(work, f"received-{a.seq}.{a.kind}")
        with open(path, "wb") as f:
            f.write(a.data)
        live.mark_applied(a)
        _clear_live_status()
        s.live_applied = f"{a.summary} (from {a.peer})"
        if ui:
            # The run goes on as its own modal operator; this one is done.
            try:
                result = bpy.ops.elumination.light_from_reference("INVOKE_DEFAULT", lighting=path)
            except RuntimeError:  # already reported by the run
                return {"CANCELLED"}
            return {"FINISHED"} if result & {"RUNNING_MODAL", "FINISHED"} else {"CANCELLED"}
        try:
            r = run.Run(context, lighting=path)
            r.run_blocking()
        except ElumError as e:
            return _fail(self, context, str(e))
        return _finished(self, context, r)


classes = (ELUM_OT_light_from_reference, ELUM_OT_clear_rig, ELUM_OT_use_alternative,
           ELUM_OT_live_link)


def register():
    for c in classes:
        bpy.utils.register_class(c)


def unregister():
    live.stop()
    if bpy.app.timers.is_registered(_live_timer):
        bpy.app.timers.unregister(_live_timer)
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
