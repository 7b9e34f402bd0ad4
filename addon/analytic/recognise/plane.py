"""Reading a mesh as a plane: a flat sheet whose outline's edges run along two directions
and whose triangles tile the parallelogram they bound (a one-face plane, a subdivided
grid); the apex and the order of the edges as the mesh was built.
"""

from __future__ import annotations

import numpy as np

from ..kinds import Plane
from ..vec import cross_rows, norm_rows
from .base import MeshArrays, Recogniser, transform
from .mesh import PARALLEL, Deviation, Mesh, NotPrimitive, Recognition, affine, flat_mesh


class PlaneRecogniser(Recogniser):
    kind = Plane
    own_frame = True
    NO_RESOLUTION = "a plane is flat: its mesh is its exact surface at any resolution"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        centre, n, basis = flat_mesh(mesh)
        boundary = mesh.edge_key[mesh.edge_faces == 1]
        nv = len(mesh.v)
        d = np.take(mesh.v, boundary % nv, axis=0) - np.take(mesh.v, boundary // nv, axis=0)
        d = d / norm_rows(d)[:, None]
        first = d[0]
        other = np.abs(d @ first) < 1 - PARALLEL
        if not other.any() or np.any(np.abs(d[other] @ d[other][0]) < 1 - PARALLEL):
            raise NotPrimitive("its outline is not a parallelogram")
        dirs = np.array([first, d[other][0]])
        across = cross_rows(n[None], dirs)  # in-plane normals of the two pairs of edges
        h = mesh.v @ across.T
        lo, hi = h.min(axis=0), h.max(axis=0)
        # Corners: where the extreme lines of the two pairs cross, in the sheet's plane;
        # corner 2 i + j at (lo or hi along the first pair's normal, lo or hi along the other).
        m = np.stack([across[0], across[1], n])
        # One solve each (the corners' rounding decides ties of the apex below).
        corners = np.array(
            [
                np.linalg.solve(m, [h0, h1, centre @ n])
                for h0 in (lo[0], hi[0])
                for h1 in (lo[1], hi[1])
            ]
        )
        area = float(norm_rows(cross_rows(corners[2] - corners[0], corners[1] - corners[0])))
        if abs(mesh.area2.sum() / 2 - area) > 1e-4 * area:
            raise NotPrimitive("its faces do not cover a parallelogram")
        if norm_rows(mesh.v[None] - corners[:, None]).min(axis=1).max() > mesh.tol:
            raise NotPrimitive("a parallelogram's corner is not a vertex")
        own = affine(local, corners)  # the apex and edges as the mesh was built
        apex_i = int(np.lexsort((own[:, 2], own[:, 1], own[:, 0], own.sum(axis=1)))[0])
        ends = [apex_i ^ 2, apex_i ^ 1]  # its neighbours; apex_i ^ 3 is the opposite corner
        edges = corners[ends] - corners[apex_i]
        order = np.argsort(np.argmax(np.abs(own[ends] - own[apex_i]), axis=1), kind="stable")
        edges = edges[order]
        shape = Plane.spanned("", corners[apex_i], edges[0], edges[1])
        detail = {"mesh": "plane" if len(mesh.v) == 4 else "grid", "vertices": len(mesh.v)}
        return Recognition(shape, deviation=Deviation(0.0, 0.0, 0.0), detail=detail)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        verts = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        return MeshArrays(
            verts, [(0, 1, 2, 3)], transform(shape.axes, shape.origin), {"mesh": "plane"}
        )
