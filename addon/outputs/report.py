"""The JSON report: one writer for every entry point (demo, cast, validate, the operators),
formatting a verdict (``judge.verdict``); it computes nothing of its own.

Floats keep full double precision: Python writes the shortest repr that reads back
bit for bit. Values that are not finite (a ray that hit nothing) are written as null.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .. import __version__
from ..analytic.cull import REASONS, dense_row, ray_codes
from ..analytic.tracer import Trace
from ..judge.answer import NO_HIT
from ..judge.compare import STATUS
from ..judge.verdict import Verdict
from .atomic import write_bytes
from .schema import REPORT_FORMAT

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


def _hit(trace: Trace, k: int) -> dict:
    return {
        "object": trace.shapes[trace.hit_obj[k]].name,
        "t": float(trace.hit_t[k]),
        "point": trace.hit_point[k].tolist(),
        "normal": trace.hit_normal[k].tolist(),
    }


def _entry(verdict: Verdict, obj, trade, index: dict) -> dict:
    """One object's full entry: its parameters and figures (``statistics``)."""
    fig, cmp = verdict.figures, verdict.comparison
    entry = {"name": obj.name, "kind": obj.kind}
    shape = obj.shape
    if shape is None:
        entry.update(params=None, rect=None, reason=obj.reason)
        return entry
    j = index[obj.name]
    centre, radius = fig.spheres[j]
    entry.update(
        params=shape.params(),
        rect=list(fig.rects[j]) if fig.rects[j] is not None else None,
        reason=None,
        bounding_sphere={"center": centre.tolist(), "radius": radius},
        deviation=obj.deviation.as_dict() if obj.deviation else None,
        mesh=obj.detail,
        rays_hit=int(fig.rays_hit[j]),
        nearest_hits=int(fig.nearest[j]),
    )
    if cmp is not None:
        entry.update(
            ray_cast_hits=int(fig.theirs[j]),
            max_surface_error=fig.surface[0][j],
            surface_error_p99=fig.surface[1][j],
            max_normal_error_deg=fig.normal[0][j],
            normal_error_deg_p99=fig.normal[1][j],
            flipped=int(fig.flipped[j]),
            disagreements=int(fig.disagreements[j]),
        )
    if obj.defects:
        entry["defects"] = list(obj.defects)
    if trade is not None:
        entry["trade"] = trade
    return entry


def object_entries(verdict: Verdict) -> tuple[list, list]:
    """The report's ``objects`` (each scene object in full) and ``instances`` (per
    prototype: how many, their figures summed or at their worst, and in full only those
    that disagree, are flipped, have a defect or are not modelled, up to NAMED)."""
    index = {s.name: j for j, s in enumerate(verdict.trace.shapes)}
    objects, groups = [], {}
    for k, obj in enumerate(verdict.objects):
        prototype = (obj.detail or {}).get("prototype")
        if prototype is None:
            objects.append(_entry(verdict, obj, verdict.trades[k], index))
        else:
            groups.setdefault(prototype, []).append((obj, k))  # its trade only if named
    return objects, [_group(verdict, name, members, index) for name, members in groups.items()]


NAMED = 100  # instances of a prototype named in full at most (the worst first)


def _group(verdict: Verdict, prototype: str, members: list, index: dict) -> dict:
    fig, cmp = verdict.figures, verdict.comparison
    first = members[0][0]
    rows = np.array([index[o.name] for o, _ in members if o.shape is not None], dtype=np.int64)
    kinds: dict = {}
    for obj, _ in members:
        kinds[obj.kind] = kinds.get(obj.kind, 0) + 1
    group = {
        "prototype": prototype,
        "instancer": first.detail.get("instancer"),
        "instance_of": first.detail.get("instance_of"),
        "count": len(members),
        "kinds": kinds,
        "reason": first.reason if first.shape is None else None,
        "rays_hit": int(fig.rays_hit[rows].sum()) if len(rows) else 0,
        "nearest_hits": int(fig.nearest[rows].sum()) if len(rows) else 0,
    }

    def worst(values: list) -> float | None:
        known = [values[j] for j in rows.tolist() if values[j] is not None]
        return max(known) if known else None

    bad = []
    if cmp is not None:
        group.update(
            ray_cast_hits=int(fig.theirs[rows].sum()) if len(rows) else 0,
            disagreements=int(fig.disagreements[rows].sum()) if len(rows) else 0,
            flipped=int(fig.flipped[rows].sum()) if len(rows) else 0,
            max_surface_error=worst(fig.surface[0]),
            max_normal_error_deg=worst(fig.normal[0]),
        )
        bad = [
            (int(fig.disagreements[index[o.name]]), o, k)
            for o, k in members
            if o.shape is not None
            and (fig.disagreements[index[o.name]] or fig.flipped[index[o.name]] or o.defects)
        ]
    else:
        bad = [(0, o, k) for o, k in members if o.shape is not None and o.defects]
    bad.sort(key=lambda b: -b[0])
    group["named"] = [_entry(verdict, o, verdict.trades[k], index) for _, o, k in bad[:NAMED]]
    return group


def ray_entry(verdict: Verdict, q: int, names: list[str], cull_list: bool) -> dict:
    """The ``q``-th listed ray: its cull decisions and hits from the listing's complete
    trace. The objects culled are counted by reason, and listed by name only if
    ``cull_list``: a ray of a 10,000-object scene is culled by nearly all of them."""
    trace, cmp, listed = verdict.trace, verdict.comparison, verdict.listing
    i, k, detail = int(listed.rays[q]), int(listed.at[q]), listed.detail
    entry = {"index": i}
    if trace.rays.shape is not None:
        entry["pixel"] = trace.rays.grid_pixel(i).tolist()  # [row, column], row 0 at the top
    counts, candidates = ray_codes(detail.cull_codes, k)
    counts[0] = 0  # the candidates: listed, not counted
    culled = None
    if cull_list:
        codes = dense_row(detail.cull_codes, k)
        culled = [
            {"object": names[j], "reason": REASONS[int(codes[j])]}
            for j in np.flatnonzero(codes).tolist()
        ]
    entry |= {
        "origin": trace.rays.origins[i].tolist(),
        "direction": trace.rays.given[i].tolist(),
        "candidates": [names[j] for j in candidates.tolist()],
        "culled_by": {REASONS[c]: int(counts[c]) for c in np.flatnonzero(counts).tolist()},
        "culled": culled,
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
        entry["ray_cast"] = {
            "object": other.name[i],
            "t": float(listed.ray_cast_t[q]),
            "point": other.point[i].tolist(),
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


def build_report(
    verdict: Verdict,
    blender: str | None = None,
    timings: dict | None = None,
    source: dict | None = None,
    warnings: list[str] | None = None,
    compare: str | None = None,
    cull_list: bool | None = None,
) -> dict:
    """The report of one judged analysis (see docs/REPORT.md: the keys a caller can rely
    on), formatted: every figure is the verdict's.

    Its size is O(listed rays + objects): a ray names the objects it may hit, counting
    (not naming) those culled in a scene of more than CULL_LIST_OBJECTS objects unless
    ``cull_list``.
    """
    trace = verdict.trace
    names = [s.name for s in trace.shapes]
    if cull_list is None:
        cull_list = len(names) <= CULL_LIST_OBJECTS
    objects, instances = object_entries(verdict)
    report = {
        "format": REPORT_FORMAT,
        "version": __version__,
        "blender": blender,
        "bounds": trace.bounds,
        "source": source or {},
        "parallel": trace.rays.parallel,
        "precision": trace.precision,
        "compare": compare if verdict.comparison is not None else "none",
        "warnings": list(warnings or []) + verdict.warnings,
        "objects": objects,
        "instances": instances,
        "rays_listed": verdict.listing.info,
        "rays": [ray_entry(verdict, q, names, cull_list) for q in range(len(verdict.listing.rays))],
        "summary": dict(verdict.summary),
        "timings_s": timings if timings is not None else dict(trace.timings),
    }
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
