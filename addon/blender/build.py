"""Blender objects from analytic primitives: the demo's seed scene and the tests' scenes."""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..analytic.shapes import Box, Cylinder, Shape, Sphere


def _link(obj: bpy.types.Object, collection) -> bpy.types.Object:
    collection = collection or bpy.context.scene.collection
    if obj.name not in collection.objects:
        for c in list(obj.users_collection):
            c.objects.unlink(obj)
        collection.objects.link(obj)
    return obj


def add_object(
    shape: Shape,
    segments: int = 64,
    rings: int | None = None,
    fill: str | None = None,
    collection=None,
) -> bpy.types.Object:
    """A mesh object Blender shows for ``shape``, named like it.

    Spheres are UV spheres (``segments`` x ``rings``), cylinders use ``fill`` for their
    ends (NGON when capped, NOTHING when open, unless given), boxes are cubes placed by
    scale when their edges follow the axes and by their vertices otherwise.
    """
    if isinstance(shape, Sphere):
        bpy.ops.mesh.primitive_uv_sphere_add(
            segments=segments,
            ring_count=rings or max(3, segments // 2),
            radius=shape.radius,
            location=shape.center.tolist(),
        )
        obj = bpy.context.object
    elif isinstance(shape, Cylinder):
        obj = _add_cylinder(shape, segments, fill or ("NGON" if shape.capped else "NOTHING"))
    elif isinstance(shape, Box):
        obj = _add_box(shape)
    else:
        raise TypeError(f"not a primitive: {shape!r}")
    obj.name = shape.name
    obj.data.name = shape.name
    return _link(obj, collection)


def _add_cylinder(cyl: Cylinder, segments: int, fill: str) -> bpy.types.Object:
    axis = cyl.axis
    mid = ((cyl.c1 + cyl.c2) / 2).tolist()
    along = np.flatnonzero(axis)
    # Along a world axis the mesh is turned by permuting its coordinates, which is exact
    # (an object rotation of 90 degrees is not: cos(pi/2) is -4.4e-8 in float32).
    exact = len(along) == 1
    rotation = (0, 0, 0) if exact else Vector((0, 0, 1)).rotation_difference(Vector(axis.tolist()))
    bpy.ops.mesh.primitive_cylinder_add(
        vertices=segments,
        radius=cyl.radius,
        depth=cyl.height,
        end_fill_type=fill,
        location=mid,
        rotation=rotation if exact else rotation.to_euler(),
    )
    obj = bpy.context.object
    if exact:
        i = int(along[0])
        sign = float(np.sign(axis[i]))
        perm = np.zeros((4, 4))
        perm[3, 3] = 1
        perm[i, 2] = sign  # local z -> the axis, from c1 to c2
        others = [a for a in range(3) if a != i]
        perm[others[0], 0], perm[others[1], 1] = 1, sign  # keep the turn proper
        obj.data.transform(Matrix(perm.tolist()))
    return obj


def _add_box(box: Box) -> bpy.types.Object:
    centre = box.apex + box.edges.sum(axis=0) / 2
    axis_of = np.argmax(np.abs(box.edges), axis=1)
    if box.is_axis_aligned() and sorted(axis_of) == [0, 1, 2]:
        # A cube (vertices +-1) scaled per axis: e_i along local axis i keeps the apex
        # at the local (-1, -1, -1) corner, so the recogniser gives back apex and edges.
        bpy.ops.mesh.primitive_cube_add(size=2, location=centre.tolist())
        obj = bpy.context.object
        order = np.argsort(axis_of)
        obj.scale = [box.edges[order[i], i] / 2 for i in range(3)]
        return obj
    # Sheared or rotated: the corners themselves, under an identity transform.
    mesh = bpy.data.meshes.new(box.name)
    corners = box.vertices()  # index = 4 i + 2 j + k for apex + i e1 + j e2 + k e3
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    if np.linalg.det(box.edges) < 0:
        quads = [q[::-1] for q in quads]
    mesh.from_pydata(corners.tolist(), [], quads)
    mesh.update()
    obj = bpy.data.objects.new(box.name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.matrix_world = Matrix.Identity(4)
    return obj
