"""The JSON report: one writer for every entry point (demo, cast, validate, the operators).

Floats keep full double precision: Python writes the shortest repr that reads back
bit for bit. Values that are not finite (a ray that hit nothing) are written as null.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from . import __version__
from .analytic.cull import REASONS, code_matrix
from .analytic.kinds import rect
from .analytic.tracer import Trace
from .analytic.tracer import trace as analytic_trace
from .atomic import write_bytes
from .compare import NO_HIT, STATUS, Comparison, by_object
from .model import SceneObject
from .schema import REPORT_FORMAT
from .trade import trades

# Up to this many rays every ray is listed; beyond it the disagreements (at most
# LIST_DISAGREEMENTS) and an evenly spread sample of SAMPLE rays.
LIST_ALL, LIST_DISAGREEMENTS, SAMPLE = 1000, 1000, 100
# Up to this many objects a listed ray names every object that culled it (and why);
# beyond it, it counts them by reason (``cull_list=True`` names them all the same).
CULL_LIST_OBJECTS = 64


def jsonable(value):
    """Plain JSON types: numpy scalars and arrays become floats and lists, inf/NaN null."""
    kind = type(value)  # plain scalars first, by identity: a report holds ~50 per object
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is str or kind is int or kind is bool or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def _max(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(values.max()) if len(values) else None


def _p99(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.percentile(values, 99)) if len(values) else None


def _hit(trace: Trace, k: int) -> dict:
    return {
        "object": trace.shapes[trace.hit_obj[k]].name,
        "t": float(trace.hit_t[k]),
        "point": trace.hit_point[k].tolist(),
        "normal": trace.hit_normal[k].tolist(),
    }


def _per_object(values: np.ndarray, owner: np.ndarray, m: int) -> tuple[list, list]:
    """The max and 99th percentile of ``values`` for each of objects 0..m-1 (``owner``):
    one grouping by object, then each object's values alone (the percentile partitions,
    it does not sort): O(values + objects), not a pass over all values per object."""
    keep = (owner >= 0) & np.isfinite(values)
    owner, values = owner[keep], values[keep]
    maxima, p99 = [None] * m, [None] * m
    for j, idx in by_object(owner, m):
        run = values[idx]
        maxima[j] = float(run.max())
        p99[j] = float(np.percentile(run, 99, method="linear"))
    return maxima, p99


def object_entries(objects: list[SceneObject], trace: Trace, cmp: Comparison | None) -> list:
    index = {s.name: j for j, s in enumerate(trace.shapes)}
    basis = trace.rays.basis
    m = len(trace.shapes)
    rays_hit = trace.object_hits
    nearest = np.bincount(trace.hit_obj[trace.nearest[trace.nearest >= 0]], minlength=m)
    if cmp is not None:
        owner = np.where(cmp.other.obj >= 0, cmp.other.obj, -1)
        counted = owner >= 0
        theirs = np.bincount(owner[counted], minlength=m)
        flipped = np.bincount(owner[counted & cmp.flipped], minlength=m)
        bad = np.bincount(owner[counted & ~cmp.agree], minlength=m)
        surface = _per_object(cmp.surface_error, owner, m)
        normal = _per_object(cmp.normal_error_deg, owner, m)
    entries = []
    for obj in objects:
        entry = {"name": obj.name, "kind": obj.kind}
        shape = obj.shape
        if shape is None:
            entry.update(params=None, rect=None, reason=obj.reason)
            entries.append(entry)
            continue
        j = index[obj.name]
        centre, radius = shape.bounding_sphere()
        entry.update(
            params=shape.params(),
            rect=list(rect(shape, basis[0], basis[1], trace.bounds)) if basis else None,
            reason=None,
            bounding_sphere={"center": centre.tolist(), "radius": radius},
            deviation=obj.deviation.as_dict() if obj.deviation else None,
            mesh=obj.detail,
            rays_hit=int(rays_hit[j]),
            nearest_hits=int(nearest[j]),
        )
        if cmp is not None:
            entry.update(
                ray_cast_hits=int(theirs[j]),
                max_surface_error=surface[0][j],
                surface_error_p99=surface[1][j],
                max_normal_error_deg=normal[0][j],
                normal_error_deg_p99=normal[1][j],
                flipped=int(flipped[j]),
                disagreements=int(bad[j]),
            )
        entries.append(entry)
    return entries


def ray_entry(
    trace: Trace,
    i: int,
    detail: Trace,
    k: int,
    cmp: Comparison | None,
    names: list[str],
    cull_list: bool,
) -> dict:
    """Ray ``i`` of ``trace``: its cull decisions and hits from ``detail`` (ray ``k`` there),
    a complete trace of the listed rays. The objects culled are counted by reason, and
    listed by name only if ``cull_list``: a ray of a 10,000-object scene is culled by
    nearly all of them."""
    entry = {"index": i}
    if trace.rays.shape is not None:
        entry["pixel"] = trace.rays.grid_pixel(i).tolist()  # [row, column], row 0 at the top
    codes = detail.cull_codes[k]
    culled = np.flatnonzero(codes)
    counts = np.bincount(codes[culled], minlength=len(REASONS))
    entry |= {
        "origin": trace.rays.origins[i].tolist(),
        "direction": trace.rays.given[i].tolist(),
        "candidates": [names[j] for j in np.flatnonzero(codes == 0).tolist()],
        "culled_by": {REASONS[c]: int(counts[c]) for c in np.flatnonzero(counts).tolist()},
        "culled": (
            [{"object": names[j], "reason": REASONS[int(codes[j])]} for j in culled.tolist()]
            if cull_list
            else None
        ),
    }
    hits = detail.hits_of(k)
    entry["hits"] = [_hit(detail, h) for h in range(hits.start, hits.stop)]
    if cmp is None:
        entry.update(ray_cast=None, agree=None, status="not compared", reason=None)
        return entry
    other = cmp.other
    if other.obj[i] == NO_HIT:
        entry["ray_cast"] = None
    else:
        p = other.point[i]
        entry["ray_cast"] = {
            "object": other.name[i],
            "t": float(np.linalg.norm(p - trace.rays.origins[i])),
            "point": p.tolist(),
            "normal": other.normal[i].tolist(),
        }
    entry.update(
        agree=bool(cmp.agree[i]),
        status=STATUS[int(cmp.status[i])],
        reason=cmp.reason[i],
        surface_error=float(cmp.surface_error[i]),
        normal_error_deg=float(cmp.normal_error_deg[i]),
    )
    return entry


def rays_to_list(trace: Trace, cmp: Comparison | None) -> tuple[np.ndarray, dict]:
    """Which rays the report lists: all of few; of many, the disagreements and a sample."""
    n = len(trace.rays)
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


def summary(trace: Trace, cmp: Comparison | None) -> dict:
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
        silhouette=int(np.sum(cmp.status == 1)),
        occluded=int(np.sum(cmp.status == 2)),
        flipped=int(cmp.flipped.sum()),
        max_surface_error=_max(cmp.surface_error),
        max_normal_error_deg=_max(cmp.normal_error_deg),
        slack=cmp.tolerance.slack,
        passed=disagreements == 0,
        checked=True,
        status="passed" if disagreements == 0 else "failed",
    )
    return out


def build_report(
    objects: list[SceneObject],
    trace: Trace,
    comparison: Comparison | None = None,
    blender: str | None = None,
    timings: dict | None = None,
    source: dict | None = None,
    warnings: list[str] | None = None,
    compare: str | None = None,
    cull_list: bool | None = None,
    targets: dict | None = None,
) -> dict:
    """The report of one analysis (see README: the keys a caller can rely on); ``targets``
    ({"gap", "normal_deg"}) are the mesh trade's (``trade``).

    Its size is O(listed rays + objects): per-object figures come from one pass over the
    rays, and a ray names the objects it may hit, counting (not naming) those culled in
    a scene of more than CULL_LIST_OBJECTS objects unless ``cull_list``.
    """
    names = [s.name for s in trace.shapes]
    if cull_list is None:
        cull_list = len(names) <= CULL_LIST_OBJECTS
    listed, listing = rays_to_list(trace, comparison)
    if trace.complete and trace.cull_codes is not None:
        detail, pairs = trace, [(int(i), int(i)) for i in listed]
    else:  # every hit and cull decision of the listed rays: trace them on their own
        subset = trace.rays.subset(listed)
        codes = code_matrix(subset, trace.shapes, trace.bounds)
        detail = analytic_trace(subset, trace.shapes, trace.bounds, True, codes=codes)
        pairs = [(int(i), k) for k, i in enumerate(listed)]
    report = {
        "format": REPORT_FORMAT,
        "version": __version__,
        "blender": blender,
        "bounds": trace.bounds,
        "source": source or {},
        "parallel": trace.rays.parallel,
        "precision": trace.precision,
        "compare": compare if comparison is not None else "none",
        "warnings": list(warnings or []),
        "objects": object_entries(objects, trace, comparison),
        "rays_listed": listing,
        "rays": [ray_entry(trace, i, detail, k, comparison, names, cull_list) for i, k in pairs],
        "summary": summary(trace, comparison),
        "timings_s": timings if timings is not None else dict(trace.timings),
    }
    trades(report["objects"], objects, targets)
    return jsonable(report)


def write_json(path: str | os.PathLike, data: dict, what: str = "report") -> None:
    """Write atomically: a reader never sees half a report, a failure leaves no file."""
    text = dumps(data) + "\n"
    write_bytes(path, text.encode("utf-8"), what)


def dumps(value, depth: int = 0, levels: int = 2) -> str:
    """JSON with one line per key and per entry of the top ``levels`` (a listed ray, an
    object), each line by the C encoder: ``indent`` would take Python's, ten times slower."""
    if depth < levels and isinstance(value, (dict, list)) and value:
        pad = " " * (depth + 1)
        if isinstance(value, dict):
            items = [
                f"{pad}{json.dumps(k)}: {dumps(v, depth + 1, levels)}" for k, v in value.items()
            ]
            open_, close = "{", "}"
        else:
            items = [pad + dumps(v, depth + 1, levels) for v in value]
            open_, close = "[", "]"
        return open_ + "\n" + ",\n".join(items) + "\n" + " " * depth + close
    return json.dumps(value, allow_nan=False)
