"""The whole job on a Blender scene: read the objects, trace analytically, compare with ray_cast."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..analytic.rays import Rays
from ..analytic.shapes import Bounds
from ..analytic.trace import Trace, trace
from ..compare import Comparison, Tolerance, compare, scene_slack
from ..model import SceneObject, supported
from .raycast import scene_ray_cast
from .recognise import recognise_scene


@dataclass
class Analysis:
    objects: list[SceneObject]
    trace: Trace
    comparison: Comparison | None
    blender: str
    timings: dict = field(default_factory=dict)


def tolerance(objects: list[SceneObject], result: Trace) -> Tolerance:
    """Each modelled object's allowance from its own mesh deviation."""
    devs = [o.deviation for o in objects if o.shape is not None]
    return Tolerance(
        surface=np.array([d.surface for d in devs]),
        outside=np.array([d.outside for d in devs]),
        normal_deg=np.array([d.normal_deg for d in devs]),
        slack=scene_slack(result),
    )


def analyse_scene(
    scene: bpy.types.Scene,
    depsgraph,
    rays: Rays,
    bounds: Bounds = "tight",
    with_ray_cast: bool = True,
    progress=None,
) -> Analysis:
    """Recognise, trace and (optionally) compare with Blender's ray_cast, on the same rays."""
    clock = time.perf_counter
    t0 = clock()
    objects = recognise_scene(scene, depsgraph)
    t1 = clock()
    result = trace(rays, supported(objects), bounds)
    comparison = None
    timings = {"recognise": t1 - t0, **{f"analytic_{k}": v for k, v in result.timings.items()}}
    if with_ray_cast:
        names = [s.name for s in result.shapes]
        other = scene_ray_cast(scene, depsgraph, rays, names, progress)
        comparison = compare(result, other, tolerance(objects, result))
        timings["ray_cast"] = other.seconds
    timings["total"] = clock() - t0
    return Analysis(objects, result, comparison, bpy.app.version_string, timings)
