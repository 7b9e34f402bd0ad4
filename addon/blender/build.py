"""Blender objects from analytic primitives: the demo's seed scene and the tests' scenes.

One function for every kind: the kind gives its mesh as arrays (``recognise.mesh_of``), this
makes it a Blender mesh object, named like the primitive.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..analytic.kinds import Kind
from ..analytic.recognise import mesh_of


def _link(obj: bpy.types.Object, collection) -> bpy.types.Object:
    collection = collection or bpy.context.scene.collection
    if obj.name not in collection.objects:
        for c in list(obj.users_collection):
            c.objects.unlink(obj)
        collection.objects.link(obj)
    return obj


def add_object(
    shape: Kind,
    segments: int = 64,
    rings: int | None = None,
    fill: str | None = None,
    collection=None,
) -> bpy.types.Object:
    """A mesh object Blender shows for ``shape``, named like it.

    Spheres and ellipsoids are UV spheres (``segments`` x ``rings``), cylinders and cones
    have ``fill`` for their ends (NGON when capped, NOTHING when open, unless given),
    discs are circles of ``segments`` vertices. A diagonal map (a scaled cube, say) is the
    object's scale, which Blender holds exactly (a negative one mirrors, and Blender turns
    the normals with it), so that the recogniser reads back the corner the mesh was built
    from; any other map is applied to the vertices, rewound where it mirrors.
    """
    arrays = mesh_of(shape, segments, rings, fill)
    mesh = bpy.data.meshes.new(shape.name)
    m = np.asarray(arrays.matrix, dtype=np.float64)
    linear = m[:3, :3]
    diagonal = np.count_nonzero(linear - np.diag(np.diag(linear))) == 0
    verts = arrays.verts if diagonal else arrays.verts @ linear.T
    faces = [list(f) for f in arrays.faces]
    if not diagonal and np.linalg.det(linear) < 0:  # mirrored into the vertices: rewind
        faces = [f[::-1] for f in faces]
    mesh.from_pydata(verts.tolist(), [], faces)
    mesh.update()
    obj = bpy.data.objects.new(shape.name, mesh)
    obj.location = m[:3, 3].tolist()
    if diagonal:
        obj.scale = np.diag(linear).tolist()
    return _link(obj, collection)
