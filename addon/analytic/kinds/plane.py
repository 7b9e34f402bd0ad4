"""Plane: a parallelogram, apex A and two edge vectors e1, e2 (Blender's plane or a grid
under any transform).

Flat (``flat``): a ray meets it where it crosses its plane inside the parallelogram;
on an edge is no hit. Recognised from a flat sheet whose outline's edges run along two
directions and whose triangles tile the parallelogram they bound (a one-face plane, a
subdivided grid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..recognise.mesh import PARALLEL, Deviation, Mesh, NotPrimitive, Recognition, affine
from ..vec import cross_rows, norm_rows
from .base import UNIT_CORNERS, MeshArrays, spanning, transform, vec
from .flat import FlatKind, flat_mesh


@dataclass(frozen=True)
class Plane(FlatKind):
    key = "plane"
    kind = "plane"
    JSON = (
        {
            "apex": "[x, y, z]: a corner",
            "edges": "[e1, e2]: the two edges from it (a parallelogram)",
        },
    )
    NO_RESOLUTION = "a plane is flat: its mesh is its exact surface at any resolution"
    own_frame = True
    CANONICAL_CORNERS = UNIT_CORNERS * [1.0, 1.0, 0.0]

    @property
    def apex(self) -> np.ndarray:
        return self.origin

    @property
    def edges(self) -> np.ndarray:
        return self.axes[:, :2].T

    def params(self) -> dict:
        return {"apex": self.apex.tolist(), "edges": self.edges.tolist()}

    @classmethod
    def read(cls, name, fields) -> Plane:
        a, b = spanning(np.array(fields.vectors("edges", 2)), "edges")
        return cls.spanned(name, vec(fields.vector("apex"), "apex"), a, b)

    @staticmethod
    def inside(x, y):
        return (x > 0) & (x < 1) & (y > 0) & (y < 1)

    def heights(self) -> np.ndarray:
        """The distances between the parallelogram's opposite edges."""
        return 1.0 / np.linalg.norm(self.inv[:2], axis=1)

    def in_plane_excess(self, s):
        out = np.maximum(np.maximum(-s[:, :2], s[:, :2] - 1), 0) * self.heights()
        return np.hypot(out[:, 0], out[:, 1])

    def offset(self, distance, shell=False) -> Plane:
        """Every edge moved outward (distance > 0) or inward by ``distance``, in its plane."""
        h = self.heights()
        frac = np.maximum(distance, -0.49 * h) / h
        e = self.edges
        return Plane.spanned(self.name, self.apex - frac @ e, *(e * (1 + 2 * frac)[:, None]))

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

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        verts = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        return MeshArrays(
            verts, [(0, 1, 2, 3)], transform(self.axes, self.origin), {"mesh": "plane"}
        )
