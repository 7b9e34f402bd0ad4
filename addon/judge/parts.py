"""Blender's hits on an object recognised part by part, given to the part hit.

Blender's ray casting names the object, not the part of its mesh it hit: each such hit is
the part whose exact surface lies nearest Blender's point (the parts of one mesh share no
vertex, so the nearest is the one hit, but for rays grazing where two parts touch).
"""

from __future__ import annotations

import numpy as np

from ..analytic.kinds import Kind
from .answer import UNMODELLED, OtherHits


def to_parts(other: OtherHits, parts: list[list[int]], shapes: list[Kind]) -> None:
    """Hits whose object index is len(shapes) + a (the a-th object of ``parts``: its
    modelled parts' indices) made the nearest modelled part's, in place; a hit outside
    every one of their bounding spheres is on a part that is not modelled (UNMODELLED):
    a mesh's faces lie inside its vertices' sphere."""
    m = len(shapes)
    for a, members in enumerate(parts):
        rows = np.flatnonzero(other.obj == m + a)
        if not len(rows):
            continue
        points = other.point[rows]
        distance = np.stack([shapes[j].distance(points) for j in members], axis=1)
        inside = np.zeros(distance.shape, bool)
        for k, j in enumerate(members):
            centre, radius = shapes[j].bounding_sphere()
            reach = radius * (1 + 1e-5) + 2.0**-17 * (1 + float(np.abs(centre).max()))
            inside[:, k] = np.linalg.norm(points - centre, axis=1) <= reach
        distance = np.where(inside, distance, np.inf)
        nearest = distance.argmin(axis=1)
        on_one = inside.any(axis=1)
        other.obj[rows] = np.where(on_one, np.asarray(members)[nearest], UNMODELLED)
