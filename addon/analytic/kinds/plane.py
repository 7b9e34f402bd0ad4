"""Plane: a parallelogram, apex A and two edge vectors e1, e2 (Blender's plane or a grid
under any transform).

Flat (``flat``): a ray meets it where it crosses its plane inside the parallelogram;
on an edge is no hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import UNIT_CORNERS, spanning, vec
from .flat import FlatKind


@dataclass(frozen=True)
class Plane(FlatKind):
    kind = "plane"
    JSON = (
        {
            "apex": "[x, y, z]: a corner",
            "edges": "[e1, e2]: the two edges from it (a parallelogram)",
        },
    )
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
