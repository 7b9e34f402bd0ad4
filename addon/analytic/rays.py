"""Ray bundles: all rays at once, as float64 arrays.

Directions may have any non-zero finite length; they are normalised once here so
that every ray parameter ``t`` downstream is a distance in scene units. Storage is
component-major, (3, n), and a vector shared by every ray (the direction of
parallel rays, the origin of a pinhole camera) is stored once as (3, 1).

Parallel bundles (orthographic cameras, the seed's rays along +z) carry an
image-plane basis (u, v, w): w is the common direction and the bounding rectangles
of the seed live in the plane spanned by u and v. Camera bundles also carry their
``Grid``: how pixels map to rays, which the image-space fast path uses to find the
block of pixels an object can reach.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import workers
from .vec import unit_rows
from .workers import each, row_ranges

X, Y, Z = np.eye(3)
# Work on at most this many rays at a time: temporaries stay in the cache and in memory
# the allocator keeps, instead of fresh pages for every array (which cost 10x here).
CHUNK = 32768
RAYS_BAND = 1 << 17  # rays made at a time (threads gain on large operations only)


def chunks(n: int, size: int = CHUNK):
    """Slices covering range(n) in pieces of ``size``."""
    for start in range(0, n, size):
        yield slice(start, min(start + size, n))


def image_basis(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal (u, v) across the unit direction w; the world xy axes for w = +-z."""
    if w[0] == 0 and w[1] == 0:
        return X.copy(), Y.copy()
    # Project the world axis least aligned with w out of it (Gram-Schmidt).
    helper = Z if abs(w[2]) < 0.9 else X
    u = helper - (helper @ w) * w
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    return u, v


@dataclass(frozen=True)
class Grid:
    """A camera's pixel grid: pixel (row, col) of the frame is ray row * cols + col.

    ``corners`` are the camera-space frame (for a perspective camera, directions from
    its origin); ``matrix`` is the camera's 4x4 world matrix as Blender renders from it
    (its axes of unit length: a camera's object scale changes nothing in a render).

    Rays start on the near clip plane (``near`` along the view, camera space z = -near)
    and end on the far one (``far``): what lies outside the clip range is not seen. A
    render border makes the grid a window of the frame: ray 0 is frame pixel ``first``
    (row, column; row 0 at the top), and ``full`` the (rows, cols) of the whole strided
    frame the window sits in (None: the grid is the whole frame, or the render is
    cropped to the border).
    """

    rows: int
    cols: int
    stride: int
    width: int  # the frame's pixels (before the stride)
    height: int
    corners: np.ndarray  # (4, 3) camera-space frame: top-right, bottom-right, bottom-left, top-left
    matrix: np.ndarray  # (4, 4)
    ortho: bool
    near: float = 0.0
    far: float = np.inf
    first: tuple[int, int] = (0, 0)
    full: tuple[int, int] | None = None

    @cached_property
    def unit_axes(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The camera's world unit axes (columns) and their lengths, if it has no shear."""
        m3 = self.matrix[:3, :3]
        gram = m3.T @ m3
        scale = np.sqrt(np.diag(gram))
        if np.abs(gram - np.diag(np.diag(gram))).max() > 1e-6 * scale.max() ** 2:
            return None
        return m3 / scale, scale

    @cached_property
    def separable(self) -> bool:
        """Whether a pixel's frame x depends on its column only and y on its row only, on
        one frame plane, with unsheared camera axes: then the parts() of a perspective
        frame are orthogonal and |point|^2 is a column part plus a row part too."""
        tr, _, bl, tl = self.corners
        flat = tr[2] == tl[2] == bl[2]
        return bool(tr[1] == tl[1] and bl[0] == tl[0] and flat and self.unit_axes is not None)

    def fractions(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the pixel centres lie across the frame (0 left, 1 right) per column, and
        down it (0 top, 1 bottom) per row."""
        fx = (self.first[1] + np.arange(self.cols) * self.stride + 0.5) / self.width
        fy = (self.first[0] + np.arange(self.rows) * self.stride + 0.5) / self.height
        return fx, fy

    @property
    def depth(self) -> float:
        """-z of the perspective frame plane in camera space (L = M (x, y, -depth))."""
        return float(-self.corners[0, 2])

    @property
    def eye(self) -> np.ndarray:
        return self.matrix[:3, 3]

    def parts(self) -> tuple[np.ndarray, np.ndarray]:
        """World (3, cols) and (3, rows) parts of the frame points through the pixel centres:
        point(row, col) = cols[:, col] + rows[:, row].

        The frame is affine in the pixel indices, so a point is the sum of a column part
        and a row part: one addition per component and pixel, and the same bits for any
        block of pixels as for the whole frame. An orthographic frame is taken on the
        camera's near clip plane (z = -near), where its rays start; there both parts are
        rounded to one power-of-two grid, a half ulp of the largest coordinate, so that every sum is
        exact and kernels working on the parts see exactly the stored origins.
        """
        tr, _, bl, tl = self.corners
        fx, fy = self.fractions()
        across, down = (tr - tl)[:, None] * fx, (bl - tl)[:, None] * fy  # (3, cols), (3, rows)
        start = tl[:, None] + across
        if self.ortho:
            start[2], down[2] = -self.near, 0.0
        else:  # the top's y in the row part: on a separable frame the parts are orthogonal
            start[1] -= tl[1]
            down[1] += tl[1]
        m = self.matrix
        world_cols = np.stack(
            [
                m[i, 0] * start[0]
                + m[i, 1] * start[1]
                + m[i, 2] * start[2]
                + (m[i, 3] if self.ortho else 0.0)
                for i in range(3)
            ]
        )
        world_rows = np.stack(
            [m[i, 0] * down[0] + m[i, 1] * down[1] + m[i, 2] * down[2] for i in range(3)]
        )
        if self.ortho:
            top = np.abs(world_cols).max(initial=0.0) + np.abs(world_rows).max(initial=0.0)
            if top > 0:  # multiples of q below 2^53 q add exactly
                q = 2.0 ** (np.frexp(top)[1] - 52)
                world_cols, world_rows = np.round(world_cols / q) * q, np.round(world_rows / q) * q
        return world_cols, world_rows

    def pixel_of(self, local_xy: np.ndarray) -> np.ndarray:
        """Fractional (row, col) grid indices of camera-space frame-plane points (2, k)."""
        tr, _, bl, tl = self.corners
        fx = (local_xy[0] - tl[0]) / (tr[0] - tl[0])
        fy = (local_xy[1] - tl[1]) / (bl[1] - tl[1])
        rows = (fy * self.height - 0.5 - self.first[0]) / self.stride
        cols = (fx * self.width - 0.5 - self.first[1]) / self.stride
        return np.stack([rows, cols])


def _floats(a) -> np.ndarray:
    a = np.asarray(a)
    return a if a.dtype in (np.float64, np.float32) else a.astype(np.float64)


class Rays:
    """n rays: origins ``o`` and unit directions ``d``, each (3, n) or shared (3, 1).

    ``t_max`` (None: unbounded) is where each ray ends, (1,) shared or (n,): a camera
    ray ends on the far clip plane, and a hit at t >= t_max is no hit.
    """

    def __init__(self, o, d, given=None, basis=None, shape=None, stride=1, grid=None, t_max=None):
        self.o, self.d = _floats(o), _floats(d)  # float64, or float32 when asked for
        self.given_d = self.d if given is None else _floats(given)
        self.n = max(self.o.shape[1], self.d.shape[1], self.given_d.shape[1])
        self.basis = basis  # (u, v, w) if parallel: the image plane's axes, the direction
        self.shape = shape  # (rows, cols) when the rays form an image grid
        self.stride = stride  # grid rays: every stride-th pixel of the frame
        self.grid = grid
        self.t_max = None if t_max is None else np.asarray(t_max, dtype=np.float64).reshape(-1)

    def t_max_at(self, idx) -> np.ndarray | float:
        """Where the rays ``idx`` end (inf: unbounded)."""
        if self.t_max is None:
            return np.inf
        return self.t_max[0] if len(self.t_max) == 1 else self.t_max[idx]

    def clip(self, idx, t: np.ndarray) -> np.ndarray:
        """``t`` of the rays ``idx`` with hits at or beyond their end made misses (inf)."""
        if self.t_max is None:
            return t
        return np.where(t < self.t_max_at(idx), t, np.inf)

    @property
    def eye(self) -> np.ndarray | None:
        """The point every ray leaves from or points away from (a perspective camera's
        position, a shared origin), or None."""
        if self.grid is not None and not self.grid.ortho:
            return self.grid.eye
        return self.o[:, 0] if self.o.shape[1] == 1 else None

    def __len__(self) -> int:
        return self.n

    @property
    def parallel(self) -> bool:
        return self.basis is not None

    @property
    def origins(self) -> np.ndarray:
        """(n, 3), a read-only view when all rays share one origin."""
        return np.broadcast_to(self.o.T, (self.n, 3))

    @property
    def directions(self) -> np.ndarray:
        return np.broadcast_to(self.d.T, (self.n, 3))

    @property
    def given(self) -> np.ndarray:
        """Directions as the caller gave them, (n, 3)."""
        return np.broadcast_to(self.given_d.T, (self.n, 3))

    def o_at(self, idx: np.ndarray) -> np.ndarray:
        return self.o if self.o.shape[1] == 1 else self.o[:, idx]

    def d_at(self, idx: np.ndarray) -> np.ndarray:
        return self.d if self.d.shape[1] == 1 else self.d[:, idx]

    def astype(self, dtype) -> Rays:
        """The same rays in another floating-point type (single precision, on request)."""
        return Rays(
            self.o.astype(dtype),
            self.d.astype(dtype),
            self.given_d,
            self.basis,
            self.shape,
            self.stride,
            self.grid,
            self.t_max,
        )

    def subset(self, idx: np.ndarray) -> Rays:
        """The rays ``idx`` as a bundle of their own (no grid)."""
        idx = np.asarray(idx)
        g = self.given_d if self.given_d.shape[1] == 1 else self.given_d[:, idx]
        t_max = self.t_max
        if t_max is not None and len(t_max) > 1:
            t_max = t_max[idx]
        return Rays(self.o_at(idx), self.d_at(idx), g, self.basis, None, self.stride, None, t_max)

    def grid_pixel(self, index: np.ndarray) -> np.ndarray:
        """(k, 2) frame pixel (row, column) of grid rays, row 0 at the top."""
        rows, cols = np.divmod(np.asarray(index), self.shape[1])
        first = self.grid.first if self.grid is not None else (0, 0)
        return np.stack([rows, cols], axis=-1) * self.stride + np.array(first)

    def pixels(self, idx: np.ndarray | None = None) -> np.ndarray:
        """(2, k) image-plane coordinates (x_pix, y_pix) of the origins; parallel rays only."""
        return self.image_xy(self.o if idx is None else self.o_at(idx))

    def image_xy(self, o: np.ndarray) -> np.ndarray:
        """(2, ...) image-plane coordinates of component-major points (3, ...)."""
        u, v, _ = self.basis
        return np.stack(
            [o[0] * u[0] + o[1] * u[1] + o[2] * u[2], o[0] * v[0] + o[1] * v[1] + o[2] * v[2]]
        )


def check_rays(origins: np.ndarray, directions: np.ndarray) -> str | None:
    """Why these (n, 3) arrays are not a valid bundle, or None."""
    if origins.ndim != 2 or origins.shape[1:] != (3,) or directions.shape != origins.shape:
        return "origins and directions must both be (n, 3) arrays"
    bad = ~np.all(np.isfinite(origins), axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: origin is not finite"
    bad = ~np.all(np.isfinite(directions), axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: direction is not finite"
    bad = np.all(directions == 0, axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: direction is zero"
    return None


def make_rays(
    origins,
    directions,
    basis: tuple[np.ndarray, np.ndarray] | None = None,
    shape: tuple[int, int] | None = None,
    stride: int = 1,
    grid: Grid | None = None,
) -> Rays:
    """A bundle from explicit rays, (n, 3) or one (3,) shared by all; detects a common
    direction and gives it an image-plane basis (``basis`` = (u, v) overrides its axes)."""
    o = np.asarray(origins, dtype=np.float64)
    g = np.asarray(directions, dtype=np.float64)
    n = max(len(o) if o.ndim == 2 else 1, len(g) if g.ndim == 2 else 1)
    problem = check_rays(np.broadcast_to(o, (n, 3)), np.broadcast_to(g, (n, 3)))
    if problem:
        raise ValueError(problem)
    o_cm = o.reshape(3, 1) if o.ndim == 1 else np.ascontiguousarray(o.T)
    g_cm = g.reshape(3, 1) if g.ndim == 1 else np.ascontiguousarray(g.T)
    d_cm = np.empty_like(g_cm)
    for part in chunks(g_cm.shape[1]):  # a chunk at a time: no temporaries of every ray
        d_cm[:, part] = unit_rows(g_cm[:, part].T).T
    full = None
    if d_cm.shape[1] == 1 or np.all(d_cm == d_cm[:, :1]):  # exactly parallel: exact tests
        w = d_cm[:, 0].copy()
        u, v = basis if basis is not None else image_basis(w)
        full = (np.asarray(u, float), np.asarray(v, float), w)
        d_cm = d_cm[:, :1]  # the shared direction, stored once
        if g_cm.shape[1] > 1 and np.all(g_cm == g_cm[:, :1]):
            g_cm = g_cm[:, :1]
    return Rays(o_cm, d_cm, g_cm, full, shape, stride, grid)


def window_pixels(start: int, stop: int, stride: int) -> range:
    """The pixels of [start, stop) a frame casts at ``stride``: the multiples of it (so that
    a render border keeps the whole frame's grid)."""
    return range(-(-start // stride) * stride, stop, stride)


def stride_that_fits(
    rows: tuple[int, int], cols: tuple[int, int], stride: int, bytes_per_ray: float, budget: float
) -> int | None:
    """The smallest stride, from ``stride`` on, at which the rays of the window rows x cols
    surely fit in ``budget`` bytes at ``bytes_per_ray``; None if not even one ray does.

    A side of n pixels casts at most ceil(n / k) at stride k (exactly that from a window
    at 0), a count that never grows with k, so a bisection finds it, thin frames too."""

    def fits(k: int) -> bool:
        most = -(-(rows[1] - rows[0]) // k) * -(-(cols[1] - cols[0]) // k)
        return most * bytes_per_ray <= budget

    top = max(rows[1], cols[1], stride)  # one ray a side at most
    if not fits(top):
        return None
    low, high = stride, top
    while low < high:
        mid = (low + high) // 2
        if fits(mid):
            high = mid
        else:
            low = mid + 1
    return low


def grid_rays(grid: Grid) -> Rays:
    """Every ray of a camera grid, row 0 at the top, through the pixel centres, from the
    near clip plane to the far one.

    Orthographic: parallel rays along the camera's -Z from its near plane, with its X and
    Y as the image-plane axes (the seed's case). Perspective: along the lines from the
    camera's origin, each starting where its line crosses the near plane (from the origin
    itself when ``near`` is 0). Origins (or directions) are stored as (3, rows * cols) and
    built a few rows at a time.
    """
    m3 = grid.matrix[:3, :3]
    n = grid.rows * grid.cols
    world = np.empty((3, grid.rows, grid.cols))
    cols, rows = grid.parts()
    if not grid.ortho:  # a power of two scales directions exactly: no under/overflow
        scale = 2.0 ** -np.frexp(max(np.abs(cols).max(), np.abs(rows).max()))[1]
        cols, rows = cols * scale, rows * scale
    step = max(1, RAYS_BAND // max(grid.cols, 1))
    starts = range(0, grid.rows, step)
    if grid.separable:  # |L|^2 of the parts' sum L, per column and per row
        length2 = ((cols * cols).sum(axis=0), (rows * rows).sum(axis=0))
    clipped = not grid.ortho and grid.near > 0
    bounded = np.isfinite(grid.far)
    if clipped:  # the near plane is where L reaches camera z = -near: at near / depth L
        origins = np.empty((3, grid.rows, grid.cols))
        to_near = grid.near / grid.depth / scale
    if bounded and not grid.ortho:  # and the far plane at far / depth L
        t_max = np.empty((grid.rows, grid.cols))
        to_far = (grid.far - grid.near) / grid.depth / scale

    def fill(span: tuple[int, int]) -> None:  # a run of bands, in one thread
        for r0 in starts[span[0] : span[1]]:
            band = world[:, r0 : r0 + step]
            np.add(cols[:, None, :], rows[:, r0 : r0 + step, None], out=band)
            if grid.ortho:
                continue
            if clipped:
                o = origins[:, r0 : r0 + step]
                np.multiply(band, to_near, out=o)
                o += grid.eye[:, None, None]
            if grid.separable:
                n = np.add(length2[0][None, :], length2[1][r0 : r0 + step, None])
            else:
                n = band[0] * band[0] + band[1] * band[1] + band[2] * band[2]
            np.sqrt(n, out=n)
            if bounded:
                np.multiply(n, to_far, out=t_max[r0 : r0 + step])
            band *= np.divide(1.0, n, out=n)

    each(fill, row_ranges(len(starts), workers.THREADS))
    world = world.reshape(3, n)
    shape = (grid.rows, grid.cols)
    if grid.ortho:
        given = m3 @ [0.0, 0.0, -1.0]
        w = unit_rows(given)
        u, v = unit_rows(m3[:, 0]), unit_rows(m3[:, 1])
        if grid.unit_axes is None:  # a sheared camera: the image plane is across the rays
            u = unit_rows(u - (u @ w) * w)
            v = np.cross(w, u)
        limit = [grid.far - grid.near] if bounded else None
        return Rays(world, w[:, None], given[:, None], (u, v, w), shape, grid.stride, grid, limit)
    origin = origins.reshape(3, n) if clipped else grid.eye.reshape(3, 1).copy()
    limit = t_max.reshape(n) if bounded else None
    return Rays(origin, world, None, None, shape, grid.stride, grid, limit)
