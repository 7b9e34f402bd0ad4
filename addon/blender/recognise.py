"""Read a scene's objects as analytic primitives, or say why an object is not one."""

from __future__ import annotations

from dataclasses import replace

import bpy
import numpy as np

from ..model import SceneObject
from .geometry import recognise_mesh

OVERLAY_COLLECTION = "Analytic Raycast Overlays"
# Object types that carry no surface Blender's ray_cast could hit: not listed at all.
NOT_GEOMETRY = {"CAMERA", "LIGHT", "LIGHT_PROBE", "SPEAKER"}


def mesh_arrays(mesh: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertex coordinates (V, 3) and the triangles Blender ray casts against (T, 3)."""
    verts = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", verts)
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    return verts.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3)


def matrix_array(matrix) -> np.ndarray:
    return np.array([list(row) for row in matrix], dtype=np.float64)


def is_overlay(obj: bpy.types.Object) -> bool:
    return any(c.name == OVERLAY_COLLECTION for c in obj.users_collection)


def recognise_object(obj: bpy.types.Object, depsgraph) -> SceneObject:
    """The primitive an object's evaluated mesh forms under its world matrix."""
    if obj.type != "MESH":
        what = "an empty has no surface" if obj.type == "EMPTY" else f"a {obj.type.lower()} object"
        return SceneObject(obj.name, None, f"{what}: only mesh objects are read")
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        verts, tris = mesh_arrays(mesh)
    finally:
        evaluated.to_mesh_clear()
    found = recognise_mesh(verts, tris, matrix_array(evaluated.matrix_world))
    reason = found.reason
    modifiers = [m.name for m in obj.modifiers if m.show_viewport]
    if reason and modifiers:
        reason = f"{reason}; changed by modifiers: {', '.join(modifiers)}"
    shape = replace(found.shape, name=obj.name) if found.shape is not None else None
    return SceneObject(obj.name, shape, reason, found.deviation, found.detail)


def scene_objects(scene: bpy.types.Scene, view_layer=None) -> list[bpy.types.Object]:
    """The objects Blender's ray_cast sees: visible in the view layer, ours left out."""
    view_layer = view_layer or scene.view_layers[0]
    return [
        obj
        for obj in scene.objects
        if obj.type not in NOT_GEOMETRY
        and obj.visible_get(view_layer=view_layer)
        and not is_overlay(obj)
    ]


def recognise_scene(scene: bpy.types.Scene, depsgraph, view_layer=None) -> list[SceneObject]:
    """Every visible object of the scene, in name order, recognised or not."""
    objects = sorted(scene_objects(scene, view_layer), key=lambda o: o.name)
    return [recognise_object(obj, depsgraph) for obj in objects]
