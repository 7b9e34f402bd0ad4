"""Reading a mesh as a box: any closed mesh whose triangles tile the six faces of a
parallelepiped (Blender's cube under any transform, sheared too, a subdivided cube, a
square prism whatever its cap fill); the apex and the order of the edges as the mesh was
built.
"""

from __future__ import annotations

import numpy as np

from ..kinds import Box
from ..kinds.base import UNIT_CORNERS
from ..vec import angle_deg, cross_rows, norm_rows
from .base import MeshArrays, Recogniser, transform
from .mesh import ON_SURFACE, PARALLEL, Deviation, Mesh, NotPrimitive, Recognition, affine


class BoxRecogniser(Recogniser):
    kind = Box
    own_frame = True
    NO_RESOLUTION = "a box's faces are flat: its mesh is its exact surface at any resolution"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return box_from(mesh, local)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        """A cube (vertices +-1) mapped by [e1/2 e2/2 e3/2]: its own (-1, -1, -1) corner is
        the apex, so the recogniser gives back apex and edges."""
        verts = UNIT_CORNERS * 2 - 1
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        centre = shape.apex + shape.edges.sum(axis=0) / 2
        m = shape.edges.T / 2
        return MeshArrays(verts, quads, transform(m, centre), {"mesh": "cube"})


def box_from(mesh: Mesh, local: np.ndarray) -> Recognition:
    """A parallelepiped whose six faces the triangles tile. ``local`` maps world points to
    the mesh's own coordinates, where the apex and the order of the edges are chosen (so a
    cube's apex is its own (-1, -1, -1) corner, as it was built)."""
    mesh.check_closed()
    axes, left = [], np.ones(len(mesh.t), bool)
    while left.any():  # group the faces by normal direction, largest first
        if len(axes) == 3:
            raise NotPrimitive("has faces in more than three directions")
        ref = mesh.normal[np.argmax(np.where(left, mesh.area2, -1.0))]  # the first largest
        left &= 1 - np.abs(mesh.normal @ ref) > PARALLEL
        axes.append(ref)
    if len(axes) != 3:
        raise NotPrimitive("has faces in fewer than three directions")
    n = np.array(axes)
    if abs(np.linalg.det(n)) < 1e-6:
        raise NotPrimitive("its face directions do not span a volume")
    h = mesh.v @ n.T  # (V, 3) heights along each face normal
    lo, hi = h.min(axis=0), h.max(axis=0)
    tol = mesh.tol
    tri_h = np.take(h, mesh.t, axis=0)  # (T, 3 vertices, 3 axes)
    # (T, 6): the triangle lies in that face (its three vertices do), at lo then at hi.
    on = np.concatenate(
        [(np.abs(tri_h - lo) <= tol).all(axis=1), (np.abs(tri_h - hi) <= tol).all(axis=1)], axis=1
    )
    if not np.all(on.sum(axis=1) == 1):
        raise NotPrimitive("has faces across the inside of a parallelepiped")
    # The corners: where three face planes meet; each face's triangles must tile it.
    inv = np.linalg.inv(n)
    corners = (np.where(UNIT_CORNERS.astype(bool), hi, lo)) @ inv.T  # (8, 3)
    edges_w = corners[[4, 2, 1]] - corners[0]
    face = norm_rows(cross_rows(edges_w[[1, 0, 0]], edges_w[[2, 2, 1]]))  # face a: the other two
    face = np.r_[face, face]
    area = mesh.area2 @ on / 2
    if np.any(np.abs(area - face) > ON_SURFACE * face):
        raise NotPrimitive("its faces do not cover a parallelepiped")
    if norm_rows(mesh.v[None] - corners[:, None]).min(axis=1).max() > tol:
        raise NotPrimitive("a parallelepiped's corner is not a vertex")
    # Apex and edges as the mesh was built: its own lowest corner, edges along its axes.
    own = affine(local, corners)
    apex_i = int(np.lexsort((own[:, 2], own[:, 1], own[:, 0], own.sum(axis=1)))[0])
    ends = [apex_i ^ 4, apex_i ^ 2, apex_i ^ 1]  # the corners one edge away (4 i + 2 j + k)
    edges = corners[ends] - corners[apex_i]
    order = np.argsort(np.argmax(np.abs(own[ends] - own[apex_i]), axis=1), kind="stable")
    try:
        shape = Box("", corners[apex_i], edges[order])
    except ValueError as err:
        raise NotPrimitive(f"is a box under a degenerate transform ({err})") from None
    detail = {"mesh": "cube"} if len(mesh.v) == 8 else {"mesh": "box", "vertices": len(mesh.v)}
    return Recognition(shape, deviation=box_deviation(mesh, n, lo, hi, tri_h, on), detail=detail)


def box_deviation(mesh: Mesh, n: np.ndarray, lo, hi, tri_h: np.ndarray, on) -> Deviation:
    """The mesh's deviation from its box: how far a face's vertices lie inside its plane
    (the planes pass through the outermost vertices: none lies outside), and the angle of
    each triangle's normal to its face's. Flat triangles are farthest at a vertex. Zero
    for a box built exactly; a vertex moved by 1e-4 moves its faces' triangles so far."""
    which = on.argmax(axis=1)  # per triangle its face: axis which % 3, at lo (< 3) or hi
    axis = which % 3
    plane = np.where(which < 3, lo[axis], hi[axis])
    heights = np.take_along_axis(tri_h, axis[:, None, None], axis=2)[..., 0]  # (T, 3)
    gap = float(np.abs(heights - plane[:, None]).max(initial=0))
    if gap <= 16 * np.finfo(float).eps * float(np.abs(mesh.v).max(initial=0)):
        gap = 0.0  # the rounding of the heights themselves: a box built exactly
    turn = angle_deg(mesh.normal, n[axis])  # to the face's normal, or its opposite
    return Deviation(gap, 0.0, float(np.minimum(turn, 180 - turn).max(initial=0)))
