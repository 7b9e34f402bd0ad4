"""Image-space culling: the block of a camera's pixels an object can reach.

For an orthographic grid the block is the object's bounding rectangle mapped to pixel
rows and columns; for a perspective grid it is the bounding box of its bounding
sphere's projection (exact: the planes through the camera that touch the sphere), and
inside it the bounding box of the projection of a box around the object, where a ray
may hit it. Blocks are a pixel wider than needed on every side, so that rounding
never loses a pixel: the seed's exact tests then run on the block's pixels only, and
no ray is tested against an object it cannot reach.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .kinds import Bounds, Kind, rect
from .pixels import Pairs
from .rays import CHUNK, Grid, Rays

MARGIN = 1  # pixels


def blocks_around(grid: Grid, rows_f: np.ndarray, cols_f: np.ndarray) -> np.ndarray:
    """Integer blocks [r0, r1) x [c0, c1) around fractional pixel coordinates, clipped:
    ``rows_f``, ``cols_f`` (m, k) of m objects -> blocks (m, 4)."""
    r0 = np.maximum(np.floor(rows_f.min(axis=1)) - MARGIN, 0)
    r1 = np.minimum(np.ceil(rows_f.max(axis=1)) + MARGIN + 1, grid.rows)
    c0 = np.maximum(np.floor(cols_f.min(axis=1)) - MARGIN, 0)
    c1 = np.minimum(np.ceil(cols_f.max(axis=1)) + MARGIN + 1, grid.cols)
    return np.stack([r0, np.maximum(r1, r0), c0, np.maximum(c1, c0)], axis=1).astype(int)


def sphere_blocks(grid: Grid, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The blocks (m, 4) of a perspective frame (``grid.unit_axes`` not None) where balls
    (``centre`` (m, 3), ``radius`` (m,)) project, all at once.

    A sphere's projection is bounded along the frame's x by the two planes through the
    camera and its Y axis that touch the sphere, x = k z with
    k = (x z -+ r sqrt(x^2 + z^2 - r^2)) / (z^2 - r^2) in camera space; likewise along y.
    """
    m = len(centre)
    full = np.tile([0, grid.rows, 0, grid.cols], (m, 1))
    z_plane = grid.corners[0, 2]  # the frame plane, z < 0 in front of the camera
    x, y, z, r = camera_balls(grid, centre, radius)
    ahead = z + r <= 0.01 * z_plane  # well in front: the projection is bounded
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = z * z - r * r
        ends = []
        for a in (x, y):
            root = r * np.sqrt(a * a + denom)
            ends.append(np.stack([(a * z - root) / denom, (a * z + root) / denom], 1) * z_plane)
    ends = [np.where(ahead[:, None], e, 0.0) for e in ends]
    rows_f, cols_f = grid.pixel_of(np.stack([ends[0].ravel(), ends[1].ravel()]))
    outer = blocks_around(grid, rows_f.reshape(m, 2), cols_f.reshape(m, 2))
    outer[~ahead] = full[~ahead]
    outer[z - r >= 0] = 0  # wholly behind the camera (``wholly_behind``)
    return outer


def camera_balls(grid: Grid, centre: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, ...]:
    """Balls in a perspective grid's camera space, its axes scaled to the frame: x, y, z
    of their centres and a radius r (m,) that holds them (the axes' least scale)."""
    unit_axes, scale = grid.unit_axes
    local = (np.asarray(centre).reshape(-1, 3) - grid.matrix[:3, 3]) @ unit_axes / scale
    x, y, z = local.T
    return x, y, z, np.asarray(radius, dtype=np.float64) / scale.min()


def wholly_behind(grid: Grid, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Whether balls lie wholly behind the camera's plane (m,): ``sphere_blocks`` gives
    them no pixel, though their rays' lines may pass within their radius behind them."""
    _, _, z, r = camera_balls(grid, centre, radius)
    return z - r >= 0


# Pairs block_pairs gives at a time: their arrays stay within ~100 MB.
PAIR_BATCH = 1 << 21


def block_pairs(blocks: np.ndarray, size: int = PAIR_BATCH) -> Iterator[tuple]:
    """The pixels of blocks (m, 4: rows [r0, r1), columns [c0, c1)) as (row, column,
    block) index arrays, by batches of whole blocks of about ``size`` pixels, each block's
    pixels row by row."""
    for p in frame_pairs(blocks, size):
        yield p.rows, p.cols, p.j


def frame_pairs(blocks: np.ndarray, size: int = PAIR_BATCH) -> Iterator[Pairs]:
    """``block_pairs`` as ``pixels.Pairs`` (``j`` the block), with each batch's blocks'
    columns and rows. Made from the rows' entries, each repeated along its block's
    width: a pixel's column is its place in its row, with no division."""
    blocks = np.asarray(blocks, dtype=np.int64).reshape(-1, 4)
    height = np.maximum(blocks[:, 1] - blocks[:, 0], 0)
    width = np.maximum(blocks[:, 3] - blocks[:, 2], 0)
    area = height * width
    height, width = np.where(area > 0, height, 0), np.where(area > 0, width, 0)
    ends = np.cumsum(area)
    lo = 0
    while lo < len(blocks):
        base = int(ends[lo - 1]) if lo else 0
        hi = max(int(np.searchsorted(ends, base + size, side="right")), lo + 1)
        span, w, h = np.arange(lo, hi), width[lo:hi], height[lo:hi]
        col_j, col_at = _entries(span, w)
        row_j, row_at = _entries(span, h)
        row_w = width[row_j]  # each row entry's pixels
        at_row = np.repeat(np.arange(len(row_j)), row_w)
        row_start = np.cumsum(row_w) - row_w  # of each row entry's first pair
        first_col = np.cumsum(w) - w  # each block's first column entry
        row_rows, j = blocks[row_j, 0] + row_at, row_j[at_row]
        p = np.arange(len(at_row))
        yield Pairs(
            row_rows[at_row],
            p + (blocks[row_j, 2] - row_start)[at_row],
            j,
            blocks[col_j, 2] + col_at,
            col_j,
            p + (first_col[row_j - lo] - row_start)[at_row],
            row_rows,
            row_j,
            at_row,
        )
        lo = hi


def _entries(span: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For blocks ``span`` of ``counts`` columns (or rows) each: each entry's block and
    its place in the block."""
    which = np.repeat(span, counts)
    return which, np.arange(len(which)) - np.repeat(np.cumsum(counts) - counts, counts)


def bounding_balls(shapes: list[Kind]) -> tuple[np.ndarray, np.ndarray]:
    """Every object's bounding sphere (``Kind.bounding_sphere``): centres (m, 3), radii
    (m,). Worked once a frame: the blocks and the batches both read them."""
    if not shapes:
        return np.zeros((0, 3)), np.zeros(0)
    balls = [s.bounding_sphere() for s in shapes]
    centres = np.array([c for c, _ in balls], dtype=np.float64)
    return centres, np.array([r for _, r in balls], dtype=np.float64)


def perspective_blocks(
    rays: Rays,
    shapes: list[Kind],
    inner_of: np.ndarray | None = None,
    balls: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The blocks (m, 4) of a perspective frame for every object at once: where its bounding
    sphere projects (the seed's test may pass there, ``sphere_blocks``), and within that
    where a box around it projects (a ray may hit it there), for the objects ``inner_of``
    (m,) bool names (all by default; the others' inner block is their outer one).
    ``balls``: ``bounding_balls(shapes)``, when the caller has them."""
    grid = rays.grid
    m = len(shapes)
    full = np.tile([0, grid.rows, 0, grid.cols], (m, 1))
    if grid.unit_axes is None or not m:  # a sheared camera: every pixel is tested
        return full, full.copy()
    centre, radius = balls if balls is not None else bounding_balls(shapes)
    outer = sphere_blocks(grid, centre, radius)
    inner = outer.copy()
    which = np.arange(m) if inner_of is None else np.flatnonzero(inner_of)
    if len(which):
        inner[which] = box_blocks(grid, [shapes[j] for j in which], outer[which])
    return outer, inner


def box_blocks(grid: Grid, shapes: list[Kind], outer: np.ndarray) -> np.ndarray:
    """Within the objects' ``outer`` blocks (``sphere_blocks``'), where the boxes around
    them project (a perspective grid with ``unit_axes``)."""
    unit_axes, scale = grid.unit_axes
    origin = grid.matrix[:3, 3]
    z_plane = grid.corners[0, 2]  # the frame plane, z < 0 in front of the camera
    m = len(shapes)
    corners = (np.array([s.corners() for s in shapes]) - origin) @ unit_axes / scale
    in_front = np.all(corners[..., 2] < 0.01 * z_plane, axis=1)
    depth = np.where(in_front[:, None], corners[..., 2], -1.0)
    xy = corners[..., :2] * (z_plane / depth)[..., None]
    rows_f, cols_f = grid.pixel_of(np.stack([xy[..., 0].ravel(), xy[..., 1].ravel()]))
    inner = blocks_around(grid, rows_f.reshape(m, 8), cols_f.reshape(m, 8))
    inner[~in_front] = outer[~in_front]
    inner[:, 0] = np.maximum(inner[:, 0], outer[:, 0])
    inner[:, 1] = np.minimum(inner[:, 1], outer[:, 1])
    inner[:, 2] = np.maximum(inner[:, 2], outer[:, 2])
    inner[:, 3] = np.minimum(inner[:, 3], outer[:, 3])
    inner[:, 1] = np.maximum(inner[:, 1], inner[:, 0])
    inner[:, 3] = np.maximum(inner[:, 3], inner[:, 2])
    return inner


def block(rays: Rays, shape: Kind, bounds: Bounds) -> tuple[int, int, int, int]:
    """The pixel block [r0, r1) x [c0, c1) of a camera grid that may reach ``shape``."""
    grid = rays.grid
    full = (0, grid.rows, 0, grid.cols)
    axes = grid.unit_axes
    if axes is None:  # a sheared camera: no shortcut, every pixel is tested
        return full
    _, scale = axes
    origin = grid.matrix[:3, 3]
    if grid.ortho:
        u, v, _ = rays.basis
        x0, x1, y0, y1 = rect(shape, u, v, bounds)
        # Camera-space x, y of the rectangle's sides (the camera plane is at z = 0).
        lx = (np.array([x0, x1]) - origin @ u) / scale[0]
        ly = (np.array([y0, y1]) - origin @ v) / scale[1]
        rows_f, cols_f = grid.pixel_of(np.stack([np.repeat(lx, 2), np.tile(ly, 2)]))
        return tuple(int(x) for x in blocks_around(grid, rows_f[None], cols_f[None])[0])
    return tuple(int(x) for x in perspective_blocks(rays, [shape])[0][0])


def block_pieces(rays: Rays, shape: Kind, bounds: Bounds) -> Iterator[np.ndarray]:
    """Ray indices of the pixels in the shape's block, a few rows (about CHUNK rays) at a time."""
    r0, r1, c0, c1 = block(rays, shape, bounds)
    if r1 <= r0 or c1 <= c0:
        return
    cols = np.arange(c0, c1)
    step = max(1, CHUNK // len(cols))
    for r in range(r0, r1, step):
        rows = np.arange(r, min(r + step, r1))
        yield (rows[:, None] * rays.grid.cols + cols[None, :]).ravel()
