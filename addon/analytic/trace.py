"""The analytic pass: cull, intersect, nearest hit. One result object for every consumer."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import cull
from .intersect import Packed, intersect, surface
from .rays import Rays
from .shapes import Bounds, Shape


@dataclass
class Trace:
    """What the analytic pass found; reports and overlays read it, never recompute it.

    Hits are every (ray, object) pair with an intersection, ordered by ray and then
    by distance, so the first hit of a ray is its nearest.
    """

    rays: Rays
    shapes: list[Shape]
    bounds: str
    pair_ray: np.ndarray  # candidate pairs that survived culling
    pair_obj: np.ndarray
    hit_ray: np.ndarray
    hit_obj: np.ndarray
    hit_t: np.ndarray  # distance from the origin, scene units
    hit_point: np.ndarray
    hit_normal: np.ndarray  # unit, outward
    nearest: np.ndarray  # per ray: index into the hit arrays, -1 if the ray hits nothing
    cull_codes: np.ndarray | None = None  # (n_rays, n_objects) cull.REASONS codes, small runs
    timings: dict = field(default_factory=dict)

    @property
    def pairs(self) -> int:
        return len(self.rays) * len(self.shapes)

    @property
    def pairs_culled(self) -> int:
        return self.pairs - len(self.pair_ray)

    def hits_of(self, ray: int) -> slice:
        """The hits of one ray, nearest first, as a slice of the hit arrays."""
        lo, hi = np.searchsorted(self.hit_ray, [ray, ray + 1])
        return slice(int(lo), int(hi))


def nearest_per_ray(n: int, hit_ray: np.ndarray) -> np.ndarray:
    """Index of each ray's first entry in ray-sorted hit arrays, -1 for none."""
    nearest = np.full(n, -1)
    if len(hit_ray):
        first = np.flatnonzero(np.r_[True, hit_ray[1:] != hit_ray[:-1]])
        nearest[hit_ray[first]] = first
    return nearest


# Keep the per-pair cull decisions for reports up to this many pairs.
KEEP_CODES = 1_000_000


def trace(rays: Rays, shapes: list[Shape], bounds: Bounds = "tight") -> Trace:
    """Cull every (ray, object) pair, intersect the survivors, keep hits and nearest."""
    if bounds not in ("seed", "tight"):
        raise ValueError(f"bounds must be 'seed' or 'tight', not {bounds!r}")
    clock = time.perf_counter
    t0 = clock()
    keep = len(rays) * len(shapes) <= KEEP_CODES
    pair_ray, pair_obj, codes = cull.candidates(rays, shapes, bounds, keep)
    t1 = clock()
    packed = Packed(shapes)
    o, d = rays.origins[pair_ray], rays.directions[pair_ray]
    t, part = intersect(packed, o, d, pair_obj)
    hit = np.flatnonzero(np.isfinite(t))
    order = hit[np.lexsort((pair_obj[hit], t[hit], pair_ray[hit]))]
    point, normal = surface(packed, o[order], d[order], t[order], pair_obj[order], part[order])
    t2 = clock()
    hit_ray = pair_ray[order]
    result = Trace(
        rays=rays,
        shapes=list(shapes),
        bounds=bounds,
        pair_ray=pair_ray,
        pair_obj=pair_obj,
        hit_ray=hit_ray,
        hit_obj=pair_obj[order],
        hit_t=t[order],
        hit_point=point,
        hit_normal=normal,
        nearest=nearest_per_ray(len(rays), hit_ray),
        cull_codes=codes,
    )
    result.timings = {"cull": t1 - t0, "intersect": t2 - t1, "total": clock() - t0}
    return result
