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

from . import affine, cull
from .blocks import block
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


def shared(a: np.ndarray) -> bool:
    """Whether a frame image from images() is one vector shared by every pixel."""
    return a.shape[1:] == (1, 1)


def at(a: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
    """A block of a (3, rows, cols) frame image, or the shared (3, 1, 1) vector itself."""
    return a if shared(a) else a[:, rs, cs]


def take(a: np.ndarray, mask: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The (3, k) vectors of a (3, h, w) block where ``mask`` (h, w) is set. Component
    by component: a 2-D mask on a 2-D array is numpy's fast boolean path, a
    (3, h, w)[:, mask] is not."""
    if out is None:
        out = np.empty((3, int(np.count_nonzero(mask))), a.dtype)
    for i in range(3):
        out[i] = a[i][mask]
    return out


def pick(a: np.ndarray, rs: slice, cs: slice, mask: np.ndarray) -> np.ndarray:
    """take() from a frame image's block, or the shared vector as (3, 1)."""
    return a.reshape(3, 1) if shared(a) else take(a[:, rs, cs], mask)


def span(inside: np.ndarray) -> tuple[int, int]:
    """[first, last + 1) of the set entries of a monotone mask (an interval)."""
    idx = np.flatnonzero(inside)
    return (int(idx[0]), int(idx[-1]) + 1) if len(idx) else (0, 0)


def plan(rays: Rays, shape: Shape, bounds: Bounds, image: affine.Axes | None):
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
    image = affine.axes_of(rays)
    plans = [plan(rays, s, bounds, image) for s in shapes]
    exact = cast.o.dtype == np.float64  # the specialised kernels work in double
    kernels = [affine.choose(rays, s, bounds, image, how) if exact else None
               for s, (_, how) in zip(shapes, plans, strict=True)]  # fmt: skip

    def work(item):
        j, rs, cs = item
        how = plans[j][1]
        kernel = kernels[j]
        if kernel is not None and kernel[1]:  # culls its own pixels
            return (item, *kernel[0](rs, cs))
        if how == "codes":
            size = (rs.stop - rs.start, cs.stop - cs.start)
            codes = cull.codes_at(rays, shapes[j], bounds, at(o, rs, cs), at(d, rs, cs), size)
            ok = codes == cull.CANDIDATE
        elif how is not None:
            _, dx, dy, radius = how
            ok = ~cull.outside_disc(dx[None, cs], dy[rs, None], radius)
        else:
            ok = None
        if kernel is not None:
            t, pt = kernel[0](rs, cs)
        else:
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


@dataclass
class Hits:
    """The winning pixels, grouped by object (row by row within it): what a nearest-only
    Trace of a frame holds; ``nearest`` finds a pixel's hit."""

    ray: np.ndarray  # flat pixel index
    obj: np.ndarray
    t: np.ndarray
    point: np.ndarray  # (3, k)
    normal: np.ndarray  # (3, k)
    nearest: np.ndarray  # per pixel: index into the hits, -1 for none


def hits(rays: Rays, packed: Packed, frame: Frame) -> Hits:
    """The winning pixels with their points and normals, object by object over its block
    (its parameters broadcast, no gathers), each written to one stretch of the output."""
    o, d = images(rays, rays.o), images(rays, rays.d)
    rows, cols = frame.depth.shape
    count = int(np.count_nonzero(frame.winner >= 0))
    out = Hits(np.empty(count, np.int64), np.empty(count, np.int64), np.empty(count),
               np.empty((3, count)), np.empty((3, count)), np.full(rows * cols, -1))  # fmt: skip
    nearest = out.nearest.reshape(rows, cols)
    done = 0
    for j in np.flatnonzero(frame.candidate_objects):
        for rs, cs in bands(frame.blocks[j], 2 * CHUNK):
            mine = frame.winner[rs, cs] == j
            k = int(np.count_nonzero(mine))
            if not k:
                continue
            here = slice(done, done + k)
            done += k
            r, c = np.nonzero(mine)
            out.ray[here] = (r + rs.start) * cols + (c + cs.start)
            out.obj[here] = j
            out.t[here] = frame.depth[rs, cs][mine]
            nearest[rs, cs][mine] = np.arange(here.start, here.stop)
            out.point[:, here], out.normal[:, here] = surface_one(
                packed, j, pick(o, rs, cs, mine), pick(d, rs, cs, mine), out.t[here],
                frame.part[rs, cs][mine],
            )  # fmt: skip
    return out
