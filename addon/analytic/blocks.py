"""Image-space culling: the block of a camera's pixels an object can reach.

For an orthographic grid the block is the object's bounding rectangle mapped to pixel
rows and columns; for a perspective grid it is the bounding box of its bounding
sphere's projection (conservative: the projections of the corners of a box around
the sphere). Blocks are a pixel wider than needed on every side, so that rounding
never loses a pixel: the seed's exact tests then run on the block's pixels only, and
no ray is tested against an object it cannot reach.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .rays import CHUNK, Grid, Rays
from .shapes import Bounds, Shape, rect

MARGIN = 1  # pixels


def block_around(grid: Grid, rows_f: np.ndarray, cols_f: np.ndarray) -> tuple[int, int, int, int]:
    """Integer [r0, r1) x [c0, c1) around fractional pixel coordinates, clipped."""
    r0 = int(max(np.floor(rows_f.min()) - MARGIN, 0))
    r1 = int(min(np.ceil(rows_f.max()) + MARGIN + 1, grid.rows))
    c0 = int(max(np.floor(cols_f.min()) - MARGIN, 0))
    c1 = int(min(np.ceil(cols_f.max()) + MARGIN + 1, grid.cols))
    return r0, max(r1, r0), c0, max(c1, c0)


def camera_axes(grid: Grid) -> tuple[np.ndarray, np.ndarray] | None:
    """The camera's world unit axes (columns) and their lengths, if its matrix has no shear."""
    m3 = grid.matrix[:3, :3]
    gram = m3.T @ m3
    scale = np.sqrt(np.diag(gram))
    if np.abs(gram - np.diag(np.diag(gram))).max() > 1e-6 * scale.max() ** 2:
        return None
    return m3 / scale, scale


def block(rays: Rays, shape: Shape, bounds: Bounds) -> tuple[int, int, int, int]:
    """The pixel block [r0, r1) x [c0, c1) of a camera grid that may reach ``shape``."""
    grid = rays.grid
    full = (0, grid.rows, 0, grid.cols)
    axes = camera_axes(grid)
    if axes is None:  # a sheared camera: no shortcut, every pixel is tested
        return full
    unit_axes, scale = axes
    origin = grid.matrix[:3, 3]
    if grid.ortho:
        u, v, _ = rays.frame
        x0, x1, y0, y1 = rect(shape, u, v, bounds)
        # Camera-space x, y of the rectangle's sides (the camera plane is at z = 0).
        lx = (np.array([x0, x1]) - origin @ u) / scale[0]
        ly = (np.array([y0, y1]) - origin @ v) / scale[1]
        rows_f, cols_f = grid.pixel_of(np.stack([np.repeat(lx, 2), np.tile(ly, 2)]))
        return block_around(grid, rows_f, cols_f)
    centre, radius = shape.bounding_sphere()
    local = unit_axes.T @ (centre - origin) / scale  # camera space
    r_local = radius / scale.min()
    z_plane = grid.corners[0, 2]  # the frame plane, z < 0 in front of the camera
    if local[2] - r_local >= 0:
        return (0, 0, 0, 0)  # wholly behind the camera
    if local[2] + r_local > 0.01 * z_plane:
        return full  # around the camera's plane: projected bounds are unbounded
    corners = (
        local[:, None]
        + r_local
        * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float).T
    )
    xy = corners[:2] * (z_plane / corners[2])
    rows_f, cols_f = grid.pixel_of(xy)
    return block_around(grid, rows_f, cols_f)


def block_pieces(rays: Rays, shape: Shape, bounds: Bounds) -> Iterator[np.ndarray]:
    """Ray indices of the pixels in the shape's block, a few rows (about CHUNK rays) at a time."""
    r0, r1, c0, c1 = block(rays, shape, bounds)
    if r1 <= r0 or c1 <= c0:
        return
    cols = np.arange(c0, c1)
    step = max(1, CHUNK // len(cols))
    for r in range(r0, r1, step):
        rows = np.arange(r, min(r + step, r1))
        yield (rows[:, None] * rays.grid.cols + cols[None, :]).ravel()
