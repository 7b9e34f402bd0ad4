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

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import affine, cull
from .blocks import block
from .intersect import Packed, intersect_one, surface_one
from .rays import CHUNK, Rays
from .shapes import Bounds, Shape, Sphere, rect


@dataclass
class Frame:
    """Per pixel: nearest distance (inf = none), winning object (-1), its part, candidates."""

    depth: np.ndarray
    winner: np.ndarray
    part: np.ndarray
    candidates: np.ndarray
    candidate_objects: np.ndarray  # (m,) bool: some pixel survived culling for the object
    blocks: list  # (r0, r1, c0, c1) per object: where its hits may be
    tiles: list  # the bands of rows the work was shared in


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


@dataclass
class Plan:
    """How one object is traced on the frame."""

    block: tuple  # (r0, r1, c0, c1): the pixels the seed's tests may pass (candidates)
    inner: tuple  # the pixels of ``block`` whose rays may hit it: the kernel runs there
    cull: object  # f(rs, cs) -> survivors of a block's band, or None: all survive
    kernel: object  # f(rs, cs) -> (t, part), or (t, part, survivors) if ``culls``
    culls: bool = False


def plan(rays: Rays, shapes: list[Shape], j: int, bounds: Bounds, packed: Packed, views,
         axes, pin) -> Plan:  # fmt: skip
    """Blocks, culling and kernel of object ``j``: the frame's structure where it helps,
    the seed's per-pixel tests and the generic kernel elsewhere."""
    shape = shapes[j]
    o, d, co, cd = views

    def codes(rs, cs):
        size = (rs.stop - rs.start, cs.stop - cs.start)
        return cull.codes_at(rays, shape, bounds, at(o, rs, cs), at(d, rs, cs), size) == 0

    def generic(rs, cs):
        return intersect_one(packed, j, at(co, rs, cs), at(cd, rs, cs))

    how, survivors = "codes", codes
    if axes is not None:
        u, v, w = rays.frame
        x0, x1, y0, y1 = rect(shape, u, v, bounds)
        c0, c1 = span(~cull.outside(axes.x, x0, x1))
        r0, r1 = span(~cull.outside(axes.y, y0, y1))
        b = (r0, r1, c0, c1)
        if shape.extent(w, bounds)[1] > axes.plane:  # no origin in front of it: no BEHIND
            how, survivors = None, None
            disc = cull.image_disc(shape, rays, bounds)
            if disc is not None:
                (cx, cy), radius = disc
                dx, dy = axes.x[c0:c1] - cx, axes.y[r0:r1] - cy
                how = "disc"

                def survivors(rs, cs):
                    return ~cull.outside_disc(dx[None, cs], dy[rs, None], radius)

                survivors = affine.shifted(survivors, b)
    else:
        b = block(rays, shape, bounds)
        if pin is not None and (test := affine.conic(pin, shape, b)) is not None:
            how, survivors = "conic", test
    chosen = affine.choose(rays, shape, bounds, axes, pin, how, b) if packed.exact else None
    kernel, culls = chosen if chosen is not None else (generic, False)
    inner = b
    if pin is not None and not isinstance(shape, Sphere):
        inner = affine.inner_block(rays, pin, shape, b)
    return Plan(b, inner, None if culls else survivors, kernel, culls)


def overlap(rs: slice, cs: slice, b: tuple) -> tuple[slice, slice] | None:
    """The part of a band inside block ``b``, as slices, or None."""
    r0, r1 = max(rs.start, b[0]), min(rs.stop, b[1])
    c0, c1 = max(cs.start, b[2]), min(cs.stop, b[3])
    return (slice(r0, r1), slice(c0, c1)) if r0 < r1 and c0 < c1 else None


def clip(b: tuple, lo: int, hi: int) -> tuple:
    """Block ``b`` within rows [lo, hi)."""
    r0, r1 = max(b[0], lo), min(b[1], hi)
    return r0, max(r1, r0), b[2], b[3]


def tiles(blocks: list, rows: int, count: int) -> list[tuple[int, int]]:
    """Row ranges of about the same work (pixels of blocks), one per thread."""
    change = np.zeros(rows + 1)
    for r0, r1, c0, c1 in blocks:
        if r1 > r0 and c1 > c0:
            change[r0] += c1 - c0
            change[r1] -= c1 - c0
    work = np.cumsum(np.cumsum(change[:-1]))
    if count <= 1 or not len(work) or work[-1] <= 0:
        return [(0, rows)]
    cuts = [0, *(int(np.searchsorted(work, work[-1] * i / count)) for i in range(1, count)), rows]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]


def each(work, items, threads: int):
    """work(item) for every item, on up to ``threads`` threads; the results in order."""
    items = list(items)
    if threads <= 1 or len(items) <= 1:
        return [work(i) for i in items]
    with ThreadPoolExecutor(min(threads, len(items))) as pool:
        return list(pool.map(work, items))


class DepthPass:
    """The depth buffer of a frame and the objects' plans; bands of blocks enter it."""

    def __init__(self, rays: Rays, shapes: list[Shape], bounds: Bounds, packed: Packed,
                 cast: Rays):  # fmt: skip
        rows, cols = rays.shape
        views = (images(rays, rays.o), images(rays, rays.d),
                 images(cast, cast.o), images(cast, cast.d))  # fmt: skip
        self.depth = np.full((rows, cols), np.inf)
        self.winner = np.full((rows, cols), -1, np.int32)
        self.part = np.zeros((rows, cols), np.int8)
        self.candidates = np.zeros((rows, cols), np.int32)
        axes, pin = affine.axes_of(rays), affine.pinhole_of(rays)
        self.plans = [plan(rays, shapes, j, bounds, packed, views, axes, pin)
                      for j in range(len(shapes))]  # fmt: skip

    def band(self, j: int, rs: slice, cs: slice) -> bool:
        """Cull, intersect and enter one band of a block; whether some pixel survived."""
        p = self.plans[j]
        if p.culls:
            t, pt, ok = p.kernel(rs, cs)
            sub = (rs, cs)
        else:
            ok = p.cull(rs, cs) if p.cull is not None else None
            sub = overlap(rs, cs, p.inner)
            if sub is not None:
                t, pt = p.kernel(*sub)
                if ok is not None:
                    t[~ok[sub[0].start - rs.start : sub[0].stop - rs.start,
                          sub[1].start - cs.start : sub[1].stop - cs.start]] = np.inf  # fmt: skip
        if sub is not None:
            view = self.depth[sub]
            closer = t < view  # strict: on a tie the earlier object keeps the pixel
            np.copyto(view, t, where=closer)
            np.copyto(self.winner[sub], j, where=closer)
            np.copyto(self.part[sub], pt, where=closer)
        if ok is None:
            self.candidates[rs, cs] += 1
            return True
        self.candidates[rs, cs] += ok
        return bool(ok.any())

    def tile(self, rows: tuple[int, int]) -> np.ndarray:
        """Every object over rows [lo, hi) of the frame; which had candidates there."""
        seen = np.zeros(len(self.plans), bool)
        for j, p in enumerate(self.plans):
            for rs, cs in bands(clip(p.block, *rows)):
                seen[j] |= self.band(j, rs, cs)
        return seen


def nearest(rays: Rays, shapes: list[Shape], bounds: Bounds, packed: Packed, cast: Rays,
            threads: int = 1) -> Frame:  # fmt: skip
    """The depth pass: every object on its block, in object order (a tie keeps the earlier
    object). ``cast`` holds the rays in the working precision. With threads the frame is
    cut into bands of rows of about equal work, one per thread: each owns its pixels."""
    run = DepthPass(rays, shapes, bounds, packed, cast)
    parts = tiles([p.block for p in run.plans], rays.shape[0], threads)
    seen = each(run.tile, parts, threads)
    return Frame(run.depth, run.winner, run.part, run.candidates, np.logical_or.reduce(seen),
                 [p.inner for p in run.plans], parts)  # fmt: skip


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


def hits(rays: Rays, packed: Packed, frame: Frame, threads: int = 1) -> Hits:
    """The winning pixels with their points and normals, object by object over its block
    (its parameters broadcast, no gathers), each written to one stretch of the output;
    the frame's bands of rows of the depth pass in turn, one per thread."""
    o, d = images(rays, rays.o), images(rays, rays.d)
    rows, cols = frame.depth.shape
    counts = [int(np.count_nonzero(frame.winner[a:b] >= 0)) for a, b in frame.tiles]
    count = sum(counts)
    out = Hits(np.empty(count, np.int64), np.empty(count, np.int64), np.empty(count),
               np.empty((3, count)), np.empty((3, count)), np.full(rows * cols, -1))  # fmt: skip
    nearest = out.nearest.reshape(rows, cols)
    index = np.arange(rows * cols).reshape(rows, cols)  # flat pixel index

    def tile(item) -> None:
        (lo, hi), done = item
        for j in np.flatnonzero(frame.candidate_objects):
            for rs, cs in bands(clip(frame.blocks[j], lo, hi), 2 * CHUNK):
                mine = frame.winner[rs, cs] == j
                k = int(np.count_nonzero(mine))
                if not k:
                    continue
                here = slice(done, done + k)
                done += k
                out.ray[here] = index[rs, cs][mine]
                out.obj[here] = j
                out.t[here] = frame.depth[rs, cs][mine]
                nearest[rs, cs][mine] = np.arange(here.start, here.stop)
                surface_one(packed, j, pick(o, rs, cs, mine), pick(d, rs, cs, mine),
                            out.t[here], frame.part[rs, cs][mine],
                            out.point[:, here], out.normal[:, here])  # fmt: skip

    starts = np.cumsum([0, *counts[:-1]]).tolist()
    each(tile, zip(frame.tiles, starts, strict=True), threads)
    return out
