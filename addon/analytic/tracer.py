"""The analytic pass: cull, intersect, nearest hit. One result object for every consumer.

Two ways through it, with the same culling, the same intersection formulas and so the
same numbers for the same (ray, object) pair:

* complete: every hit of every ray (what a report of a few rays lists);
* nearest: a depth buffer over the rays, each object tested only on its candidate
  rays (its image-space block on a camera grid), points and normals computed for the
  winners only. This is the fast path for whole camera frames.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import cull, image_pass
from .kinds import Bounds, Kind
from .packed import Packed, intersect, intersect_one, surface
from .rays import CHUNK, Rays, chunks
from .workers import in_order


@dataclass
class Trace:
    """What the analytic pass found; reports and overlays read it, never recompute it.

    A complete trace holds every hit of every ray, ordered by ray and then by distance,
    so the first hit of a ray is its nearest. A nearest-only trace holds just the first
    (on a camera frame grouped by bands of rows and kinds of object, not ordered by ray);
    ``nearest`` finds a ray's hit in either.
    """

    rays: Rays
    shapes: list[Kind]
    bounds: str
    hit_ray: np.ndarray
    hit_obj: np.ndarray
    hit_t: np.ndarray  # distance from the origin, scene units
    hit_point: np.ndarray  # (k, 3)
    hit_normal: np.ndarray  # (k, 3) unit, outward
    nearest: np.ndarray  # per ray: index into the hit arrays, -1 if the ray hits nothing
    candidates_per_ray: np.ndarray  # how many objects survived culling, per ray
    candidate_objects: np.ndarray  # (m,) bool: some ray survived culling for the object
    complete: bool
    precision: str = "double"  # "single" only when asked for
    # (n_rays, n_objects) cull.REASONS codes of small runs (a listing's: cull.PairCodes)
    cull_codes: np.ndarray | cull.PairCodes | None = None
    timings: dict = field(default_factory=dict)
    # (m,) how many rays hit each object, nearest or not (counted by a nearest-only pass as
    # it goes; a complete trace's are its hits): the same on every route.
    object_hits: np.ndarray | None = None

    def __post_init__(self):
        if self.object_hits is None:  # every hit is here
            self.object_hits = np.bincount(self.hit_obj, minlength=len(self.shapes))

    @property
    def pairs(self) -> int:
        return len(self.rays) * len(self.shapes)

    @property
    def pairs_culled(self) -> int:
        return self.pairs - int(self.candidates_per_ray.sum())

    def hits_of(self, ray: int) -> slice:
        """The hits of one ray, nearest first, as a slice of the hit arrays."""
        if not self.complete:
            k = int(self.nearest[ray])
            return slice(k, k + 1) if k >= 0 else slice(0, 0)
        lo, hi = np.searchsorted(self.hit_ray, [ray, ray + 1])
        return slice(int(lo), int(hi))


# Keep every hit and the per-pair cull decisions up to this many (ray, object) pairs.
KEEP_CODES = 1_000_000
# And for up to FEW_RAYS rays from a point (a stride-64 frame has 510), up to MAX_CODES
# pairs: there the code matrix (one bounding-sphere test of every pair at once, ~35 ns a
# pair) costs less than the frame pass's work per object (~0.17 ms): 10,000 objects on
# 510 rays took 0.34 s against 1.8 s. Parallel rays' code matrix is worked object by
# object: not for them.
FEW_RAYS = 4096
MAX_CODES = 32_000_000
# Unless more pairs than this survive culling (objects that each cover the whole frame,
# every pair a hit to hold): then the frame pass, which keeps the nearest hits only.
MAX_CANDIDATES = 2_000_000


def keeps_codes(rays: Rays, objects: int) -> bool:
    """Whether a trace of these rays on ``objects`` objects keeps every hit and the cull
    decisions of every pair (``trace``'s ``complete=None``)."""
    pairs = len(rays) * objects
    few = not rays.parallel and len(rays) <= FEW_RAYS and pairs <= MAX_CODES
    return pairs <= KEEP_CODES or few


def nearest_per_ray(n: int, hit_ray: np.ndarray) -> np.ndarray:
    """Index of each ray's first entry in ray-sorted hit arrays, -1 for none."""
    nearest = np.full(n, -1)
    if len(hit_ray):
        first = np.flatnonzero(np.r_[True, hit_ray[1:] != hit_ray[:-1]])
        nearest[hit_ray[first]] = first
    return nearest


def batches(pieces, size: int = CHUNK):
    """Consecutive small pieces grouped until they hold about ``size`` rays; a large
    piece goes on its own."""
    batch, count = [], 0
    for piece in pieces:
        if len(piece[1]) >= size // 4:
            if batch:
                yield batch
                batch, count = [], 0
            yield [piece]
            continue
        batch.append(piece)
        count += len(piece[1])
        if count >= size:
            yield batch
            batch, count = [], 0
    if batch:
        yield batch


def intersect_pairs(packed: Packed, rays: Rays, ray_idx, obj) -> tuple[np.ndarray, np.ndarray]:
    """t and part of (ray, object) pairs given by index arrays, a chunk at a time."""
    t = np.empty(len(ray_idx))
    part = np.empty(len(ray_idx), np.int8)
    for s in chunks(len(ray_idx)):
        k = s.stop - s.start
        o = np.broadcast_to(rays.o_at(ray_idx[s]), (3, k))
        d = np.broadcast_to(rays.d_at(ray_idx[s]), (3, k))
        t[s], part[s] = intersect(packed, o, d, obj[s])
    return t, part


def points_and_normals(packed: Packed, rays: Rays, ray_idx, t, obj, part):
    """The hit points and unit normals (k, 3) of the given hits, a chunk at a time.

    Stored component-major and returned as (k, 3) views: rows are copied, not transposed.
    """
    point, normal = np.empty((3, len(t))), np.empty((3, len(t)))
    for s in chunks(len(t)):
        o, d = rays.o_at(ray_idx[s]), rays.d_at(ray_idx[s])
        point[:, s], normal[:, s] = surface(packed, o, d, t[s], obj[s], part[s])
    return point.T, normal.T


PRECISIONS = {"double": np.float64, "single": np.float32}


def trace(
    rays: Rays,
    shapes: list[Kind],
    bounds: Bounds = "tight",
    complete: bool | None = None,
    precision: str = "double",
    codes: np.ndarray | None = None,
    candidates: list | None = None,
) -> Trace:
    """Cull every (ray, object) pair, intersect the survivors, keep hits and nearest.

    ``complete`` None: every hit for runs of up to KEEP_CODES pairs (and of few rays,
    ``keeps_codes``), else nearest only.
    ``precision`` "single" intersects in float32 (faster, less exact): only on request;
    culling, points and normals stay in double, from the single-precision distances.
    ``codes``: the pairs' cull codes (``cull.code_matrix``) when the caller has them
    (every hit is then kept, and the codes); ``candidates``: their ``cull.candidates_of``,
    when the caller has that too.
    """
    if bounds not in ("exercise", "tight"):
        raise ValueError(f"bounds must be 'exercise' or 'tight', not {bounds!r}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be 'double' or 'single', not {precision!r}")
    small = keeps_codes(rays, len(shapes))
    spent = 0.0  # the few rays' code matrix, when the frame pass is taken after all
    if complete is None:
        complete = small
        if small and codes is None and len(rays) * len(shapes) > KEEP_CODES:
            start = time.perf_counter()
            codes = cull.code_matrix(rays, shapes, bounds)
            if np.count_nonzero(codes == cull.CANDIDATE) > MAX_CANDIDATES:
                complete = small = False
                codes = None
            spent = time.perf_counter() - start
    if codes is not None:
        result = _complete(rays, shapes, bounds, True, PRECISIONS[precision], codes, candidates)
    else:
        run = _complete if complete else _nearest
        result = run(rays, shapes, bounds, small and complete, PRECISIONS[precision])
    for key in ("cull", "cull_and_intersect", "total"):  # the code matrix is culling
        if key in result.timings:
            result.timings[key] += spent
    result.precision = precision
    return result


def _complete(
    rays: Rays,
    shapes: list[Kind],
    bounds: Bounds,
    keep_codes: bool,
    dtype,
    codes: np.ndarray | None = None,
    candidates: list | None = None,
) -> Trace:
    clock = time.perf_counter
    t0 = clock()
    n, m = len(rays), len(shapes)
    if codes is None and keep_codes:
        codes = cull.code_matrix(rays, shapes, bounds)
    if codes is None:
        found = cull.candidate_rays(rays, shapes, bounds)
    else:
        found = candidates if candidates is not None else cull.candidates_of(codes)
    found = list(found)
    pair_ray = np.concatenate([idx for _, idx in found] + [np.zeros(0, int)])
    pair_obj = np.concatenate([np.full(len(idx), j) for j, idx in found] + [np.zeros(0, int)])
    t1 = clock()
    packed = Packed(shapes, dtype)
    exact = packed if dtype == np.float64 else Packed(shapes)
    cast = rays if dtype == np.float64 else rays.astype(dtype)
    t, part = intersect_pairs(packed, cast, pair_ray, pair_obj)
    t = rays.clip(pair_ray, t)  # a hit beyond a ray's end is no hit
    hit = np.flatnonzero(np.isfinite(t))
    order = hit[np.lexsort((pair_obj[hit], t[hit], pair_ray[hit]))]
    hit_ray = pair_ray[order]
    point, normal = points_and_normals(exact, rays, hit_ray, t[order], pair_obj[order], part[order])
    t2 = clock()
    candidates = np.bincount(pair_ray, minlength=n).astype(np.int32)
    result = Trace(
        rays,
        list(shapes),
        bounds,
        hit_ray,
        pair_obj[order],
        t[order],
        point,
        normal,
        nearest_per_ray(n, hit_ray),
        candidates,
        np.bincount(pair_obj, minlength=m) > 0,
        True,
        cull_codes=codes,
    )
    result.timings = {"cull": t1 - t0, "intersect": t2 - t1, "total": clock() - t0}
    return result


def _on_frame(rays, shapes, bounds, keep_codes, packed, exact, cast, t0) -> Trace:
    """_nearest() on a camera frame: blocks of pixel images (``image_pass``)."""
    f, h, ended = image_pass.trace_frame(rays, shapes, bounds, packed, exact, cast)
    result = Trace(
        rays,
        list(shapes),
        bounds,
        h.ray,
        h.obj,
        h.t,
        h.point.T,
        h.normal.T,
        h.nearest,
        f.candidates.ravel(),
        f.candidate_objects,
        False,
        cull_codes=cull.code_matrix(rays, shapes, bounds) if keep_codes else None,
        object_hits=f.object_hits,
    )
    total = time.perf_counter() - t0
    # Hits are collected while the depth pass goes on: "normals" is only the time after it.
    result.timings = {
        "cull_and_intersect": ended - t0,
        "normals": total - (ended - t0),
        "total": total,
    }
    return result


def _nearest(rays: Rays, shapes: list[Kind], bounds: Bounds, keep_codes: bool, dtype) -> Trace:
    clock = time.perf_counter
    t0 = clock()
    n, m = len(rays), len(shapes)
    packed = Packed(shapes, dtype)
    exact = packed if dtype == np.float64 else Packed(shapes)
    cast = rays if dtype == np.float64 else rays.astype(dtype)
    if rays.grid is not None:
        return _on_frame(rays, shapes, bounds, keep_codes, packed, exact, cast, t0)
    depth = np.full(n, np.inf)
    winner = np.full(n, -1, np.int32)
    part = np.zeros(n, np.int8)
    tested = []  # each piece's candidate rays, counted once at the end
    candidate_objects = np.zeros(m, bool)
    object_hits = np.zeros(m, np.int64)

    def work(batch):  # culling and intersection of a few pieces, in a worker thread
        kept = [(j, cull.survivors(rays, shapes[j], bounds, idx)) for j, idx in batch]
        if len(kept) == 1:  # one object's parameters broadcast over its rays: cheapest
            j, idx = kept[0]
            t, pt = intersect_one(packed, j, cast.o_at(idx), cast.d_at(idx))
            return kept, t, np.broadcast_to(pt, t.shape)  # a one-part kind's part: (1,)
        idx = np.concatenate([k for _, k in kept])
        obj = np.concatenate([np.full(len(k), j) for j, k in kept])
        o = np.broadcast_to(cast.o_at(idx), (3, len(idx)))
        d = np.broadcast_to(cast.d_at(idx), (3, len(idx)))
        t, pt = intersect(packed, o, d, obj)
        return kept, t, pt

    # Small pieces are batched (one kernel call per kind for many objects); numpy releases
    # the GIL in its loops, so batches are culled and intersected in parallel. Results
    # enter the depth buffer here, object by object in order, so that a tie goes to the
    # earlier object as in the complete path.
    for kept, t, pt in in_order(work, batches(cull.pieces(rays, shapes, bounds))):
        at = 0
        for j, idx in kept:
            tj, pj = t[at : at + len(idx)], pt[at : at + len(idx)]
            at += len(idx)
            tested.append(idx)
            candidate_objects[j] |= len(idx) > 0
            object_hits[j] += np.count_nonzero(tj < rays.t_max_at(idx))
            closer = tj < depth[idx]  # strict: on a tie the earlier object keeps the pixel
            won = idx[closer]
            depth[won], winner[won], part[won] = tj[closer], j, pj[closer]
    if rays.t_max is not None:  # the nearest hit beyond a ray's end: every hit is beyond
        winner[depth >= rays.t_max] = -1
    t1 = clock()
    candidates = np.bincount(np.concatenate([np.zeros(0, int), *tested]), minlength=n)
    candidates = candidates.astype(np.int32)
    hit_ray = np.flatnonzero(winner >= 0)
    obj = winner[hit_ray].astype(np.int64)
    point, normal = points_and_normals(exact, rays, hit_ray, depth[hit_ray], obj, part[hit_ray])
    nearest = np.full(n, -1)
    nearest[hit_ray] = np.arange(len(hit_ray))
    result = Trace(
        rays,
        list(shapes),
        bounds,
        hit_ray,
        obj,
        depth[hit_ray],
        point,
        normal,
        nearest,
        candidates,
        candidate_objects,
        False,
        cull_codes=cull.code_matrix(rays, shapes, bounds) if keep_codes else None,
        object_hits=object_hits,
    )
    total = clock() - t0
    result.timings = {"cull_and_intersect": t1 - t0, "normals": total - (t1 - t0), "total": total}
    return result
