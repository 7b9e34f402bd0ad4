"""Operators: cast (analyse and draw), bake (overlays as objects), clear. Each is undoable."""

from __future__ import annotations

import time

import bpy

from ...analytic.inputs import InputError, read_rays
from ...analytic.memory import each_step_as_our_work, our_work
from ...judge.verdict import judge
from .. import bake as baking
from ..analyse import Analysis, analysis_steps, run_steps
from ..auto_view import auto_rays
from ..camera import camera_rays, empty_rays, is_ray_source
from ..tags import overlay_objects
from ..view import active_view_rays, viewport
from . import state
from .props import redraw_viewports, shown_categories

# Each modal step runs for about this long before the viewport gets control back.
STEP_SECONDS = 0.1


def rays_for(context) -> object:
    """The rays the panel asks for; InputError says why there are none."""
    scene = context.scene
    settings = scene.analytic_raycast
    if settings.ray_source == "FILE":
        if not settings.rays_file:
            raise InputError("choose a ray file in the panel")
        return read_rays(bpy.path.abspath(settings.rays_file))
    if settings.ray_source == "EMPTIES":
        return empty_rays(scene, context.view_layer)
    if settings.ray_source == "AUTO":
        return auto_rays(scene, context.view_layer, settings.stride)[0]
    if settings.ray_source == "VIEW":
        return active_view_rays(context, settings.stride)
    return camera_rays(scene, scene.camera, settings.stride)


def summary_line(summary: dict, seconds: float) -> str:
    s = summary
    line = (
        f"{s['rays']:,} rays, {s['hits']:,} hits, {s['pairs_culled']:,}/{s['pairs']:,} pairs culled"
    )
    if s.get("disagreements") is not None:
        line += (
            f", {s['disagreements']:,} disagree, {s['flipped']:,} flipped, "
            f"{s['silhouette']:,} silhouette, {s['occluded']:,} occluded"
        )
    return f"{line}, {seconds:.2f} s"


def store(context, analysis: Analysis, seconds: float) -> str:
    """Keep a finished analysis and make the scene show it."""
    settings = context.scene.analytic_raycast
    summary = judge(analysis.objects, analysis.trace, analysis.comparison).summary
    summary["frame"] = context.scene.frame_current  # Cast and Bake: the current frame
    line = f"frame {summary['frame']}: " + summary_line(summary, seconds)
    run_id = state.add(state.Run(analysis, summary))
    settings.run_id = run_id
    settings.summary = line
    redraw_viewports(context)
    return line


def why_not_cast(context) -> str | None:
    """Why Cast cannot run in this context (its poll message), or None."""
    scene = context.scene
    settings = getattr(scene, "analytic_raycast", None)
    if settings is None:
        return "The add-on's settings are not registered"
    if settings.ray_source == "CAMERA" and (scene.camera is None or scene.camera.type != "CAMERA"):
        return "The scene has no camera: add one, or cast from a ray file or from Empties"
    if settings.ray_source == "FILE" and not settings.rays_file:
        return "Choose a ray file in the panel"
    if settings.ray_source == "VIEW" and viewport(context) is None:
        return "No 3D viewport to look through: cast from the camera, a file or Empties"
    if settings.ray_source == "EMPTIES" and not any(is_ray_source(o) for o in scene.objects):
        return "No Empty is marked as a ray source (Object properties > Analytic Raycast)"
    return None


def cast_now(context) -> tuple[Analysis, float]:
    """Analyse at once (scripts, background, Bake's own cast): InputError if it cannot."""
    start = time.perf_counter()
    steps = start_analysis(context)
    wm = context.window_manager
    wm.progress_begin(0, 1000)
    try:
        analysis = run_steps(steps, lambda f: wm.progress_update(int(f * 1000)))
    finally:
        wm.progress_end()
    return analysis, time.perf_counter() - start


def start_analysis(context):
    settings = context.scene.analytic_raycast
    with our_work():  # a Full-HD frame's rays: 0.34 s in huge pages, 0.05 s in small
        rays = rays_for(context)
    return each_step_as_our_work(
        analysis_steps(
            context.scene, context.view_layer, rays, settings.bounds, settings.compare_with
        )
    )


class ANALYTIC_RAYCAST_OT_cast(bpy.types.Operator):
    """Cast rays at the scene's primitives at the current frame and draw what they hit"""

    bl_idname = "analytic_raycast.cast"
    bl_label = "Cast"
    bl_options = {"REGISTER", "UNDO"}

    _steps = None
    _timer = None
    _start = 0.0

    @classmethod
    def poll(cls, context):
        why = why_not_cast(context)
        if why:
            cls.poll_message_set(why)
        return why is None

    def execute(self, context):
        """All at once (scripts, background): progress in the window manager if there is one."""
        try:
            analysis, seconds = cast_now(context)
        except InputError as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        self.report({"INFO"}, store(context, analysis, seconds))
        for warning in analysis.warnings:
            self.report({"WARNING"}, warning)
        return {"FINISHED"}

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            self._steps = start_analysis(context)
        except InputError as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        self._start = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 1000)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _finish(self, context) -> None:
        wm = context.window_manager
        wm.progress_end()
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()  # drop the half-done analysis: nothing was stored
            self._finish(context)
            self.report({"WARNING"}, "Cast cancelled: nothing changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        deadline = time.perf_counter() + STEP_SECONDS
        try:
            while time.perf_counter() < deadline:
                fraction = next(self._steps)
                context.window_manager.progress_update(int(fraction * 1000))
        except StopIteration as stop:
            self._finish(context)
            line = store(context, stop.value, time.perf_counter() - self._start)
            self.report({"INFO"}, line)
            for warning in stop.value.warnings:
                self.report({"WARNING"}, warning)
            return {"FINISHED"}
        except InputError as err:
            self._finish(context)
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}


class ANALYTIC_RAYCAST_OT_bake(bpy.types.Operator):
    """Write the overlays into the scene as objects (collection "Analytic Raycast Overlays")"""

    bl_idname = "analytic_raycast.bake"
    bl_label = "Bake"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        settings = getattr(context.scene, "analytic_raycast", None)
        if settings is not None and state.get(settings.run_id) is not None:
            return True
        why = why_not_cast(context)  # nothing cast yet: Bake casts first, if it can
        if why:
            cls.poll_message_set(f"Nothing cast yet, and Cast cannot run: {why}")
        return why is None

    def execute(self, context):
        settings = context.scene.analytic_raycast
        run = state.get(settings.run_id)
        if run is None:  # nothing cast yet in this session: cast first, here
            try:
                analysis, seconds = cast_now(context)
            except InputError as err:
                self.report({"ERROR"}, f"Nothing baked: {err}")
                return {"CANCELLED"}
            store(context, analysis, seconds)
            run = state.get(settings.run_id)
        overlay = state.overlay(run, settings.normal_length)
        categories = shown_categories(settings)
        if not categories:
            self.report({"ERROR"}, "Nothing baked: every overlay is switched off in the panel")
            return {"CANCELLED"}
        with our_work():
            made = baking.bake(context.scene, overlay, categories, settings.color_mode.lower())
        counts = ", ".join(f"{obj['segments']} {k.lower()}" for k, obj in made.items())
        coll = baking.overlay_collection(context.scene)
        self.report({"INFO"}, f"Baked {counts} into '{coll.name}'")
        return {"FINISHED"}


class ANALYTIC_RAYCAST_OT_clear(bpy.types.Operator):
    """Remove the overlays: the drawn ones and the baked objects"""

    bl_idname = "analytic_raycast.clear"
    bl_label = "Clear"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        settings = getattr(context.scene, "analytic_raycast", None)
        if settings is None:
            return False
        if state.get(settings.run_id) is None and not overlay_objects(context.scene):
            cls.poll_message_set("Nothing to clear: no cast shown, no overlays baked")
            return False
        return True

    def execute(self, context):
        settings = context.scene.analytic_raycast
        settings.run_id = 0
        settings.summary = ""
        removed = baking.clear_all(context.scene)
        redraw_viewports(context)
        self.report({"INFO"}, f"Overlays cleared ({removed} baked objects removed)")
        return {"FINISHED"}


CLASSES = (ANALYTIC_RAYCAST_OT_cast, ANALYTIC_RAYCAST_OT_bake, ANALYTIC_RAYCAST_OT_clear)
