"""Which rays a report lists, and each one's whole story: every object it may hit or that
culled it (and why), every hit along it, Blender's hit and its distance. A frame's pass
keeps the nearest hits only; the listed rays are traced again, alone, in full."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analytic.cull import code_matrix, frame_codes
from ..analytic.tracer import Trace, trace
from .answer import NO_HIT
from .compare import Comparison

# Up to this many rays every ray is listed; beyond it the disagreements (at most
# LIST_DISAGREEMENTS) and an evenly spread sample of SAMPLE rays.
LIST_ALL, LIST_DISAGREEMENTS, SAMPLE = 1000, 1000, 100


@dataclass
class Listing:
    """The rays listed: (k,) their indices in the trace, ``info`` (the report's
    ``rays_listed``), ``detail`` a complete trace holding them (ray ``at[i]`` there for
    listed ray i), and (k,) the distance of Blender's hit from each one's origin."""

    rays: np.ndarray
    info: dict
    detail: Trace
    at: np.ndarray
    ray_cast_t: np.ndarray | None


def rays_to_list(result: Trace, cmp: Comparison | None) -> tuple[np.ndarray, dict]:
    """Which rays the report lists: all of few; of many, the disagreements and a sample."""
    n = len(result.rays)
    if n <= LIST_ALL:
        return np.arange(n), {"total": n, "listed": n, "all": True}
    bad = np.flatnonzero(~cmp.agree)[:LIST_DISAGREEMENTS] if cmp is not None else np.zeros(0, int)
    sample = np.unique(np.linspace(0, n - 1, SAMPLE).round().astype(int))
    listed = np.union1d(bad, sample)
    info = {
        "total": n,
        "listed": len(listed),
        "all": False,
        "disagreements": len(bad),
        "sample": len(sample),
    }
    return listed, info


def listing(result: Trace, cmp: Comparison | None) -> Listing:
    """The listed rays, traced in full where the pass did not keep every hit and cull."""
    listed, info = rays_to_list(result, cmp)
    if result.complete and result.cull_codes is not None:
        detail, at = result, listed
    else:
        rays, subset = result.rays, result.rays.subset(listed)
        found = None
        if rays.grid is not None and not rays.parallel:  # a perspective frame's blocks
            codes, found = frame_codes(rays, listed, result.shapes)
        else:
            codes = code_matrix(subset, result.shapes, result.bounds)
        detail = trace(subset, result.shapes, result.bounds, True, codes=codes, candidates=found)
        at = np.arange(len(listed))
    distance = None
    if cmp is not None:
        hit = cmp.other.obj[listed] != NO_HIT
        gap = cmp.other.point[listed] - result.rays.origins[listed]
        distance = np.where(hit, np.linalg.norm(gap, axis=1), np.nan)
    return Listing(listed, info, detail, at, distance)
