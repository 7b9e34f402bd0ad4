"""A hit's face normal in the space of the mesh hit: what the engines ask Blender itself
when they must tell how this version maps normals (``bvh.keeps_winding``,
``ray_cast.convention``).

An object's evaluated mesh answers through Object.ray_cast; geometry a node tree makes
has no object of its own (its instances name their instancer, whose own mesh may be
empty), so its prototype's mesh arrays answer through a mathutils BVHTree of them, the
same triangles with the same winding.
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector
from mathutils.bvhtree import BVHTree


def local_normal(
    depsgraph, obj: bpy.types.Object | None, mesh: tuple | None, o: np.ndarray, d: np.ndarray
) -> np.ndarray | None:
    """The face normal (3,) where the ray ``o`` + t ``d`` (in the mesh's own space) first
    meets ``obj``'s evaluated mesh or, failing an object, ``mesh`` (verts, tris); None if
    it meets neither."""
    if obj is not None:
        hit, _loc, normal, _face = obj.evaluated_get(depsgraph).ray_cast(Vector(o), Vector(d))
        if hit:
            return np.array(normal)
    if mesh is not None:
        verts, tris = mesh
        tree = BVHTree.FromPolygons(verts.tolist(), tris.tolist(), all_triangles=True)
        loc, normal, _face, _dist = tree.ray_cast(Vector(o), Vector(d))
        if loc is not None:
            return np.array(normal)
    return None
