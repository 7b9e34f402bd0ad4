"""What a report states, counted: each object's figures (its rays, hits, Blender's hits on
it, their errors' maximum and 99th percentile, its bounds) and the summary's counts,
worked over every ray at once. The report formats them; nothing there counts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analytic.kinds import rect
from ..analytic.tracer import Trace
from .answer import NO_HIT
from .compare import OCCLUDED, SILHOUETTE, Comparison


def per_object(values: np.ndarray, owner: np.ndarray, m: int) -> tuple[list, list]:
    """The max and 99th percentile of ``values`` (n,) for each of objects 0..m-1 (``owner``
    (n,), negative for none; None for an object with no value), np.percentile's linear
    method (its bits) on each object's values. Of a run of at most a hundred values the
    99th percentile lies between its two largest, found by scattered maxima (a scatter's
    objects' runs); the longer runs are sorted, by object and value."""
    keep = (owner >= 0) & np.isfinite(values)
    owner, values = owner[keep], values[keep]
    count = np.bincount(owner, minlength=m)
    present = np.flatnonzero(count)
    n = count[present]
    virtual = (n - 1) * 0.99  # np.percentile(run, 99) of each run, as numpy works it
    below = np.floor(virtual)
    gamma = virtual - below
    top = np.full(m, -np.inf)
    np.maximum.at(top, owner, values)
    # Each run's second largest value: the run's largest taken out once (its first place).
    at_top = np.flatnonzero(values == top[owner])
    first = np.full(m, len(values))
    np.minimum.at(first, owner[at_top], at_top)
    rest = values.copy()
    rest[first[present]] = -np.inf
    second = np.full(m, -np.inf)
    np.maximum.at(second, owner, rest)
    b = top[present]
    a = np.where(n > 1, second[present], b)  # ranks n - 2 and n - 1 (one value: both n - 1)
    deep = np.flatnonzero(below < n - 2)  # runs of more than a hundred values
    if len(deep):
        a[deep], b[deep] = _ranked(values, owner, present[deep], below[deep])
    diff = b - a
    p99_run = np.where(gamma >= 0.5, b - diff * (1 - gamma), a + diff * gamma)
    maxima, p99 = [None] * m, [None] * m
    for j, t, p in zip(present.tolist(), top[present].tolist(), p99_run.tolist(), strict=True):
        maxima[j], p99[j] = t, p
    return maxima, p99


def _ranked(values: np.ndarray, owner: np.ndarray, which: np.ndarray, below: np.ndarray):
    """The values of ranks ``below`` and ``below`` + 1 (capped at the last) of the runs of
    the objects ``which`` (increasing): one sort by object and value."""
    picked = np.isin(owner, which)
    owner, values = owner[picked], values[picked]
    order = np.lexsort((values, owner))
    ranked = values[order]
    ends = np.searchsorted(owner[order], np.r_[which, which[-1] + 1])
    start, n = ends[:-1], np.diff(ends)
    lo = start + np.minimum(below.astype(np.intp), n - 1)
    hi = start + np.minimum(below.astype(np.intp) + 1, n - 1)
    return ranked[lo], ranked[hi]


def largest(values: np.ndarray) -> float | None:
    """The largest finite value, None if there is none."""
    values = values[np.isfinite(values)]
    return float(values.max()) if len(values) else None


@dataclass
class ObjectFigures:
    """Per modelled object j (the trace's order): (m,) counts and, when compared, Blender's
    hits on it and their errors; its bounds as the report gives them."""

    rays_hit: np.ndarray  # rays whose hits include it
    nearest: np.ndarray  # rays it is the nearest hit of
    rects: list  # (x_min, x_max, y_min, y_max) in the image plane, None without one
    spheres: list  # (centre (3,), radius) bounding spheres
    theirs: np.ndarray | None = None  # Blender's hits on it
    flipped: np.ndarray | None = None
    disagreements: np.ndarray | None = None
    surface: tuple[list, list] | None = None  # (max, p99) of the surface errors
    normal: tuple[list, list] | None = None  # (max, p99) of the normal errors, degrees


def object_figures(trace: Trace, cmp: Comparison | None) -> ObjectFigures:
    m = len(trace.shapes)
    basis = trace.rays.basis
    hit = trace.nearest[trace.nearest >= 0]
    figures = ObjectFigures(
        rays_hit=trace.object_hits,
        nearest=np.bincount(trace.hit_obj[hit], minlength=m),
        rects=[rect(s, basis[0], basis[1], trace.bounds) if basis else None for s in trace.shapes],
        spheres=[s.bounding_sphere() for s in trace.shapes],
    )
    if cmp is not None:
        owner = np.where(cmp.other.obj >= 0, cmp.other.obj, -1)
        counted = owner >= 0
        figures.theirs = np.bincount(owner[counted], minlength=m)
        figures.flipped = np.bincount(owner[counted & cmp.flipped], minlength=m)
        figures.disagreements = np.bincount(owner[counted & ~cmp.agree], minlength=m)
        figures.surface = per_object(cmp.surface_error, owner, m)
        figures.normal = per_object(cmp.normal_error_deg, owner, m)
    return figures


def summary_counts(trace: Trace, cmp: Comparison | None) -> dict:
    """The report's summary: what was cast and hit, and the verdict with its counts."""
    out = {
        "rays": len(trace.rays),
        "objects": len(trace.shapes),
        "pairs": trace.pairs,
        "pairs_culled": trace.pairs_culled,
        "hits": int(np.sum(trace.nearest >= 0)),
        "hit_pairs": int(trace.object_hits.sum()),
    }
    if cmp is None:
        out.update(
            ray_cast_hits=None,
            disagreements=None,
            max_surface_error=None,
            max_normal_error_deg=None,
            passed=True,
            checked=bool(trace.shapes),
            status="passed" if trace.shapes else "skipped",
        )
        return out
    disagreements = int(np.sum(~cmp.agree))
    out.update(
        ray_cast_hits=int(np.sum(cmp.other.obj != NO_HIT)),
        disagreements=disagreements,
        silhouette=int(np.sum(cmp.status == SILHOUETTE)),
        occluded=int(np.sum(cmp.status == OCCLUDED)),
        flipped=int(cmp.flipped.sum()),
        max_surface_error=largest(cmp.surface_error),
        max_normal_error_deg=largest(cmp.normal_error_deg),
        slack=cmp.tolerance.slack,
        passed=disagreements == 0,
        checked=True,
        status="passed" if disagreements == 0 else "failed",
    )
    return out
