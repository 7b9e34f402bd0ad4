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

from . import cull
from .intersect import Packed, intersect, intersect_one, surface
from .rays import Rays
from .shapes import Bounds, Shape


@dataclass
class Trace:
    """What the analytic pass found; reports and overlays read it, never recompute it.

    Hits are ordered by ray and then by distance, so the first hit of a ray is its
    nearest. A complete trace holds every hit of every ray, a nearest-only trace just
    the first.
    """

    rays: Rays
    shapes: list[Shape]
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
    cull_codes: np.ndarray | None = None  # (n_rays, n_objects) cull.REASONS codes, small runs
    timings: dict = field(default_factory=dict)

    @property
    def pairs(self) -> int:
        return len(self.rays) * len(self.shapes)

    @property
    def pairs_culled(self) -> int:
        return self.pairs - int(self.candidates_per_ray.sum())

    def hits_of(self, ray: int) -> slice:
        """The hits of one ray, nearest first, as a slice of the hit arrays."""
        lo, hi = np.searchsorted(self.hit_ray, [ray, ray + 1])
        return slice(int(lo), int(hi))


# Keep every hit and the per-pair cull decisions up to this many (ray, object) pairs.
KEEP_CODES = 1_000_000


def nearest_per_ray(n: int, hit_ray: np.ndarray) -> np.ndarray:
    """Index of each ray's first entry in ray-sorted hit arrays, -1 for none."""
    nearest = np.full(n, -1)
    if len(hit_ray):
        first = np.flatnonzero(np.r_[True, hit_ray[1:] != hit_ray[:-1]])
        nearest[hit_ray[first]] = first
    return nearest


def trace(
    rays: Rays, shapes: list[Shape], bounds: Bounds = "tight", complete: bool | None = None
) -> Trace:
    """Cull every (ray, object) pair, intersect the survivors, keep hits and nearest.

    ``complete`` None: every hit for runs of up to KEEP_CODES pairs, else nearest only.
    """
    if bounds not in ("seed", "tight"):
        raise ValueError(f"bounds must be 'seed' or 'tight', not {bounds!r}")
    small = len(rays) * len(shapes) <= KEEP_CODES
    if complete is None:
        complete = small
    return (_complete if complete else _nearest)(rays, shapes, bounds, small and complete)


def _complete(rays: Rays, shapes: list[Shape], bounds: Bounds, keep_codes: bool) -> Trace:
    clock = time.perf_counter
    t0 = clock()
    n, m = len(rays), len(shapes)
    codes = cull.code_matrix(rays, shapes, bounds) if keep_codes else None
    found = list(cull.candidate_rays(rays, shapes, bounds))
    pair_ray = np.concatenate([idx for _, idx in found] + [np.zeros(0, int)])
    pair_obj = np.concatenate([np.full(len(idx), j) for j, idx in found] + [np.zeros(0, int)])
    t1 = clock()
    packed = Packed(shapes)
    o, d = rays.o_at(pair_ray), rays.d_at(pair_ray)
    t, part = intersect(packed, np.broadcast_to(o, (3, len(pair_ray))),
                        np.broadcast_to(d, (3, len(pair_ray))), pair_obj)  # fmt: skip
    hit = np.flatnonzero(np.isfinite(t))
    order = hit[np.lexsort((pair_obj[hit], t[hit], pair_ray[hit]))]
    hit_ray = pair_ray[order]
    point, normal = surface(
        packed, rays.o_at(hit_ray), rays.d_at(hit_ray), t[order], pair_obj[order], part[order]
    )
    t2 = clock()
    candidates = np.bincount(pair_ray, minlength=n).astype(np.int32)
    result = Trace(
        rays, list(shapes), bounds, hit_ray, pair_obj[order], t[order],
        np.ascontiguousarray(point.T), np.ascontiguousarray(normal.T),
        nearest_per_ray(n, hit_ray), candidates,
        np.bincount(pair_obj, minlength=m) > 0, True, codes,
    )  # fmt: skip
    result.timings = {"cull": t1 - t0, "intersect": t2 - t1, "total": clock() - t0}
    return result


def _nearest(rays: Rays, shapes: list[Shape], bounds: Bounds, keep_codes: bool) -> Trace:
    clock = time.perf_counter
    t0 = clock()
    n, m = len(rays), len(shapes)
    packed = Packed(shapes)
    depth = np.full(n, np.inf)
    winner = np.full(n, -1, np.int32)
    part = np.zeros(n, np.int8)
    candidates = np.zeros(n, np.int32)
    candidate_objects = np.zeros(m, bool)
    for j, idx in cull.candidate_rays(rays, shapes, bounds):
        candidates[idx] += 1  # idx holds each ray once
        candidate_objects[j] = len(idx) > 0
        if not len(idx):
            continue
        t, pt = intersect_one(packed, j, rays.o_at(idx), rays.d_at(idx))
        closer = t < depth[idx]  # strict: on a tie the earlier object keeps the pixel
        won = idx[closer]
        depth[won], winner[won], part[won] = t[closer], j, pt[closer]
    t1 = clock()
    hit_ray = np.flatnonzero(winner >= 0)
    obj = winner[hit_ray].astype(np.int64)
    point, normal = surface(
        packed, rays.o_at(hit_ray), rays.d_at(hit_ray), depth[hit_ray], obj, part[hit_ray]
    )
    nearest = np.full(n, -1)
    nearest[hit_ray] = np.arange(len(hit_ray))
    result = Trace(
        rays, list(shapes), bounds, hit_ray, obj, depth[hit_ray],
        np.ascontiguousarray(point.T), np.ascontiguousarray(normal.T), nearest, candidates,
        candidate_objects, False, cull.code_matrix(rays, shapes, bounds) if keep_codes else None,
    )  # fmt: skip
    total = clock() - t0
    result.timings = {"cull_and_intersect": t1 - t0, "normals": total - (t1 - t0), "total": total}
    return result
