"""The fast path over a camera frame: each object on the block of pixels it can reach.

The frame's rays are viewed as (3, rows, cols) images (or one shared origin or
direction), so an object's block is a slice of them: no ray is gathered, and the depth
buffer, the winning object and the hit part are (rows, cols) images updated through
the same slices. The seed's culling tests and the intersection run on the block's
pixels with the object's parameters broadcast, with the formulas of the simple path,
hence the same bits. Normals are computed at the end for the winning pixels only,
object by object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import cull
from .blocks import block, camera_axes
from .intersect import Packed, intersect_one, surface_one
from .rays import CHUNK, Rays
from .shapes import Bounds, Shape, rect


@dataclass
class Frame:
    """Per pixel: nearest distance (inf = none), winning object (-1), its part, candidates."""

    depth: np.ndarray
    winner: np.ndarray
    part: np.ndarray
    candidates: np.ndarray
    candidate_objects: np.ndarray  # (m,) bool: some pixel survived culling for the object
    blocks: list  # (r0, r1, c0, c1) per object


def images(rays: Rays, a: np.ndarray) -> np.ndarray:
    """A (3, n) ray array of the frame as (3, rows, cols), a shared (3, 1) one as (3, 1, 1)."""
    return a.reshape(3, *rays.shape) if a.shape[1] > 1 else a.reshape(3, 1, 1)


def bands(b: tuple[int, int, int, int], size: int = 16000):
    """A block's pixels as row bands of about ``size`` pixels: (rows, cols) slices."""
    r0, r1, c0, c1 = b
    step = max(1, size // max(c1 - c0, 1))
    for r in range(r0, r1, step):
        yield slice(r, min(r + step, r1)), slice(c0, c1)


def at(a: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
    """A block of a (3, rows, cols) image, or the shared (3, 1, 1) vector itself."""
    return a if a.shape[1] == 1 else a[:, rs, cs]


def take(a: np.ndarray, mask: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The (3, k) vectors of a (3, h, w) image where ``mask`` (h, w) is set, a shared
    (3, 1, 1) vector as (3, 1). Component by component: a 2-D mask on a 2-D array is
    numpy's fast boolean path, a (3, h, w)[:, mask] is not."""
    if a.shape[1] == 1:
        return a.reshape(3, 1)
    if out is None:
        out = np.empty((3, int(np.count_nonzero(mask))), a.dtype)
    for i in range(3):
        out[i] = a[i][mask]
    return out


def put(a: np.ndarray, mask: np.ndarray, values: np.ndarray) -> None:
    """The inverse of take(): write (3, k) ``values`` where ``mask`` is set."""
    for i in range(3):
        a[i][mask] = values[i]


@dataclass
class Image:
    """Image-plane coordinates of an orthographic frame, one per column and one per row.

    For an unsheared camera with an axis-aligned frame, a pixel's x_pix depends on its
    column only and y_pix on its row only (the frame's rows run along the camera's X):
    the seed's rectangle test becomes an interval of columns and one of rows, and the
    disc test one addition per pixel. The values are those of the pixel centres to the
    last bits of the camera's rounding.
    """

    x: np.ndarray  # (cols,)
    y: np.ndarray  # (rows,)
    plane: float  # the largest o.w of the frame's origins (all on the camera's plane)


def image_axes(rays: Rays) -> Image | None:
    """The frame's separable image coordinates, or None when they are not separable."""
    grid = rays.grid
    tr, _, bl, tl = grid.corners
    if not (tr[1] == tl[1] and bl[0] == tl[0]) or camera_axes(grid) is None:
        return None
    cols, rows = grid.axes()
    x = rays.image_xy(cols + rows[:, :1])[0]
    y = rays.image_xy(cols[:, :1] + rows)[1]
    w = rays.frame[2]
    corners = cols[:, [0, -1, 0, -1]] + rows[:, [0, 0, -1, -1]]
    plane = float((w @ corners).max())
    return Image(x, y, plane + 1e-12 * (1.0 + float(np.abs(corners).max())))


def span(inside: np.ndarray) -> tuple[int, int]:
    """[first, last + 1) of the set entries of a monotone mask (an interval)."""
    idx = np.flatnonzero(inside)
    return (int(idx[0]), int(idx[-1]) + 1) if len(idx) else (0, 0)


def plan(rays: Rays, shape: Shape, bounds: Bounds, image: Image | None):
    """The object's block and how its pixels are culled there: None (every pixel of the
    block is a candidate), ("disc", dx, dy, r) for the seed's disc test, or "codes" for
    the per-pixel tests."""
    if image is None:
        return block(rays, shape, bounds), "codes"
    u, v, w = rays.frame
    x0, x1, y0, y1 = rect(shape, u, v, bounds)
    c0, c1 = span(~cull.outside(image.x, x0, x1))
    r0, r1 = span(~cull.outside(image.y, y0, y1))
    if shape.extent(w, bounds)[1] <= image.plane:  # some origin may be in front of it
        return (r0, r1, c0, c1), "codes"
    disc = cull.image_disc(shape, rays, bounds)
    if disc is None:
        return (r0, r1, c0, c1), None
    (cx, cy), radius = disc
    return (r0, r1, c0, c1), ("disc", image.x - cx, image.y - cy, radius)


def nearest(rays: Rays, shapes: list[Shape], bounds: Bounds, packed: Packed, cast: Rays,
            run=map) -> Frame:  # fmt: skip
    """The depth pass: every object on its block, in object order (a tie keeps the earlier
    object). ``cast`` holds the rays in the working precision; ``run`` maps the work over
    the bands (a thread pool keeping their order)."""
    rows, cols = rays.shape
    o, d = images(rays, rays.o), images(rays, rays.d)
    co, cd = images(cast, cast.o), images(cast, cast.d)
    depth = np.full((rows, cols), np.inf)
    winner = np.full((rows, cols), -1, np.int32)
    part = np.zeros((rows, cols), np.int8)
    candidates = np.zeros((rows, cols), np.int32)
    candidate_objects = np.zeros(len(shapes), bool)
    image = image_axes(rays) if rays.parallel else None
    plans = [plan(rays, s, bounds, image) for s in shapes]

    def work(item):
        j, rs, cs = item
        how = plans[j][1]
        if how == "codes":
            size = (rs.stop - rs.start, cs.stop - cs.start)
            codes = cull.codes_at(rays, shapes[j], bounds, at(o, rs, cs), at(d, rs, cs), size)
            ok = codes == cull.CANDIDATE
        elif how is not None:
            _, dx, dy, radius = how
            ok = ~cull.outside_disc(dx[None, cs], dy[rs, None], radius)
        else:
            ok = None
        t, pt = intersect_one(packed, j, at(co, rs, cs), at(cd, rs, cs))
        if ok is not None:
            t[~ok] = np.inf
        return item, t, pt, ok

    items = ((j, rs, cs) for j, (b, _) in enumerate(plans) for rs, cs in bands(b))
    for (j, rs, cs), t, pt, ok in run(work, items):
        view = depth[rs, cs]
        closer = t < view  # strict: on a tie the earlier object keeps the pixel
        np.copyto(view, t, where=closer)
        np.copyto(winner[rs, cs], j, where=closer)
        np.copyto(part[rs, cs], pt, where=closer)
        if ok is None:
            candidates[rs, cs] += 1
            candidate_objects[j] = True
        else:
            candidates[rs, cs] += ok
            candidate_objects[j] |= ok.any()
    return Frame(depth, winner, part, candidates, candidate_objects, [b for b, _ in plans])


def normals(rays: Rays, packed: Packed, frame: Frame, size: int = 4 * CHUNK):
    """(3, k) points and normals of the winning pixels, in pixel order.

    A band of frame rows at a time: each object whose block meets the band fills its
    winning pixels of a band-sized buffer (its parameters broadcast, no gathers), and the
    band's hits are then packed into the output in pixel order.
    """
    o, d = images(rays, rays.o), images(rays, rays.d)
    rows, cols = frame.depth.shape
    hit = frame.winner >= 0
    count = int(np.count_nonzero(hit))
    point, normal = np.empty((3, count)), np.empty((3, count))
    r0s, r1s = (np.array([b[i] for b in frame.blocks], int).reshape(-1) for i in (0, 1))
    step = max(1, size // max(cols, 1))
    buf_p, buf_n = np.empty((3, step, cols)), np.empty((3, step, cols))
    done = 0
    for b0 in range(0, rows, step):
        b1 = min(b0 + step, rows)
        for j in np.flatnonzero((r0s < b1) & (r1s > b0) & frame.candidate_objects):
            _, _, c0, c1 = frame.blocks[j]
            rs, cs = slice(max(r0s[j], b0), min(r1s[j], b1)), slice(c0, c1)
            mine = frame.winner[rs, cs] == j
            if not mine.any():
                continue
            p, n = surface_one(packed, j, take(at(o, rs, cs), mine), take(at(d, rs, cs), mine),
                               frame.depth[rs, cs][mine], frame.part[rs, cs][mine])  # fmt: skip
            local = slice(rs.start - b0, rs.stop - b0)
            put(buf_p[:, local, cs], mine, p)
            put(buf_n[:, local, cs], mine, n)
        band = hit[b0:b1]
        k = int(np.count_nonzero(band))
        take(buf_p[:, : b1 - b0], band, point[:, done : done + k])
        take(buf_n[:, : b1 - b0], band, normal[:, done : done + k])
        done += k
    return point, normal
