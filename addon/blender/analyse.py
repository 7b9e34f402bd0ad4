"""The whole job on a Blender scene: read the objects, trace analytically, compare with ray_cast."""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..analytic.kinds import Bounds
from ..analytic.memory import no_collections
from ..analytic.model import SceneObject, supported
from ..analytic.rays import Rays
from ..analytic.recognise.meshes import NAMES, Share
from ..analytic.tracer import Trace, trace
from ..judge.compare import Comparison, Tolerance, compare, loose_objects, shell_depth, tolerance
from ..judge.parts import to_parts
from .engines.bvh import nodes_ray_cast
from .engines.ray_cast import iter_scene_ray_cast
from .instances import scene_instances
from .recognise import recognise_scene
from .render_settings import render_differences

# Blender's own answer, by engine (``--compare``): Scene.ray_cast itself, one ray a call,
# or Blender's BVH ray casting over every ray at once (the Geometry Nodes Raycast node).
ENGINES = {"ray_cast": iter_scene_ray_cast, "bvh": nodes_ray_cast}


@dataclass
class Analysis:
    objects: list[SceneObject]
    trace: Trace
    comparison: Comparison | None
    blender: str
    timings: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    compare: str = "none"  # the engine that gave Blender's answer, or "none"


def analysis_steps(
    scene: bpy.types.Scene,
    view_layer: bpy.types.ViewLayer,
    rays: Rays,
    bounds: Bounds = "tight",
    compare_with: str = "bvh",
    tolerances: dict | None = None,
    precision: str = "double",
    share: Share | None = None,
    memo: dict | None = None,
) -> Generator[float, None, Analysis]:
    """The analysis in steps: yields the fraction done, returns the Analysis.

    Nothing is kept or changed until it returns, so a caller that stops iterating
    (Esc in the viewport) leaves no half result.
    """
    clock = time.perf_counter
    t0 = clock()
    view_layer.update()  # evaluate edits made since the last update
    with no_collections():  # 10^6 instances' objects, in no cycle
        inventory = scene_instances(scene, view_layer.depsgraph)
        objects = recognise_scene(scene, view_layer.depsgraph, view_layer, share, inventory, memo)
    notes = [] if supported(objects) else [nothing_to_check(scene, objects)]
    if notes:  # nothing to compare: no ray casting either
        compare_with = "none"
    t1 = clock()
    shapes = supported(objects)
    deviations = [o.deviation for o in objects if o.shape is not None]
    comparison, after = None, {}
    if compare_with == "none":
        result = trace(rays, shapes, bounds, precision=precision)
        yield 0.05
    else:
        # Blender's cast releases the GIL and leaves part of the machine idle (about 1.6 of
        # 2 cores here): the analytic pass, and the comparison's part that needs no other
        # answer, run meanwhile on a thread of their own.
        pool = ThreadPoolExecutor(1)
        try:
            ahead = pool.submit(
                _ahead_of_compare, rays, shapes, bounds, precision, deviations, tolerances or {}
            )
            yield 0.05
            # Objects recognised part by part: Blender names the object, then the part
            # hit is the nearest (``judge.parts``).
            parted: dict[str, list[int]] = {}
            for j, obj in enumerate(o for o in objects if o.shape is not None):
                whole = (obj.detail or {}).get("part_of")
                if whole is not None:
                    parted.setdefault(whole, []).append(j)
            names = [s.name for s in shapes] + list(parted)
            steps = ENGINES[compare_with](scene, view_layer, rays, names, inventory)
            try:
                while True:
                    done = next(steps)
                    yield 0.05 + 0.9 * done / max(len(rays), 1)
            except StopIteration as stop:
                other = stop.value
            finally:  # its temporary objects go now, also if this analysis is closed
                steps.close()
            result, tol, shells = ahead.result()
            to_parts(other, list(parted.values()), shapes)
        finally:  # a cancelled analysis does not wait for the thread: it changes nothing
            pool.shutdown(wait=False, cancel_futures=True)
        t2 = clock()
        comparison = compare(result, other, tol, shells)
        after = {compare_with: other.seconds, "compare": clock() - t2}
        notes += coarse_warnings(result, tol)
    timings = {
        "recognise": t1 - t0,
        **{f"analytic_{k}": v for k, v in result.timings.items()},
        **after,
    }
    timings["total"] = clock() - t0
    warnings = notes + origin_warnings(result) + render_differences(scene, view_layer, compare_with)
    return Analysis(
        objects, result, comparison, bpy.app.version_string, timings, warnings, compare_with
    )


def _ahead_of_compare(
    rays: Rays, shapes: list, bounds: Bounds, precision: str, deviations: list, tolerances: dict
) -> tuple:
    """The analytic trace, the comparison's tolerances and its shells' depth pass:
    everything of the comparison that needs no answer from Blender."""
    result = trace(rays, shapes, bounds, precision=precision)
    tol = tolerance(deviations, result, **tolerances)
    return result, tol, shell_depth(result, tol)


def nothing_to_check(scene: bpy.types.Scene, objects: list[SceneObject]) -> str:
    """The warning for a scene without a single primitive: it passes, unchecked."""
    if not objects:
        return f"nothing to check: scene {scene.name!r} has no objects with a surface"
    names = ", ".join(o.name for o in objects[:5]) + (", ..." if len(objects) > 5 else "")
    return (
        f"nothing to check: no primitive ({NAMES}) among the {len(objects)} objects "
        f"of scene {scene.name!r} ({names})"
    )


def coarse_warnings(result: Trace, tol: Tolerance) -> list[str]:
    """Objects the single-precision slack is coarse on (``compare.loose_objects``)."""
    loose = np.flatnonzero(loose_objects(result, tol))
    if not len(loose):
        return []
    names = [result.shapes[j].name for j in loose]
    listed = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    return [
        f"Blender's single-precision answers here (slack {tol.slack:.3g}) are coarser than "
        f"a tenth of {listed}: their normals are held to no angle, and a face of theirs "
        "is flipped when it faces the ray's way"
    ]


def origin_warnings(result: Trace) -> list[str]:
    """A camera (or ray source) inside an object: every ray from it starts inside."""
    eye = result.rays.eye
    if eye is None:  # rays from many origins (orthographic, ray files)
        return []
    # An object holding the eye meets every ray from it, so no ray's culling dropped it.
    some = result.candidate_objects if len(result.rays) else np.ones(len(result.shapes), bool)
    return [
        f"the rays start inside {s.name}: each hits its inside surface first"
        for s, maybe in zip(result.shapes, some.tolist(), strict=True)
        if maybe and s.contains(eye[None])[0]
    ]


def run_steps(steps: Generator, progress: Callable[[float], None] | None = None):
    """Drive a step generator to its end and return its value."""
    try:
        while True:
            fraction = next(steps)
            if progress is not None:
                progress(fraction)
    except StopIteration as stop:
        return stop.value


def analyse_scene(
    scene: bpy.types.Scene,
    rays: Rays,
    bounds: Bounds = "tight",
    compare_with: str = "bvh",
    view_layer: bpy.types.ViewLayer | None = None,
    progress: Callable[[float], None] | None = None,
    tolerances: dict | None = None,
    precision: str = "double",
    share: Share | None = None,
    memo: dict | None = None,
) -> Analysis:
    """Recognise, trace and (unless ``compare_with`` is "none") compare with Blender's ray
    casting by that engine, on the same rays; ``share`` shares recognition out (the
    command line's processes), ``memo`` keeps it across a file's frames."""
    view_layer = view_layer or bpy.context.view_layer
    steps = analysis_steps(
        scene, view_layer, rays, bounds, compare_with, tolerances, precision, share, memo
    )
    return run_steps(steps, progress)
