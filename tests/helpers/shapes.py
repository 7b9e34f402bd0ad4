"""Primitives of every kind with known parameters, and what they are by definition.

``inside`` and ``implicit`` say where a solid is from each kind's definition (its
canonical shape under its map, solved with numpy's linear algebra), not from the hit
formulas, so tests of the kernels check them against something they did not compute.
"""

from __future__ import annotations

import numpy as np

from addon.analytic.kinds import (
    Box,
    Cone,
    Cylinder,
    Disc,
    Ellipsoid,
    EllipticCylinder,
    Plane,
    Sphere,
)

ALL_KINDS = ("sphere", "ellipsoid", "cylinder", "elliptic_cylinder", "cone", "box", "plane", "disc")


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def random_affine(rng, low=0.3, high=3.0, shear=0.4) -> np.ndarray:
    """A random 3x3 map: a rotation, per-axis scales, a shear, sometimes left-handed."""
    m = random_rotation(rng) @ np.diag(rng.uniform(low, high, 3))
    m = m @ (np.eye(3) + np.triu(rng.normal(size=(3, 3)) * shear, 1))
    if rng.random() < 0.3:
        m[:, 0] *= -1
    return m


def random_shape(rng, kind: str, name: str, c=None):
    """One primitive of ``kind`` about the point c (random), of size about 1 to 3."""
    c = rng.uniform(-6, 6, 3) if c is None else np.asarray(c, float)
    if kind == "sphere":
        return Sphere(name, c, rng.uniform(0.3, 2.5))
    if kind == "ellipsoid":
        return Ellipsoid(name, c, random_affine(rng))
    if kind == "cylinder":
        axis = rng.normal(size=3)
        half = rng.uniform(0.3, 3) * axis / np.linalg.norm(axis)
        return Cylinder(name, c - half, c + half, rng.uniform(0.2, 2), rng.random() < 0.6)
    if kind == "elliptic_cylinder":
        a = random_affine(rng)
        return EllipticCylinder(name, c - a[:, 2] / 2, a, rng.random() < 0.6)
    if kind == "cone":
        a = random_affine(rng)
        ratio = 0.0 if rng.random() < 0.5 else rng.uniform(0.1, 0.8)
        return Cone(name, c - a[:, 2] / 2, a, ratio, rng.random() < 0.7)
    if kind == "box":
        edges = random_rotation(rng) * rng.uniform(0.3, 4, 3)
        if rng.random() < 0.5:  # sheared, and sometimes left-handed
            edges = edges + rng.normal(size=(3, 3)) * 0.4
            edges[0] *= -1
        return Box(name, c, edges)
    if kind == "plane":
        e = random_affine(rng)[:, :2].T
        return Plane.spanned(name, c - e.sum(axis=0) / 2, e[0], e[1])
    if kind == "disc":
        e = random_affine(rng)[:, :2].T
        return Disc.spanned(name, c, e[0], e[1])
    raise ValueError(kind)


def random_shapes(rng, n=12, kinds=("sphere", "cylinder", "cylinder", "box")) -> list:
    """n primitives cycling through ``kinds`` (by default the three of the seed)."""
    return [
        random_shape(rng, kinds[i % len(kinds)], f"{kinds[i % len(kinds)][:3]}{i}")
        for i in range(n)
    ]


def canonical(shape, p: np.ndarray) -> np.ndarray:
    """Points in the canonical coordinates of an affine kind: A^-1 (p - origin) by solve."""
    return np.linalg.solve(shape.axes, (np.asarray(p) - shape.origin).T).T


def implicit(shape, p: np.ndarray) -> np.ndarray:
    """A function negative inside the solid, zero on its curved surface (for gradients)."""
    p = np.asarray(p, float).reshape(-1, 3)
    if isinstance(shape, Sphere):
        return np.linalg.norm(p - shape.center, axis=1) - shape.radius
    if isinstance(shape, Cylinder):
        z = (p - shape.c1) @ shape.axis
        radial = (p - shape.c1) - z[:, None] * shape.axis
        return np.linalg.norm(radial, axis=1) - shape.radius
    s = canonical(shape, p)
    if isinstance(shape, Ellipsoid):
        return (s**2).sum(axis=1) - 1
    if isinstance(shape, EllipticCylinder):
        return s[:, 0] ** 2 + s[:, 1] ** 2 - 1
    if isinstance(shape, Cone):
        g = 1 - shape.ratio
        return np.hypot(s[:, 0], s[:, 1]) - (1 - g * s[:, 2])
    raise TypeError(shape)


def inside(shape, p: np.ndarray) -> np.ndarray:
    """Strictly inside the solid, by the definition of each kind (not the hit formulas)."""
    p = np.asarray(p, float).reshape(-1, 3)
    if isinstance(shape, (Plane, Disc)):
        return np.zeros(len(p), bool)
    if isinstance(shape, Box):
        s = np.linalg.solve(shape.edges.T, (p - shape.apex).T).T
        return np.all((s > 0) & (s < 1), axis=1)
    if isinstance(shape, (Sphere, Ellipsoid)):
        return implicit(shape, p) < 0
    if isinstance(shape, Cylinder):
        z = (p - shape.c1) @ shape.axis
        return (implicit(shape, p) < 0) & (z > 0) & (z < shape.height) & shape.capped
    s = canonical(shape, p)
    between = (s[:, 2] > 0) & (s[:, 2] < 1)
    return (implicit(shape, p) < 0) & between & shape.capped


def outward_normal(shape, p: np.ndarray) -> np.ndarray:
    """The outward normal at surface points by the definition: the numerical gradient of
    the implicit function on curved parts, the end planes' and faces' normals elsewhere."""
    p = np.asarray(p, float).reshape(-1, 3)
    if isinstance(shape, Box):
        grad = np.linalg.inv(shape.edges.T)
        s = (p - shape.apex) @ grad.T
        dist = (
            np.concatenate([np.abs(s), np.abs(1 - s)], axis=1)
            / np.linalg.norm(grad, axis=1)[[0, 1, 2, 0, 1, 2]]
        )
        face = np.argmin(dist, axis=1)
        sign = np.where(face < 3, -1.0, 1.0)
        g = grad[face % 3]
        return sign[:, None] * g / np.linalg.norm(g, axis=1)[:, None]
    if isinstance(shape, (Plane, Disc)):
        n = np.cross(shape.axes[:, 0], shape.axes[:, 1])
        return np.broadcast_to(n / np.linalg.norm(n), p.shape)
    h = 1e-6 * (1 + np.abs(p).max())
    grad = np.stack(
        [(implicit(shape, p + h * e) - implicit(shape, p - h * e)) / (2 * h) for e in np.eye(3)],
        axis=1,
    )
    grad /= np.linalg.norm(grad, axis=1)[:, None]
    if isinstance(shape, (Sphere, Ellipsoid)):
        return grad
    # End discs: where the point is nearer an end plane than the curved side.
    if isinstance(shape, Cylinder):
        z = (p - shape.c1) @ shape.axis
        side = np.abs(implicit(shape, p)) < np.minimum(np.abs(z), np.abs(z - shape.height))
        cap = np.where((z < shape.height / 2)[:, None], -shape.axis, shape.axis)
        return np.where(side[:, None], grad, cap)
    s = canonical(shape, p)
    inv_t = np.linalg.inv(shape.axes).T
    ends = np.where((s[:, 2] < 0.5)[:, None], -inv_t[:, 2], inv_t[:, 2])
    ends /= np.linalg.norm(ends, axis=1)[:, None]
    side = np.abs(implicit(shape, p)) < np.minimum(np.abs(s[:, 2]), np.abs(s[:, 2] - 1))
    return np.where(side[:, None], grad, ends)
