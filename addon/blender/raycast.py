"""Blender's own answer: Scene.ray_cast on the evaluated, tessellated meshes, ray by ray."""

from __future__ import annotations

import time

import bpy
import numpy as np
from mathutils import Vector

from ..analytic.rays import Rays
from ..compare import NO_HIT, UNMODELLED, OtherHits


def scene_ray_cast(
    scene: bpy.types.Scene, depsgraph, rays: Rays, modelled: list[str], progress=None
) -> OtherHits:
    """Nearest hit of every ray by ``Scene.ray_cast`` (which has no batch form: one call per ray).

    ``modelled`` names the analytic objects in order; a hit on any other object is UNMODELLED.
    ``progress(done)`` is called now and then and may return True to stop.
    """
    start = time.perf_counter()
    n = len(rays)
    index = {name: j for j, name in enumerate(modelled)}
    obj = np.full(n, NO_HIT)
    names: list = [None] * n
    point = np.full((n, 3), np.nan)
    normal = np.full((n, 3), np.nan)
    cast = scene.ray_cast
    for i, (o, d) in enumerate(zip(rays.origins.tolist(), rays.directions.tolist(), strict=True)):
        hit, loc, nrm, _face, ob, _m = cast(depsgraph, Vector(o), Vector(d))
        if hit:
            names[i] = ob.name
            obj[i] = index.get(ob.name, UNMODELLED)
            point[i] = loc
            normal[i] = nrm
        if progress is not None and i % 1024 == 1023 and progress(i + 1):
            raise KeyboardInterrupt
    # Blender's normals are single precision: renormalise in double for the comparison.
    hit = obj != NO_HIT
    normal[hit] /= np.linalg.norm(normal[hit], axis=1)[:, None]
    return OtherHits(obj, names, point, normal, time.perf_counter() - start)
