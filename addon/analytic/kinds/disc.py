"""Disc: the unit disc under centre + A s (A's first two columns the semi-axis vectors of
an ellipse): Blender's circle with a fill (NGON or TRIFAN) under any transform.

Flat (``flat``): a ray meets it where it crosses its plane inside the ellipse; on the
rim is no hit. Recognised from a flat sheet whose outline is one regular polygon in the
ellipse's own coordinates, filled (by one face, or by a fan about the centre).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..recognise.mesh import (
    ON_SURFACE,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    conic_fit,
    perpendicular,
    principal_axes,
    regular_polygon,
)
from .base import (
    UNIT_CORNERS,
    MeshArrays,
    positive_length,
    rounded_section,
    spanning,
    transform,
    vec,
    vector_length,
)
from .cylinder import MAX_SEGMENTS
from .flat import FlatKind, flat_mesh
from .resolution import Resolution, polygon_triangles, sagitta


@dataclass(frozen=True)
class Disc(FlatKind):
    key = "disc"
    kind = "disc"
    JSON = (
        {"center": "[x, y, z]", "normal": "[nx, ny, nz]: its side's direction", "radius": "r > 0"},
        {"center": "[x, y, z]", "section": "[a, b]: the semi-axis vectors of its ellipse"},
    )
    CANONICAL_CORNERS = (UNIT_CORNERS * 2 - 1) * [1.0, 1.0, 0.0]

    @property
    def center(self) -> np.ndarray:
        return self.origin

    def section(self) -> np.ndarray:
        """(2, 3) the ellipse's two semi-axis vectors (rows)."""
        return self.axes[:, :2].T

    def radius(self) -> float | None:
        """Its radius, if it is a circle."""
        a, b = self.section()
        r = np.linalg.norm(a)
        if abs(np.linalg.norm(b) - r) > 1e-9 * r or abs(a @ b) > 1e-9 * r * r:
            return None
        return float(r)

    def params(self) -> dict:
        r = self.radius()
        if r is not None:
            return {"center": self.center.tolist(), "normal": self.normal.tolist(), "radius": r}
        return {"center": self.center.tolist(), "section": self.section().tolist()}

    @classmethod
    def read(cls, name, fields) -> Disc:
        centre = vec(fields.vector("center"), "center")
        if fields.has("section"):
            return cls.spanned(
                name, centre, *spanning(np.array(fields.vectors("section", 2)), "section")
            )
        n = np.asarray(fields.vector("normal"))
        if not np.any(n):
            raise ValueError("normal must not be zero")
        size = vector_length(n, "normal's length")
        r = positive_length(fields.number("radius"), "radius")
        u, w = perpendicular(n / size)
        return cls.spanned(name, centre, u * r, w * r)

    def tight_extent(self, axis):
        a, b = self.section() @ axis
        c, reach = float(self.center @ axis), float(np.hypot(a, b))
        return c - reach, c + reach

    def bounding_sphere(self):
        return self.center, float(np.linalg.svd(self.section(), compute_uv=False)[0])

    def image_ellipse(self, u, v, w, bounds):
        from .affine import image_ellipse_of

        if bounds != "tight":
            return None
        return image_ellipse_of(self.center, self.section(), u, v)

    @staticmethod
    def inside(x, y):
        return x * x + y * y < 1

    def in_plane_excess(self, s):
        rho = np.hypot(s[:, 0], s[:, 1])
        radial = s[:, :2] / np.where(rho > 0, rho, 1)[:, None]
        grad = np.linalg.norm(radial @ self.inv[:2, :], axis=1)  # |grad rho| in the world
        # At the centre (rho = 0, no direction) nothing is in excess.
        excess = np.maximum(rho - 1, 0)
        return np.divide(excess, grad, out=np.zeros_like(excess), where=grad > 0)

    def offset(self, distance, shell=False) -> Disc:
        low = np.linalg.svd(self.section(), compute_uv=False)[-1]
        factor = max(1 + distance / low, 1e-6)
        return Disc.spanned(self.name, self.center, *(self.section() * factor))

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

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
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
            transform(self.axes, self.origin),
            {"mesh": "circle", "vertices": segments, "fill": fill},
        )

    # -- mesh resolution
    def resolution_levels(self, detail):
        return range(3, MAX_SEGMENTS + 1)

    def resolution_at(self, level, detail):
        """The outline's polygon: the sagitta of its widest semi-axis's circle (as ``fit``
        measures it); its faces lie in its plane, so its normals are exact at any."""
        widest = float(np.linalg.svd(self.section(), compute_uv=False)[0])
        fill = detail.get("fill", "NGON")
        return Resolution(
            "circle",
            {"vertices": level},
            polygon_triangles(level, fill),
            sagitta(widest, level),
            0.0,
        )

    def resolution_now(self, detail):
        return self.resolution_at(detail["vertices"], detail) if "vertices" in detail else None
