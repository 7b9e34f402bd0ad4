"""The fast path over a camera frame: each object on the block of pixels it can reach.

The frame's rays are viewed as (3, rows, cols) images (or one shared origin or
direction), so an object's block is a slice of them: no ray is gathered, and the depth
buffer, the winning object and the hit part are (rows, cols) images updated through
the same slices. Per object a Plan says which block the seed's tests may pass (its
candidates), where inside it a ray may hit, how the block is culled (the seed's tests,
in the separable forms of ``pixels`` where the frame allows) and which kernel intersects
it (its kind's frame kernel, or the kind's generic one). The depth pass takes the objects
in order, each over its whole block; the points and normals of the winning pixels are
then collected object by object, with each object's own parameters (``Collector``).
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import cull, pixels, workers
from .blocks import block, box_blocks, frame_pairs, perspective_blocks
from .kinds import Bounds, ImageDisc, ImageEllipse, Kind, by_class, rect
from .packed import Packed, intersect_one
from .rays import Rays
from .workers import each

# Pixels per band of an object's block in the depth pass. The depth pass runs on one
# thread: numpy holds the GIL between calls, and an object's block is mostly too small for
# two threads to gain; collecting the hits shares the work from TWO_THREADS pixels on
# (docs/BENCHMARKS.md has the measurements behind both).
BAND = 1 << 16
TWO_THREADS = 1 << 18
# Pairs a batch makes and works at a time: two such sets are alive at once (one entering,
# the next being made), each about 100 bytes a pair.
AHEAD_PAIRS = 1 << 20


@dataclass
class DepthImage:
    """Per pixel: nearest distance (inf = none), winning object (-1), its part, candidates."""

    depth: np.ndarray
    winner: np.ndarray
    part: np.ndarray
    candidates: np.ndarray
    candidate_objects: np.ndarray  # (m,) bool: some pixel survived culling for the object
    object_hits: np.ndarray  # (m,) how many rays hit each object, nearest or not


def images(rays: Rays, a: np.ndarray) -> np.ndarray:
    """A ray array ``a`` (3, n) of the frame as (3, rows, cols), a shared one (3, 1) as
    (3, 1, 1)."""
    return a.reshape(3, *rays.shape) if a.shape[1] > 1 else a.reshape(3, 1, 1)


def bands(b: tuple[int, int, int, int], size: int = BAND):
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


@dataclass
class Plan:
    """How one object is traced on the frame."""

    block: tuple  # (r0, r1, c0, c1): the pixels the seed's tests may pass (candidates)
    inner: tuple  # the pixels of ``block`` whose rays may hit it: the kernel runs there
    cull: object  # f(rs, cs) -> survivors (rows, cols) of a block's band, or None: all survive
    kernel: object  # f(rs, cs) -> (t, part), or (t, part, survivors) if ``culls``
    culls: bool = False


# The plan of an object no pixel of the frame can reach.
NOTHING = Plan((0, 0, 0, 0), (0, 0, 0, 0), None, None)
# An object's block of at most this many pixels goes to its kind's batch, if it has one:
# an object's own plan and kernel calls cost about 100 us and 10-20 ns a pixel, a
# batch's pair 0.1-0.3 us (measured here: 10^3 spheres of ~4,000-pixel blocks took
# 0.9 s batched at 4,096 and 0.56 s at 1,024).
SMALL_BLOCK = 1024
# An object of at most this many hits, of a kind that batches, is collected with its kind's
# others (``Collector``): its own surface call costs about 40 us, a hit's share 0.1 us,
# and the objects collected on their own share two threads (measured here: 10^4 spheres
# over a Full-HD frame collected in 0.25 s at 256, 0.10 s at 1,024; 10^3 and 10^5 alike).
SMALL_HITS = 1024


def batches_of(
    pin, shapes: list[Kind], blocks: np.ndarray, small: np.ndarray, balls: tuple
) -> list:
    """Per kind with a batch (``Kind.frame_batch``), the small objects it takes (indices
    into ``shapes``, in order), their places among the objects it was given, and the
    batch: [(objects, places, FrameBatch)]. ``balls``: ``bounding_balls(shapes)``."""
    centres, radii = balls
    out = []
    for cls, idx in by_class(shapes, np.flatnonzero(small)).items():
        made = cls.frame_batch(
            pin, [shapes[j] for j in idx.tolist()], blocks[idx], (centres[idx], radii[idx])
        )
        if made is not None and made.taken.any():
            out.append((idx[made.taken], np.flatnonzero(made.taken), made))
    return out


def ortho_batches(axes, shapes: list[Kind]) -> tuple[list, np.ndarray]:
    """On an orthographic frame, per kind with a batch there (``Kind.ortho_batch``), the
    objects of small blocks it takes (as ``batches_of``), and their blocks (m, 4)."""
    blocks = np.zeros((len(shapes), 4), np.int64)
    out = []
    for cls, idx in by_class(shapes).items():
        if cls.ortho_batch is Kind.ortho_batch:
            continue
        made_blocks, made = cls.ortho_batch(axes, [shapes[j] for j in idx.tolist()])
        area = np.maximum(made_blocks[:, 1] - made_blocks[:, 0], 0) * np.maximum(
            made_blocks[:, 3] - made_blocks[:, 2], 0
        )
        small = made.taken & (area <= SMALL_BLOCK)
        if small.any():
            blocks[idx[small]] = made_blocks[small]
            out.append((idx[small], np.flatnonzero(small), made))
    return out, blocks


def plan(
    rays: Rays,
    shapes: list[Kind],
    j: int,
    bounds: Bounds,
    packed: Packed,
    views,
    axes,
    pin,
    blocks,
) -> Plan:
    """Blocks, culling and kernel of object ``j``: the frame's structure where it helps,
    the seed's per-pixel tests and the generic kernel elsewhere."""
    shape = shapes[j]
    o, d, co, cd = views

    def codes(rs, cs):
        size = (rs.stop - rs.start, cs.stop - cs.start)
        return cull.codes_at(rays, shape, bounds, at(o, rs, cs), at(d, rs, cs), size) == 0

    def generic(rs, cs):
        return intersect_one(packed, j, at(co, rs, cs), at(cd, rs, cs))

    survivors, test, reach = codes, None, None
    if axes is not None:
        u, v, w = rays.basis
        x0, x1, y0, y1 = rect(shape, u, v, bounds)
        c0, c1 = cull.inside_run(axes.x, x0, x1)
        r0, r1 = cull.inside_run(axes.y, y0, y1)
        b = (r0, r1, c0, c1)
        reach = shape.extent(w, bounds)
        if not reach[1] > axes.plane:  # origins in front of it (BEHIND): per-pixel codes
            axes = None
        else:
            survivors = None
            outline = shape.image_outline(u, v, w, bounds)
            if isinstance(outline, ImageDisc):
                (cx, cy), radius = outline.centre, outline.radius
                dx, dy = axes.x[c0:c1] - cx, axes.y[r0:r1] - cy

                def survivors(rs, cs):
                    return ~cull.outside_disc(dx[None, cs], dy[rs, None], radius)

                survivors = pixels.shifted(survivors, b)
            elif isinstance(outline, ImageEllipse):  # the disc test, for an ellipse
                xs, ys = axes.x[c0:c1], axes.y[r0:r1]

                def survivors(rs, cs):
                    return ~cull.outside_ellipse(xs[None, cs], ys[rs, None], outline)

                survivors = pixels.shifted(survivors, b)
    else:
        b = tuple(blocks[0][j]) if blocks is not None else block(rays, shape, bounds)
        if pin is not None:
            pin = pin.within(b)
            test = pixels.conic(pin, *shape.bounding_sphere())
            if test is not None:
                survivors = pixels.shifted(test, b)
    chosen = pixels.choose(shape, b, axes, pin, reach, test) if packed.exact else None
    kernel, culls = (chosen.run, chosen.culls) if chosen is not None else (generic, False)
    inner = tuple(blocks[1][j]) if blocks is not None else b
    return Plan(b, inner, None if culls else survivors, kernel, culls)


def at_end(ends: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
    """The rays' ends (a (rows, cols) image, or one shared (1,)) on a block."""
    return ends if ends.ndim == 1 else ends[rs, cs]


def overlap(rs: slice, cs: slice, b: tuple) -> tuple[slice, slice] | None:
    """The part of a band inside block ``b``, as slices, or None."""
    r0, r1 = max(rs.start, b[0]), min(rs.stop, b[1])
    c0, c1 = max(cs.start, b[2]), min(cs.stop, b[3])
    return (slice(r0, r1), slice(c0, c1)) if r0 < r1 and c0 < c1 else None


def buffers(shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """A frame's empty depth buffer (inf), winners (-1), parts and candidate counts; all
    filled, even the zeros, so that their memory pages are touched here (perhaps by the
    helper thread), not in the depth pass."""
    return (
        np.full(shape, np.inf),
        np.full(shape, -1, np.int32),
        np.full(shape, 0, np.int8),
        np.full(shape, 0, np.int32),
    )


class DepthPass:
    """The depth buffer of a frame and the objects' plans; bands of blocks enter it."""

    def __init__(
        self,
        rays: Rays,
        shapes: list[Kind],
        bounds: Bounds,
        packed: Packed,
        cast: Rays,
        pending: Future | None = None,
    ):
        """``pending``: buffers(rays.shape) being made by another thread meanwhile."""
        views = (
            images(rays, rays.o),
            images(rays, rays.d),
            images(cast, cast.o),
            images(cast, cast.d),
        )
        self.seen = np.zeros(len(shapes), bool)  # some pixel survived culling, per object
        self.hits = np.zeros(len(shapes), np.int64)  # rays that hit it, nearest or not
        ends = rays.t_max  # where the rays end, as an image (None: unbounded)
        self.ends = None if ends is None else ends.reshape(rays.shape) if len(ends) > 1 else ends
        axes, pin = pixels.axes_of(rays), pixels.pinhole_of(rays)
        # An object whose block (perspective_blocks', for every object at once) holds no
        # pixel is left out before its plan is made: most of a large scatter's, on a
        # coarse grid. Its plan would cull nothing and enter nothing. Small blocks of a
        # kind that works many objects at once (``Kind.frame_batch``) are its batches'.
        # The others' inner blocks are worked then, for them alone.
        m = len(shapes)
        skip, batched = np.zeros(m, bool), np.zeros(m, bool)
        self.batches: list[tuple[np.ndarray, np.ndarray, object]] = []
        blocks = batch_blocks = None
        if not rays.parallel:
            balls = packed.balls()  # the blocks' and the batches'
            outer, inner = perspective_blocks(rays, shapes, np.zeros(m, bool), balls)
            blocks = (outer, inner)
            if axes is None:
                area = np.maximum(outer[:, 1] - outer[:, 0], 0) * np.maximum(
                    outer[:, 3] - outer[:, 2], 0
                )
                skip = area == 0
                if pin is not None and packed.exact:
                    small = ~skip & (area <= SMALL_BLOCK)
                    self.batches = batches_of(pin, shapes, outer, small, balls)
                    for js, _, _ in self.batches:
                        batched[js] = True
            own = np.flatnonzero(~skip & ~batched)
            if rays.grid.unit_axes is not None and len(own):
                inner[own] = box_blocks(rays.grid, [shapes[j] for j in own], outer[own])
            batch_blocks = outer
        elif axes is not None and packed.exact and bounds == "tight":
            # (the exercise's bounds test no disc: each object its own plan)
            self.batches, batch_blocks = ortho_batches(axes, shapes)
            for js, _, _ in self.batches:
                batched[js] = True
        # Batched and skipped objects share one empty plan: a scatter's 10^5 plans would
        # cost more than its batches. Every object's block is in ``blocks`` (m, 4).
        self.plans = [NOTHING] * m
        self.blocks = np.zeros((m, 4), np.int64)
        if batched.any():
            self.blocks[batched] = batch_blocks[batched]
        for j in np.flatnonzero(~skip & ~batched).tolist():
            self.plans[j] = plan(rays, shapes, j, bounds, packed, views, axes, pin, blocks)
            self.blocks[j] = self.plans[j].block
        made = pending.result() if pending is not None else buffers(rays.shape)
        self.depth, self.winner, self.part, self.candidates = made

    def band(self, j: int, rs: slice, cs: slice, seen: bool = False) -> bool:
        """Cull, intersect and enter one band of a block; whether some pixel survived
        (or ``seen``: known already)."""
        p = self.plans[j]
        if p.culls:
            t, pt, ok = p.kernel(rs, cs)
            sub, kept = (rs, cs), ok
        else:
            ok = p.cull(rs, cs) if p.cull is not None else None
            sub = overlap(rs, cs, p.inner)
            if sub is not None:
                t, pt = p.kernel(*sub)
                kept = (
                    None
                    if ok is None
                    else ok[
                        sub[0].start - rs.start : sub[0].stop - rs.start,
                        sub[1].start - cs.start : sub[1].stop - cs.start,
                    ]
                )
        if sub is not None:
            view, winner = self.depth[sub], self.winner[sub]
            # A hit at or beyond its ray's end (the far clip plane) is no hit.
            hit = t < (np.inf if self.ends is None else at_end(self.ends, *sub))
            if kept is not None:
                hit &= kept  # a hit only where the ray is a candidate
            self.hits[j] += np.count_nonzero(hit)
            closer = hit
            closer &= t < view  # strict: on a tie the earlier object keeps the pixel
            np.copyto(view, t, where=closer)
            np.copyto(winner, j, where=closer)
            np.copyto(self.part[sub], pt, where=closer)
        if ok is None:
            self.candidates[rs, cs] += 1
            return True
        self.candidates[rs, cs] += ok
        return seen or bool(ok.any())

    def run(self) -> None:
        """Every object in order over its whole block (a tie keeps the earlier object),
        then the batches' objects: each pixel keeps the nearest hit, and of equal ones the
        earliest object's, whichever order they come in."""
        seen = self.seen
        # The kernels' misses are inf and NaN by design: one error state for all of them.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for j, p in enumerate(self.plans):
                if p.kernel is None:
                    continue  # nothing to do, or a batch's
                for rs, cs in bands(p.block):
                    seen[j] = self.band(j, rs, cs, seen[j])
            for objects, places, batch in self.batches:
                self.batch(objects, places, batch)

    def batch(self, objects: np.ndarray, places: np.ndarray, batch) -> None:
        """One kind's batch (``pixels.FrameBatch``) of the objects ``objects`` (indices
        into the scene's; ``places`` theirs among the objects the batch was made of), by
        pairs of pixels and objects, into the depth buffer. The next pairs are made and
        worked on a helper thread while the last enter (``workers.one_ahead``)."""

        def worked(pairs):
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                return pairs, batch.run(pairs.of(places))

        cols = self.depth.shape[1]
        depth, winner = self.depth.reshape(-1), self.winner.reshape(-1)
        part, candidates = self.part.reshape(-1), self.candidates.reshape(-1)
        ends = None if self.ends is None else self.ends.reshape(-1)
        scratch = Scratch(len(depth))
        made = frame_pairs(self.blocks[objects], AHEAD_PAIRS)
        for pairs, (t, pt, ok) in workers.one_ahead(worked, made):
            pix, obj = pairs.rows * cols + pairs.cols, objects[pairs.j]
            np.add.at(candidates, pix[ok], candidates.dtype.type(1))  # (ufunc.at's fast path)
            self.seen[obj[ok]] = True
            hit = ok & (t < (np.inf if ends is None else ends if len(ends) == 1 else ends[pix]))
            np.add.at(self.hits, obj[hit], self.hits.dtype.type(1))
            pix, obj, t = pix[hit], obj[hit], t[hit]
            pt = np.broadcast_to(pt, hit.shape)[hit]
            first = scratch.nearest(pix, obj, t)
            pix, obj, t, pt = pix[first], obj[first], t[first], pt[first]
            # It enters where it is nearer than what is there, or as near and earlier.
            wins = (t < depth[pix]) | ((t == depth[pix]) & (obj < winner[pix]))
            pix = pix[wins]
            depth[pix], winner[pix], part[pix] = t[wins], obj[wins], pt[wins]

    def image(self) -> DepthImage:
        return DepthImage(self.depth, self.winner, self.part, self.candidates, self.seen, self.hits)


class Scratch:
    """Two frame-sized buffers for ``nearest``, made once for a batch's pair batches and
    put back as they were found after each."""

    def __init__(self, n: int):
        self.t, self.obj = np.full(n, np.inf), np.full(n, np.iinfo(np.int64).max)

    def nearest(self, pix: np.ndarray, obj: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Of pairs (pixel ``pix``, object ``obj``, distance ``t``), each pair once, the
        one of each pixel that is nearest, and of equal ones the earliest object's: their
        indices. Two minima scattered over the pixels (``ufunc.at``), not a sort."""
        best, first = self.t, self.obj
        np.minimum.at(best, pix, t)
        level = np.flatnonzero(t == best[pix])  # the nearest of their pixel
        at = pix[level]
        np.minimum.at(first, at, obj[level].astype(np.int64))
        chosen = level[obj[level] == first[at]]
        best[pix], first[at] = np.inf, np.iinfo(np.int64).max
        return chosen


@dataclass
class Hits:
    """The winning pixels object by object: what a nearest-only Trace of a frame holds;
    ``nearest`` finds a pixel's hit."""

    ray: np.ndarray  # flat pixel index
    obj: np.ndarray
    t: np.ndarray
    point: np.ndarray  # (3, k)
    normal: np.ndarray  # (3, k)
    nearest: np.ndarray  # per pixel: index into the hits, -1 for none


class Collector:
    """The winning pixels of a frame with their points and normals, object by object: an
    object's winners are found in its block, and its kind's surface is computed with its
    own parameters broadcast over them (nothing is gathered per hit). Each object's hits
    go to a slice of the output fixed beforehand, so objects may be collected in any
    order, by any thread, with the same result.

    Objects of few hits (at most SMALL_HITS: a scatter's) of a kind that batches on a
    frame (``Kind.frame_batch``) are collected a kind at a time instead, their
    parameters gathered per hit: the same bits, the kind's surface working element by
    element, without a few dozen numpy calls an object."""

    def __init__(self, rays: Rays, packed: Packed, image: DepthImage, blocks: np.ndarray):
        self.o, self.d = rays.o, rays.d
        self.packed, self.image, self.blocks = packed, image, blocks
        # Every object's winners at once, each object's in frame order: the winner image
        # holds an object only in its block.
        won = image.winner.reshape(-1)
        pix = np.flatnonzero(won >= 0)
        owner = won[pix]
        order = np.argsort(owner, kind="stable")
        self.won, self.owner = pix[order], owner[order]
        counts = np.bincount(owner, minlength=len(blocks)).astype(np.int64)
        self.offsets = np.r_[0, np.cumsum(counts)]
        k, n = int(self.offsets[-1]), image.depth.size
        ix = np.int32  # pixels and objects: 4 bytes a hit fewer to write than int64
        self.out = Hits(
            np.empty(k, ix),
            np.empty(k, ix),
            np.empty(k),
            np.empty((3, k)),
            np.empty((3, k)),
            np.full(n, -1, ix),
        )
        batching = np.array(
            [cls.frame_batch is not Kind.frame_batch for cls in packed.classes], bool
        )
        m = len(blocks)
        self.batched = (
            batching[packed.group[:m]] & (counts <= SMALL_HITS)
            if len(batching)
            else np.zeros(m, bool)
        )

    def winners(self, j: int) -> np.ndarray:
        """Flat frame indices of the pixels object j won, in frame order."""
        return self.won[int(self.offsets[j]) : int(self.offsets[j + 1])]

    def object(self, j: int) -> None:
        """The hits of object j: their points and normals, into its slice of the output."""
        pix = self.winners(j)
        if not len(pix):
            return
        here = slice(int(self.offsets[j]), int(self.offsets[j + 1]))
        self.fill(here, pix, j, *self.packed.one(j, 2))

    def kind(self, g: int) -> None:
        """The hits of kind group g's batched objects at once, its parameters per hit."""
        objects = self.batched & (self.packed.group[: len(self.blocks)] == g)
        here = np.flatnonzero(objects[self.owner])
        if not len(here):
            return
        obj = self.owner[here]
        params = self.packed.take(g, self.packed.local[obj])
        if here[-1] - here[0] + 1 == len(here):  # one run (a scatter of one kind): a slice
            here = slice(int(here[0]), int(here[-1]) + 1)
        self.fill(here, self.won[here], obj, self.packed.classes[g], params)

    def fill(self, here, pix: np.ndarray, obj, cls, params: dict) -> None:
        """Hits ``here`` (a slice or indices of the output) at frame pixels ``pix`` of
        objects ``obj``: their points o + t d and the kind's normals there."""
        out = self.out
        out.ray[here] = pix
        out.obj[here] = obj
        t = self.image.depth.reshape(-1).take(pix)
        out.t[here] = t
        if isinstance(here, slice):
            out.nearest[pix] = np.arange(here.start, here.stop, dtype=out.nearest.dtype)
        else:
            out.nearest[pix] = here
        o, d = self.vectors_at(self.o, pix), self.vectors_at(self.d, pix)
        part = self.image.part.reshape(-1).take(pix)
        point = np.multiply(d, t)
        point += o  # o + t d
        point, normal = cls.surface(params, point, part, point)
        out.point[:, here] = point
        out.normal[:, here] = normal + 0.0  # + 0.0 turns -0.0 into 0.0

    @staticmethod
    def vectors_at(a: np.ndarray, pix: np.ndarray) -> np.ndarray:
        """A ray array's vectors at frame pixels ``pix``: (3, k), or the shared (3, 1)."""
        if a.shape[1] == 1:
            return a
        picked = np.empty((3, len(pix)), a.dtype)
        for i in range(3):
            a[i].take(pix, out=picked[i], mode="clip")
        return picked

    def run(self, threads: int) -> Hits:
        """Every object's hits, the objects split between ``threads`` by their hit counts;
        then the batched kinds'."""
        own = np.flatnonzero(~self.batched)
        if threads > 1 and len(own):
            cum = np.cumsum(self.offsets[own + 1] - self.offsets[own])
            cuts = np.searchsorted(cum, cum[-1] * np.arange(1, threads) / threads)
            spans = np.split(own, np.clip(cuts, 0, len(own)))
            each(lambda js: [self.object(int(j)) for j in js], [s for s in spans if len(s)])
        else:
            for j in own.tolist():
                self.object(j)
        for g in self.packed.groups:
            self.kind(g)
        return self.out


def trace_frame(
    rays: Rays,
    shapes: list[Kind],
    bounds: Bounds,
    packed: Packed,
    exact: Packed,
    cast: Rays,
    threads: int | None = None,
):
    """(DepthImage, Hits, end): the depth pass (``cast``: the rays in the working precision,
    ``packed`` the objects in it), then the hits with their points and normals (in double,
    ``exact``); and when the depth pass ended (perf_counter).

    The depth pass runs on one thread, object by object: numpy holds the GIL between
    calls, and its operations, on an object's block, are mostly too small for two threads
    to gain (see BAND); a batch's pairs, a million at a time, are made and worked on a
    helper thread while the last million enter (``DepthPass.batch``). The hits are then
    collected by ``threads``, object by object; they are the same for any ``threads``.
    """
    threads = workers.THREADS if threads is None else threads
    two = threads > 1 and rays.n >= TWO_THREADS
    with ThreadPoolExecutor(1) as pool:
        run = DepthPass(
            rays, shapes, bounds, packed, cast, pool.submit(buffers, rays.shape) if two else None
        )
    run.run()
    ended = time.perf_counter()
    collect = Collector(rays, exact, run.image(), run.blocks)
    return run.image(), collect.run(2 if two else 1), ended


def nearest_depth(rays: Rays, shapes: list[Kind], bounds: Bounds) -> np.ndarray:
    """Each ray's nearest distance (n,) to ``shapes`` (inf: none), by the depth pass alone:
    no points or normals (the comparison's shells, say)."""
    packed = Packed(shapes)
    run = DepthPass(rays, shapes, bounds, packed, rays)
    run.run()
    return run.depth.reshape(rays.n)
