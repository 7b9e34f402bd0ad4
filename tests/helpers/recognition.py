"""What the recogniser's tests in Blender share: an object placed at random, its world
matrix, the scene read, and a snapshot of the user's data recognition must leave alone."""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Euler

from addon.blender.recognise import recognise_scene


def world(obj) -> np.ndarray:
    bpy.context.view_layer.update()
    return np.array(obj.matrix_world)


def placed(obj, scale, rng):
    """``obj`` moved up to 50 out and turned at random (``rng``), scaled by ``scale``."""
    obj.location = rng.uniform(-50, 50, 3).tolist()
    obj.rotation_euler = Euler(rng.uniform(-np.pi, np.pi, 3).tolist())
    obj.scale = scale
    return obj


def read(scene):
    """The scene's objects as the recogniser reads them, by name."""
    return {o.name: o for o in recognise_scene(scene, bpy.context.evaluated_depsgraph_get())}


def snapshot() -> dict:
    """Everything of the user's that recognition must leave alone."""
    state = {}
    for obj in bpy.data.objects:
        state[obj.name] = (tuple(map(tuple, obj.matrix_world)), obj.data.name if obj.data else None)
    for mesh in bpy.data.meshes:
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        state["mesh:" + mesh.name] = co.tobytes()
    state["counts"] = (len(bpy.data.meshes), len(bpy.data.objects), len(bpy.data.collections))
    return state
