"""Reading a mesh as a disc: a flat sheet whose outline is one regular polygon in the
ellipse's own coordinates, filled (by one face, or by a fan about the centre).
"""

from __future__ import annotations

import numpy as np

from ..kinds import Disc
from .base import MeshArrays, Recogniser, transform
from .mesh import (
    ON_SURFACE,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    conic_fit,
    flat_mesh,
    principal_axes,
    regular_polygon,
    rounded_section,
)
from .resolution import Resolution, polygon_triangles, sagitta


class DiscRecogniser(Recogniser):
    kind = Disc
    LEVEL = "vertices"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        centre, n, basis = flat_mesh(mesh)
        rim = mesh.boundary_loops()[0]
        inner = np.setdiff1d(np.arange(len(mesh.v)), rim)
        xy = (mesh.v - centre) @ basis.T
        ellipse = conic_fit(xy[rim])
        if ellipse is None:
            raise NotPrimitive("its outline is no ellipse")
        c2, q = ellipse
        (a0, a1), (b0, b1) = principal_axes(q)
        a, b = a0 * basis[0] + a1 * basis[1], b0 * basis[0] + b1 * basis[1]
        a, b = rounded_section(a, b, np.cross(basis[0], basis[1]))  # a circle's, if nearly
        origin = centre + c2 @ basis
        shape = Disc.spanned("", origin, a, b)
        s = shape.canonical(mesh.v)
        rho = np.hypot(s[:, 0], s[:, 1])
        if np.abs(rho[rim] - 1).max() > ON_SURFACE:
            raise NotPrimitive("its outline is not on one ellipse")
        if not regular_polygon(np.sort(np.arctan2(s[rim, 1], s[rim, 0]))):
            raise NotPrimitive("its outline is not a regular polygon in its own coordinates")
        if len(inner) > 1 or (len(inner) == 1 and rho[inner[0]] > ON_SURFACE):
            raise NotPrimitive("has vertices inside its outline other than a centre")
        segments = len(rim)
        polygon = 0.5 * segments * np.sin(2 * np.pi / segments)  # canonical area
        area = mesh.area2.sum() / 2 / abs(np.linalg.det(shape.axes))  # in canonical units
        if abs(area - polygon) > ON_SURFACE * polygon:
            raise NotPrimitive("its faces do not fill its outline")
        widest = float(np.linalg.svd(shape.section(), compute_uv=False)[0])
        poke = float(np.maximum(rho[rim] - 1, 0).max() * widest)
        deviation = Deviation(widest * (1 - np.cos(np.pi / segments)), poke, 0.0)
        fill = "TRIFAN" if len(inner) else "NGON"
        return Recognition(
            shape,
            deviation=deviation,
            detail={"mesh": "circle", "vertices": segments, "fill": fill},
        )

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        phi = np.arange(segments) * 2 * np.pi / segments
        verts = np.c_[np.cos(phi), np.sin(phi), np.zeros(segments)]
        if fill == "TRIFAN":
            verts = np.vstack([verts, [0.0, 0, 0]])
            faces = [(j, (j + 1) % segments, segments) for j in range(segments)]
        else:
            fill, faces = "NGON", [tuple(range(segments))]
        return MeshArrays(
            verts,
            faces,
            transform(shape.axes, shape.origin),
            {"mesh": "circle", "vertices": segments, "fill": fill},
        )

    # -- mesh resolution
    @staticmethod
    def resolution_at(shape, level, detail):
        """The outline's polygon: the sagitta of its widest semi-axis's circle (as ``fit``
        measures it); its faces lie in its plane, so its normals are exact at any."""
        widest = float(np.linalg.svd(shape.section(), compute_uv=False)[0])
        fill = detail.get("fill", "NGON")
        return Resolution(
            "circle",
            {"vertices": level},
            polygon_triangles(level, fill),
            sagitta(widest, level),
            0.0,
        )
