"""Disc: the unit disc under centre + A s (A's first two columns the semi-axis vectors of
an ellipse): Blender's circle with a fill (NGON or TRIFAN) under any transform.

Flat (``flat``): a ray meets it where it crosses its plane inside the ellipse; on the
rim is no hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .affine import image_ellipse_of
from .base import UNIT_CORNERS, perpendicular, positive_length, spanning, vec, vector_length
from .flat import FlatKind


@dataclass(frozen=True)
class Disc(FlatKind):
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
        """The ellipse's two semi-axis vectors, as rows (2, 3)."""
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

    def image_outline(self, u, v, w, bounds):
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
