"""Blender's data as numpy arrays, read once: meshes (their vertices and the triangles
Blender ray casts against) and matrices. Everything past this point works on arrays."""

from __future__ import annotations

import bpy
import numpy as np


def mesh_arrays(mesh: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertex coordinates (V, 3) and the triangles Blender ray casts against (T, 3)."""
    verts = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", verts)
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    return verts.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3)


def fill_triangles(mesh: bpy.types.Mesh, verts: np.ndarray, tris: np.ndarray) -> None:
    """An empty mesh given (V, 3) vertices and (T, 3) triangles, in bulk (by foreach_set,
    not from_pydata: its lists of a million triangles take seconds); the caller updates it."""
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    mesh.loops.add(3 * len(tris))
    mesh.loops.foreach_set("vertex_index", tris.astype(np.int32).ravel())
    mesh.polygons.add(len(tris))
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * len(tris), 3, dtype=np.int32))


def matrix_array(matrix) -> np.ndarray:
    """(4, 4) float64 of a mathutils Matrix (or any nested sequence)."""
    return np.array(matrix, dtype=np.float64)


def evaluated_arrays(obj: bpy.types.Object, depsgraph) -> tuple[np.ndarray, np.ndarray]:
    """mesh_arrays of the object's evaluated mesh (its own mesh when nothing changes it)."""
    evaluated = obj.evaluated_get(depsgraph)
    if shares_its_mesh(obj):
        return mesh_arrays(evaluated.data)
    mesh = evaluated.to_mesh()
    try:
        return mesh_arrays(mesh)
    finally:
        evaluated.to_mesh_clear()


def shares_its_mesh(obj: bpy.types.Object) -> bool:
    """Whether the object's evaluated mesh is its mesh datablock as it is, the same for
    every object using it (linked duplicates): no modifiers, no shape keys."""
    return not obj.modifiers and obj.data.shape_keys is None
