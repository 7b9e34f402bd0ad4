"""Distance from points to a primitive's surface, part by part: how far another answer lies.

A primitive's surface is made of smooth parts: a sphere has one, a cylinder its side and
(capped) two discs, a box six faces. For every point this gives the distance to each
part and that part's outward normal at the point's projection, so that an answer near
an edge (a cylinder's rim, a box's edge) can be judged against the part it is near.
"""

from __future__ import annotations

import numpy as np

from .rays import unit_rows
from .shapes import Box, Cylinder, Shape, Sphere


def surface_parts(shape: Shape, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, k) distances from the points to each of the shape's k parts, (n, k, 3) normals."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if isinstance(shape, Sphere):
        rel = p - shape.center
        dist = np.abs(np.linalg.norm(rel, axis=1) - shape.radius)
        return dist[:, None], unit_rows(rel)[:, None, :]
    if isinstance(shape, Cylinder):
        k, h, r = shape.axis, shape.height, shape.radius
        rel = p - shape.c1
        z = rel @ k
        radial = rel - z[:, None] * k
        rho = np.linalg.norm(radial, axis=1)
        beyond = np.maximum(np.maximum(-z, z - h), 0)  # past the ends, along the axis
        side = np.hypot(rho - r, beyond)
        on_axis = shape.across()  # any radial
        side_n = unit_rows(np.where(rho[:, None] > 0, radial, on_axis))
        if not shape.capped:
            return side[:, None], side_n[:, None, :]
        out = np.maximum(rho - r, 0)  # outside the discs' rim
        dist = np.stack([side, np.hypot(z, out), np.hypot(z - h, out)], axis=1)
        normals = np.stack([side_n, np.broadcast_to(-k, p.shape), np.broadcast_to(k, p.shape)], 1)
        return dist, normals
    if isinstance(shape, Box):
        grad = shape.grad  # row i: gradient of the local coordinate s_i
        height = 1.0 / np.linalg.norm(grad, axis=1)  # distance between opposite faces
        s = (p - shape.apex) @ grad.T
        excess = np.maximum(np.maximum(-s, s - 1), 0) * height  # outside the slab, per axis
        dist, normals = [], []
        for i in range(3):
            others = [j for j in range(3) if j != i]
            aside = np.linalg.norm(excess[:, others], axis=1)  # off the face's parallelogram
            for val, sign in ((0.0, -1.0), (1.0, 1.0)):
                dist.append(np.hypot((s[:, i] - val) * height[i], aside))
                normals.append(np.broadcast_to(sign * grad[i] * height[i], p.shape))
        return np.stack(dist, axis=1), np.stack(normals, axis=1)
    raise TypeError(f"not a primitive: {shape!r}")


def surface_distance(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Unsigned distance from each of the (n, 3) points to the shape's surface.

    Exact for spheres and cylinders (capped or open) and for axis-aligned boxes; for a
    sheared box, exact where the nearest point lies inside a face, close near its edges.
    """
    return surface_parts(shape, points)[0].min(axis=1)


def contains(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Whether each (n, 3) point lies strictly inside the solid (never, for an open tube)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if isinstance(shape, Sphere):
        return np.linalg.norm(p - shape.center, axis=1) < shape.radius
    if isinstance(shape, Cylinder):
        if not shape.capped:
            return np.zeros(len(p), bool)
        rel = p - shape.c1
        z = rel @ shape.axis
        rho = np.linalg.norm(rel - z[:, None] * shape.axis, axis=1)
        return (z > 0) & (z < shape.height) & (rho < shape.radius)
    s = (p - shape.apex) @ shape.grad.T
    return np.all((s > 0) & (s < 1), axis=1)
