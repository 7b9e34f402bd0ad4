"""One .blend file, headless: open it read-only, cast, compare, write what was asked for."""

from __future__ import annotations

import os
from contextlib import nullcontext
from pathlib import Path

import bpy

from ..analytic.inputs import InputError, read_rays
from ..analytic.memory import no_collections
from ..analytic.rays import Rays
from ..analytic.recognise.meshes import Share
from ..judge.verdict import judge
from ..outputs.atomic import stream_kind
from ..outputs.images import clear_maps, write_maps
from ..outputs.overlays import Overlay, build_overlay, snapshot_every
from ..outputs.report import build_report, write_json
from ..outputs.request import Task, bytes_per_ray
from .analyse import analyse_scene
from .auto_view import AUTO, auto_rays
from .bake import bake
from .camera import camera_rays, camera_source
from .files import open_blend, save_copy
from .recognise import layer_names
from .snapshot import side_view, snapshot, temporary_camera

# What this process recognised at the frames of the file it has open (``recognise_scene``).
MEMO: dict = {}
# --camera auto-if-missing: each file's own camera, an automatic view where it has none.
AUTO_IF_MISSING = "auto-if-missing"


def find_camera(
    scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, name: str | None
) -> bpy.types.Object | None:
    """The camera asked for (the scene's, at its frame: camera markers switch it), which
    the view layer must evaluate: a camera in an excluded collection, or another scene's,
    has no matrix the depsgraph has placed (it would cast from a stale one)."""
    obj = scene.camera if name is None else bpy.data.objects.get(name)
    if name is not None and (obj is None or obj.type != "CAMERA"):
        raise InputError(f"no camera named {name!r}")
    if obj is None:
        return None
    if obj.name_full not in layer_names(view_layer) or obj.hide_viewport:
        raise InputError(
            f"camera {obj.name_full!r} is not in view layer {view_layer.name!r} (excluded, "
            "disabled in viewports, or another scene's): its matrix is not evaluated there; "
            "link it to the scene or name another with --camera"
        )
    return obj


def _is_camera(obj: bpy.types.Object | None) -> bool:
    return obj is not None and obj.type == "CAMERA"


def find_scene(name: str | None) -> bpy.types.Scene:
    """The scene asked for, made the current one, or the file's own (the one it was saved
    showing). The file on disk is not changed."""
    if name is None:
        return bpy.context.scene
    scene = bpy.data.scenes.get(name)
    if scene is None:
        have = ", ".join(repr(s.name) for s in bpy.data.scenes)
        raise InputError(f"no scene named {name!r} (the file has {have})")
    window = bpy.context.window or next(iter(bpy.context.window_manager.windows), None)
    if window is None:
        raise InputError("--scene needs a window to switch scenes in; this Blender has none")
    window.scene = scene
    return bpy.context.scene


def find_view_layer(scene: bpy.types.Scene, name: str | None) -> bpy.types.ViewLayer:
    """The view layer asked for (what it renders is what is checked), or the file's own."""
    if name is None:
        return bpy.context.view_layer
    layer = scene.view_layers.get(name)
    if layer is None:
        have = ", ".join(repr(v.name) for v in scene.view_layers)
        raise InputError(f"no view layer named {name!r} in scene {scene.name!r} (it has {have})")
    return layer


def validate_file(task: Task, share: Share | None = None, reopen: bool = True) -> dict:
    """The file's report (also written to ``task.report``) at the task's frame (or the
    file's own); InputError for a bad file. ``share`` shares recognition out (the command
    line's processes, ``farm.pool``); ``reopen`` False: the file is open already, as the
    last task of this process left it (another frame of it).

    Python's cyclic collector is off meanwhile (``memory.no_collections``): a scatter's
    10^6 instances are some 10^7 objects in no cycle, and its passes over them took a
    fifth of the command (37 s against 29 s); what the file's work leaves in cycles
    (a few hundred of Blender's and argparse's objects) waits for its next pass."""
    with no_collections():
        return _validated(task, share, reopen)


def _validated(task: Task, share: Share | None, reopen: bool) -> dict:
    opts = task.options
    path = open_blend(task.file) if reopen else Path(task.file).resolve()
    if reopen:  # what earlier frames of another file recognised is not this file's
        MEMO.clear()
    notes, view = [], None
    if tuple(bpy.data.version) > tuple(bpy.app.version_file):  # Blender said so, unheard
        made = ".".join(map(str, bpy.data.version[:2]))
        notes.append(
            f"file written by a newer Blender ({made}) than this {bpy.app.version_string}: "
            "what this one cannot read of it is left out of the check"
        )
    cost = bytes_per_ray(opts.compare, bool(task.images))
    try:
        scene = find_scene(opts.scene)
        layer = find_view_layer(scene, opts.view_layer)
        if task.frame is not None:
            scene.frame_set(task.frame)  # animation, drivers, constraints, camera markers
        layer.update()
        camera = None
        if opts.rays:
            rays = read_rays(opts.rays)
        elif opts.camera == AUTO and not _is_camera(bpy.data.objects.get(AUTO)):
            rays, view = auto_rays(scene, layer, opts.stride, opts.resolution, cost)
        else:
            own = None if opts.camera in (AUTO, AUTO_IF_MISSING) else opts.camera
            camera = find_camera(scene, layer, AUTO if opts.camera == AUTO else own)
            if camera is None and opts.camera == AUTO_IF_MISSING:
                rays, view = auto_rays(scene, layer, opts.stride, opts.resolution, cost)
                notes.append(
                    "--camera auto-if-missing: the file has no camera; an automatic view is checked"
                )
            else:
                placed = camera.evaluated_get(layer.depsgraph) if camera else None
                rays = camera_rays(scene, placed, opts.stride, opts.resolution, cost)
            if opts.camera == AUTO:
                notes.append(
                    f"--camera auto: the file's camera named {AUTO!r} is used, "
                    "not an automatic view"
                )
    except InputError as err:
        raise type(err)(f"{path}: {err}") from None
    tolerances = {"surface": opts.tolerance_surface, "normal_deg": opts.tolerance_normal_deg}
    analysis = analyse_scene(
        scene,
        rays,
        opts.bounds,
        opts.compare,
        view_layer=layer,
        tolerances=tolerances,
        precision=opts.precision,
        share=share,
        memo=MEMO if task.frame is not None else None,
    )
    source = {
        "file": str(path),
        "scene": scene.name,
        "view_layer": layer.name,
        "frame": scene.frame_current,
        "rays": opts.rays or "camera",
    }
    if task.frame is not None:  # asked by --frame/--frames: cases are named by frame
        source["frame_asked"] = True
    if task.frame is not None and "again" in MEMO:  # an earlier frame of it ran here
        source["recognised_again"] = MEMO.pop("again")
    if not opts.rays:
        source["camera"] = view or camera_source(scene, camera, rays)
    targets = {"gap": opts.target_gap, "normal_deg": opts.target_normal_deg}
    verdict = judge(
        analysis.objects,
        analysis.trace,
        analysis.comparison,
        targets,
        opts.min_coverage,
        opts.coarse_share,
        opts.coarse_uncovered,
    )
    report = build_report(
        verdict,
        analysis.blender,
        analysis.timings,
        source=source,
        warnings=notes + analysis.warnings,
        compare=analysis.compare,
        cull_list=opts.cull_list,
    )
    report["tolerance"] = {
        "surface": opts.tolerance_surface,
        "normal_deg": opts.tolerance_normal_deg,
    }
    overlay = None
    if task.images or task.save:
        every = snapshot_every(rays.stride) if rays.grid is not None else 1
        overlay = build_overlay(analysis.trace, analysis.comparison, every=every)
        report["overlays"] = overlay.info(opts.overlays) | {"every": every}
    # The file's outputs as one set: the report last, the mark that the set is whole. Maps
    # of an earlier run that this one does not replace go first; if the set cannot be
    # finished, what was written of it goes too.
    written: list[Path] = []
    try:
        if task.images:
            clear_maps(task.images)
            report["images"] = write_maps(
                task.images, analysis.trace, analysis.comparison, verdict.summary["coarse"]
            )
            written += [Path(m["file"]) for m in report["images"]["maps"].values()]
            shot = overlay_snapshot(scene, overlay, rays, None if view else camera, task, report)
            written += [Path(shot["snapshot"])] if shot["snapshot"] else []
            report["images"] |= shot
            report["images"] = relative_pictures(report["images"], task.report)
        if task.save:
            bake(scene, overlay, opts.overlays)
            save_copy(task.save)
            written.append(Path(task.save))
            report["saved"] = task.save
        if task.report:
            write_json(task.report, report)
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise
    return report


SNAPSHOT_SIDE = 4096  # the snapshot's longer side at most (4K UHD's 3840 stays whole)


def snapshot_size(width: int, height: int) -> tuple[int, int]:
    """The snapshot's pixels: the frame's, scaled down to SNAPSHOT_SIDE on its longer side
    (a 65,536-pixel frame is no picture to render, draw on, or look at), and at least the
    4 a side Blender renders."""
    scale = min(1.0, SNAPSHOT_SIDE / max(width, height))
    return max(4, round(width * scale)), max(4, round(height * scale))


def relative_pictures(images: dict, report: str | None) -> dict:
    """The report's picture paths relative to the report's own folder, where a reader
    (merge) looks for them, whatever folder the run was started in; absolute without a
    report file (or when it is standard output)."""
    if not report or stream_kind(report) is not None:
        base = None
    else:
        base = Path(report).resolve().parent

    def rel(path: str) -> str:
        full = Path(path).resolve()
        return os.path.relpath(full, base) if base is not None else str(full)

    out = dict(images, maps={k: dict(m, file=rel(m["file"])) for k, m in images["maps"].items()})
    if out.get("snapshot"):
        out["snapshot"] = rel(out["snapshot"])
    return out


def overlay_snapshot(
    scene: bpy.types.Scene,
    overlay: Overlay,
    rays: Rays,
    camera: bpy.types.Object | None,
    task: Task,
    report: dict,
) -> dict:
    """``images/snapshot.png``: the file's scene with its overlays from the camera the rays
    came from (the automatic view's own for ``--camera auto``) or a side view framing it;
    the report's ``images`` entries for it. A Blender that refuses headless gpu drawing gets
    the baked overlays rendered instead, and a warning says so."""
    opts, grid = task.options, rays.grid
    size = snapshot_size(grid.width, grid.height)
    path = str(Path(task.images) / "snapshot.png")
    if opts.snapshot_view == "side":
        frame = side_view(
            scene,
            rays.directions[0] if rays.parallel else grid.matrix[:3, :3] @ [0.0, 0.0, -1.0],
            size,
        )
        place = temporary_camera(scene, frame["matrix"], frame["ortho_scale"], frame["clip"])
    elif camera is None:  # the automatic view: an orthographic camera of its settings
        auto = report["source"]["camera"]["auto"]
        place = temporary_camera(scene, grid.matrix, auto["ortho_scale"], (grid.near, grid.far))
    else:
        place = nullcontext(camera)
    with place as cam:
        try:
            info = snapshot(scene, overlay, path, cam, size, categories=opts.overlays)
        except RuntimeError as err:  # Blender's own ("Failed to allocate GPU buffers")
            why = " ".join(str(err).split()) or type(err).__name__
            report["warnings"].append(f"snapshot: not rendered at {size[0]} x {size[1]}: {why}")
            return {"snapshot": None, "snapshot_info": {"size": list(size), "error": why}}
    if info["overlays"] != "gpu":
        report["warnings"].append(
            "snapshot: this Blender refused headless gpu drawing, so the baked overlays were "
            f"rendered ({info['overlays']})"
        )
    info["view"] = opts.snapshot_view
    return {"snapshot": path, "snapshot_info": info}
