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
from ..instances import Inventory, flat_matrix
from ..tags import overlay_objects
from .probe import local_normal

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


# How many surfaces of objects that do not render a ray is taken past (an emitter whose
# Show Emitter is off for renders), and how far beyond each it starts again, of the
# coordinates' magnitude: Scene.ray_cast works in single precision (2^-24 relative). The
# start is a few ulps beyond the face, and twice as far each time that face is found
# again: a face of another object just behind it is not stepped over.
PASSES, BEYOND = 24, 2.0**-22


def iter_scene_ray_cast(
    scene: bpy.types.Scene,
    view_layer: bpy.types.ViewLayer,
    rays: Rays,
    modelled: list[str],
    inventory: Inventory | None = None,
) -> Generator[int, None, OtherHits]:
    """Nearest hit of every ray by ``Scene.ray_cast``, which has no batch form: one call per ray.

    Yields the number of rays done every CHUNK rays; returns the hits. ``modelled`` names
    the analytic objects in order (instances by their inventory names); a hit on any other
    object is UNMODELLED. A hit on an object the render does not show
    (``inventory.not_rendered``) is taken past: the ray goes on beyond it.
    """
    start = time.perf_counter()
    n = len(rays)
    index = {name: j for j, name in enumerate(modelled)}
    obj = np.full(n, NO_HIT)
    names: list = [None] * n
    on_instance = np.zeros(n, bool)
    point = np.full((n, 3), np.nan)
    normal = np.full((n, 3), np.nan)
    cast = scene.ray_cast
    origins, directions = rays.origins.tolist(), rays.directions.tolist()
    # Where each ray ends (a camera's far clip plane): ray_cast looks no farther. An
    # unbounded ray keeps ray_cast's own default: a distance of ~1.7e38 given explicitly
    # returned hits at 1e38 here.
    ends = None if rays.t_max is None else np.broadcast_to(rays.t_max_at(slice(None)), n).tolist()
    # A hit on an instance names the object instanced but comes with the instance's
    # matrix: that is the instance (the inventory's, by its matrix), not the object.
    own = {o.name_full: o.matrix_world.copy() for o in scene.objects}
    inventory = inventory or Inventory()
    instances = inventory.by_matrix()
    skip = set(inventory.not_rendered)
    frames: dict[tuple, int] = {}  # the matrices hits came with, by (object, matrix)
    made: dict[tuple, tuple] = {}  # of those, geometry a node tree makes: its mesh arrays
    frame_of = np.full(n, -1)
    with overlays_hidden(scene, view_layer) as depsgraph:
        for lo in range(0, n, CHUNK):
            for i in range(lo, min(lo + CHUNK, n)):
                o, d = Vector(origins[i]), Vector(directions[i])
                far = None if ends is None else ends[i]
                nudge, last = BEYOND, None
                for _ in range(PASSES):
                    if far is None:
                        hit, loc, nrm, _face, ob, matrix = cast(depsgraph, o, d)
                    else:
                        hit, loc, nrm, _face, ob, matrix = cast(depsgraph, o, d, distance=far)
                    # Past an object the render does not show at its own place (its
                    # instances are another matter: they come with their own matrices).
                    if not hit or ob.name_full not in skip or matrix != own.get(ob.name_full):
                        break
                    gap = (loc - o).length
                    again = last == (ob.name_full, _face) and gap < 4 * nudge * (1 + loc.length)
                    nudge = 2 * nudge if again else BEYOND
                    last = (ob.name_full, _face)
                    step = gap + nudge * (1.0 + max(loc.length, o.length))
                    o = o + d * step
                    far = None if far is None else far - step
                    hit = False
                if hit:
                    name = ob.name_full
                    key = (name, tuple(map(tuple, matrix)))
                    mine = matrix == own.get(name)
                    if mine and instances and (name, flat_matrix(matrix)) in instances:
                        # an instance at its object's own matrix: which of the two was hit
                        mine = own_surface_hit(depsgraph, view_layer, ob, matrix, o, d, loc)
                    if mine:
                        j = index.get(name, UNMODELLED)
                    else:  # an instance: by its matrix
                        on_instance[i] = True
                        k = instances.get((name, flat_matrix(matrix)))
                        if k is not None:
                            inst = inventory.instances[k]
                            name = inst.name
                            # its mesh as read: geometry a node tree makes has no object
                            # of its own (nor has it when the tree's object is instanced
                            # in a collection: that object's own mesh is another)
                            made[key] = inventory.meshes.get(inst.key)
                        j = index.get(name, UNMODELLED) if k is not None else UNMODELLED
                    names[i] = name
                    obj[i] = j
                    point[i] = loc
                    normal[i] = nrm
                    frame_of[i] = frames.setdefault(key, len(frames))
            yield min(lo + CHUNK, n)
        face_normals(scene, depsgraph, rays, frames, frame_of, normal, made)
    unmodelled_instance = on_instance & (obj == UNMODELLED)
    return OtherHits(obj, names, point, normal, time.perf_counter() - start, unmodelled_instance)


def own_surface_hit(depsgraph, view_layer, ob, matrix, o, d, loc) -> bool:
    """Whether Scene.ray_cast's hit ``loc`` (of the ray ``o`` + t ``d``) on ``ob`` under its
    own ``matrix`` is on the object's own surface, not on an instance of it placed at that
    very matrix (a node tree's instance at its grid's centre; a hidden prototype's at its
    own place): the object is seen, and its own mesh cast alone (Object.ray_cast, in its
    space) meets the ray there too."""
    if not ob.original.visible_get(view_layer=view_layer):
        return False
    inv = matrix.inverted_safe()
    hit, local, _normal, _face = ob.original.ray_cast(
        inv @ o, inv.to_3x3() @ d, depsgraph=depsgraph
    )
    return hit and (matrix @ local - loc).length <= 1e-5 * (1.0 + loc.length)


# How this Blender's Scene.ray_cast maps a hit's local normal to the world: "matrix" (M n,
# 4.2 to 5.0) or "inverse transpose" (5.3); found on the first hit that tells them apart.
CONVENTION: dict[str, str] = {}


def face_normals(
    scene, depsgraph, rays: Rays, frames: dict, frame_of, normal, made: dict | None = None
) -> None:
    """Blender's normals as the world normals of the faces hit, renormalised in double.

    Blender 4.2 to 5.0 map a hit's local face normal by the object's matrix M, not by its
    inverse transpose: under a non-uniform scale the normal returned is not the face's
    (50 degrees off on a squashed sphere, measured); 5.3 maps it right. Where M is no
    similarity, ``convention`` asks the mesh hit itself (in its own space it gives the
    local normal: ``probe.local_normal``; ``made`` has the mesh arrays of the frames'
    geometry a node tree makes) which one this Blender uses, and the normals are mapped
    back: the face normal is (M M^T)^-1 n for n = M n_local.
    """
    made = made or {}
    for (name, matrix), k in frames.items():
        m = np.array(matrix, dtype=np.float64)[:3, :3]
        rows = np.flatnonzero(frame_of == k)
        gram = m @ m.T
        if np.allclose(gram, np.eye(3) * np.trace(gram) / 3, rtol=1e-6, atol=0):
            continue  # a similarity maps normals like vectors: nothing to do
        mesh = made.get((name, matrix))
        if convention(scene, depsgraph, name, matrix, rays, rows, normal, mesh) == "matrix":
            normal[rows] = normal[rows] @ np.linalg.inv(gram).T
    hit = frame_of >= 0
    normal[hit] /= np.linalg.norm(normal[hit], axis=1)[:, None]


def convention(
    scene, depsgraph, name: str, matrix, rays: Rays, rows, normal, mesh: tuple | None = None
) -> str | None:
    """This Blender's convention, probed on hits ``rows`` of the object ``name`` (under
    ``matrix``: its own, or an instance's; ``mesh``: the arrays of geometry a node tree
    makes, which has no object of its own) if not known yet; None while no hit tells the
    two apart (a normal along one of the object's scaled axes is mapped alike by both:
    then it needs no mapping back either)."""
    version = bpy.app.version_string
    if version in CONVENTION:
        return CONVENTION[version]
    # Not only the scene's objects: an instanced collection's need not be linked to it.
    obj = (
        None
        if mesh is not None
        else next((o for o in bpy.data.objects if o.name_full == name), None)
    )
    if obj is None and mesh is None:
        return None
    m = np.array(matrix, dtype=np.float64)
    inv = np.linalg.inv(m)
    for i in rows[np.linspace(0, len(rows) - 1, min(len(rows), 16)).astype(int)]:
        o = inv[:3, :3] @ rays.origins[i] + inv[:3, 3]
        local = local_normal(depsgraph, obj, mesh, o, inv[:3, :3] @ rays.directions[i])
        if local is None:
            continue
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
