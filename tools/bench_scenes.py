"""The benchmark's scenes and cameras (numpy only, so a process measuring memory needs no bpy)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from addon.analytic.kinds import (
    Box,
    Cone,
    Cylinder,
    Disc,  # noqa: E402
    Ellipsoid,
    EllipticCylinder,
    Plane,
    Sphere,
)
from addon.analytic.rays import Grid  # noqa: E402

WINDOW = (32.0, 18.0)  # world width and height the camera frames, at depth 40
DEPTH = 40.0


# -- scenes and cameras ------------------------------------------------------------------


SEED_KINDS = ("sphere", "cylinder", "box")
ALL_KINDS = ("sphere", "cylinder", "box", "ellipsoid", "elliptic_cylinder", "cone", "plane", "disc")


def primitives(m: int, cover: float, seed: int = 1, kinds: tuple = SEED_KINDS) -> list:
    """m primitives of ``kinds`` in turn under random transforms, covering the frame about
    ``cover`` times (the seed's three kinds by default)."""
    rng = np.random.default_rng(seed)
    area = WINDOW[0] * WINDOW[1] * cover / m  # projected area per object
    shapes = []
    for i in range(m):
        c = np.array(
            [
                rng.uniform(-0.5, 0.5) * WINDOW[0],
                rng.uniform(-0.5, 0.5) * WINDOW[1],
                rng.uniform(-4, 4),
            ]
        )
        size = np.sqrt(area / np.pi) * rng.uniform(0.7, 1.3)
        kind = kinds[i % len(kinds)]
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        stretch = q * (size * rng.uniform(0.6, 1.3, 3))[:, None]  # an uneven scale, turned
        if kind == "sphere":
            shapes.append(Sphere(f"sphere{i}", c, size))
        elif kind == "cylinder":
            axis = rng.normal(size=3)
            axis *= size * 0.9 / np.linalg.norm(axis)
            shapes.append(Cylinder(f"cylinder{i}", c - axis, c + axis, size * 0.6, True))
        elif kind == "box":
            edges = q * (size * rng.uniform(0.8, 1.4, 3))[:, None]
            shapes.append(Box(f"box{i}", c - edges.sum(axis=0) / 2, edges))
        elif kind == "ellipsoid":
            shapes.append(Ellipsoid(f"ellipsoid{i}", c, stretch.T))
        elif kind == "elliptic_cylinder":
            a = stretch.T * [0.6, 0.6, 1.8]
            shapes.append(EllipticCylinder(f"ecylinder{i}", c - a[:, 2] / 2, a, True))
        elif kind == "cone":
            a = stretch.T * [1.0, 1.0, 1.8]
            shapes.append(Cone(f"cone{i}", c - a[:, 2] / 2, a, 0.3 * (i % 2), True))
        elif kind == "plane":
            e = stretch[:2] * 1.6
            shapes.append(Plane.spanned(f"plane{i}", c - e.sum(axis=0) / 2, e[0], e[1]))
        else:
            shapes.append(Disc.spanned(f"disc{i}", c, stretch[0], stretch[1]))
    return shapes


def camera(width: int, height: int, ortho: bool, stride: int = 1) -> Grid:
    half_w, half_h = (
        (WINDOW[0] / 2, WINDOW[1] / 2) if ortho else (WINDOW[0] / 2 / DEPTH, WINDOW[1] / 2 / DEPTH)
    )
    corners = np.array(
        [
            [half_w, half_h, -1],
            [half_w, -half_h, -1],
            [-half_w, -half_h, -1],
            [-half_w, half_h, -1],
        ],
        float,
    )
    m = np.eye(4)
    m[:3, 3] = (0, 0, DEPTH)
    rows, cols = len(range(0, height, stride)), len(range(0, width, stride))
    return Grid(rows, cols, stride, width, height, corners, m, ortho)
