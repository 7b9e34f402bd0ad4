"""Blender's own answer: Scene.ray_cast on the evaluated, tessellated meshes, ray by ray."""

from __future__ import annotations

import time
from collections.abc import Generator
from contextlib import contextmanager

import bpy
import numpy as np
from mathutils import Vector

from ...analytic.rays import Rays
from ...judge.answer import NO_HIT, UNMODELLED, OtherHits
from ..tags import overlay_objects

CHUNK = 2048  # rays between progress reports


@contextmanager
def overlays_hidden(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer):
    """Our baked overlay objects have faces (to render): keep ray_cast from hitting them,
    for the cast only (each object's own setting is restored)."""
    hidden = [obj for obj in overlay_objects(scene) if not obj.hide_viewport]
    for obj in hidden:
        obj.hide_viewport = True
    if hidden:
        view_layer.update()
    try:
        yield view_layer.depsgraph
    finally:
        for obj in hidden:
            obj.hide_viewport = False
        if hidden:
            view_layer.update()


def iter_scene_ray_cast(
    scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, rays: Rays, modelled: list[str]
) -> Generator[int, None, OtherHits]:
    """Nearest hit of every ray by ``Scene.ray_cast``, which has no batch form: one call per ray.

    Yields the number of rays done every CHUNK rays; returns the hits. ``modelled`` names
    the analytic objects in order; a hit on any other object is UNMODELLED.
    """
    start = time.perf_counter()
    n = len(rays)
    index = {name: j for j, name in enumerate(modelled)}
    obj = np.full(n, NO_HIT)
    names: list = [None] * n
    point = np.full((n, 3), np.nan)
    normal = np.full((n, 3), np.nan)
    cast = scene.ray_cast
    origins, directions = rays.origins.tolist(), rays.directions.tolist()
    # Where each ray ends (a camera's far clip plane): ray_cast looks no farther. An
    # unbounded ray keeps ray_cast's own default: a distance of ~1.7e38 given explicitly
    # returned hits at 1e38 here.
    ends = None if rays.t_max is None else np.broadcast_to(rays.t_max_at(slice(None)), n).tolist()
    # A hit on an instance (of an instanced collection) names the instanced object but
    # comes with the instance's matrix: that geometry is not the modelled object.
    by_name = {o.name_full: o for o in scene.objects}
    own = {name: by_name[name].matrix_world.copy() for name in modelled}
    frames: dict[tuple, int] = {}  # the matrices hits came with, by (object, matrix)
    frame_of = np.full(n, -1)
    with overlays_hidden(scene, view_layer) as depsgraph:
        for lo in range(0, n, CHUNK):
            for i in range(lo, min(lo + CHUNK, n)):
                o, d = Vector(origins[i]), Vector(directions[i])
                if ends is None:
                    hit, loc, nrm, _face, ob, matrix = cast(depsgraph, o, d)
                else:
                    hit, loc, nrm, _face, ob, matrix = cast(depsgraph, o, d, distance=ends[i])
                if hit:
                    names[i] = ob.name_full
                    j = index.get(ob.name_full, UNMODELLED)
                    if j >= 0 and matrix != own[ob.name_full]:
                        j = UNMODELLED
                    obj[i] = j
                    point[i] = loc
                    normal[i] = nrm
                    key = (ob.name_full, tuple(map(tuple, matrix)))
                    frame_of[i] = frames.setdefault(key, len(frames))
            yield min(lo + CHUNK, n)
        face_normals(scene, depsgraph, rays, frames, frame_of, normal)
    return OtherHits(obj, names, point, normal, time.perf_counter() - start)


# How this Blender's Scene.ray_cast maps a hit's local normal to the world: "matrix" (M n,
# 4.2 to 5.0) or "inverse transpose" (5.3); found on the first hit that tells them apart.
CONVENTION: dict[str, str] = {}


def face_normals(scene, depsgraph, rays: Rays, frames: dict, frame_of, normal) -> None:
    """Blender's normals as the world normals of the faces hit, renormalised in double.

    Blender 4.2 to 5.0 map a hit's local face normal by the object's matrix M, not by its
    inverse transpose: under a non-uniform scale the normal returned is not the face's
    (50 degrees off on a squashed sphere, measured); 5.3 maps it right. Where M is no
    similarity, ``convention`` asks a hit object itself (``Object.ray_cast``, in object
    space, gives the local normal) which one this Blender uses, and the normals are mapped
    back: the face normal is (M M^T)^-1 n for n = M n_local.
    """
    for (name, matrix), k in frames.items():
        m = np.array(matrix, dtype=np.float64)[:3, :3]
        rows = np.flatnonzero(frame_of == k)
        gram = m @ m.T
        if np.allclose(gram, np.eye(3) * np.trace(gram) / 3, rtol=1e-6, atol=0):
            continue  # a similarity maps normals like vectors: nothing to do
        if convention(scene, depsgraph, name, rays, rows, normal) == "matrix":
            normal[rows] = normal[rows] @ np.linalg.inv(gram).T
    hit = frame_of >= 0
    normal[hit] /= np.linalg.norm(normal[hit], axis=1)[:, None]


def convention(scene, depsgraph, name: str, rays: Rays, rows, normal) -> str | None:
    """This Blender's convention, probed on hits ``rows`` of the object ``name`` if not known
    yet; None while no hit tells the two apart (a normal along one of the object's scaled
    axes is mapped alike by both: then it needs no mapping back either)."""
    version = bpy.app.version_string
    if version in CONVENTION:
        return CONVENTION[version]
    obj = next((o for o in scene.objects if o.name_full == name), None)
    if obj is None:
        return None
    m = np.array(obj.matrix_world, dtype=np.float64)
    inv = np.linalg.inv(m)
    evaluated = obj.evaluated_get(depsgraph)
    for i in rows[np.linspace(0, len(rows) - 1, min(len(rows), 16)).astype(int)]:
        o = inv[:3, :3] @ rays.origins[i] + inv[:3, 3]
        hit, _loc, local, _face = evaluated.ray_cast(
            Vector(o), Vector(inv[:3, :3] @ rays.directions[i])
        )
        if not hit:
            continue
        local = np.array(local)
        by_matrix, by_inverse = m[:3, :3] @ local, inv[:3, :3].T @ local
        by_matrix /= np.linalg.norm(by_matrix)
        by_inverse /= np.linalg.norm(by_inverse)
        if abs(by_matrix @ by_inverse) > np.cos(np.radians(1)):
            continue  # these two agree here: no verdict
        b = normal[i] / np.linalg.norm(normal[i])
        CONVENTION[version] = (
            "matrix" if abs(b @ by_matrix) > abs(b @ by_inverse) else "inverse transpose"
        )
        return CONVENTION[version]
    return None
