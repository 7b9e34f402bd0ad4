"""Judge another ray caster's answers (Blender's ray_cast on the meshes) against the analytic ones.

The meshes Blender casts against are inscribed in the ideal surfaces: vertices on the
surface, faces inside it by at most the mesh's deviation (the sagitta), face normals
turned by at most its normal spread. A difference those cannot explain is a
disagreement; one they do explain is not:

* a *silhouette* ray hits the ideal surface but passes through the thin gap between
  it and the inscribed mesh. Exactly: it hits the ideal primitive but not the primitive
  shrunk by the deviation (which the mesh contains);
* an *occluded* ray meets an object that is not modelled (not a primitive) first.

Single-precision rounding in Blender adds a slack proportional to the scene's
coordinate magnitude. This module only compares arrays; bpy is not imported here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analytic import cull, workers
from ..analytic.image_pass import nearest_depth
from ..analytic.packed import Packed, intersect_one
from ..analytic.recognise.mesh import Deviation
from ..analytic.tracer import Trace, intersect_pairs, points_and_normals
from ..analytic.vec import cross_rows, dot_rows, norm_rows
from .answer import NO_HIT, UNMODELLED, OtherHits
from .groups import by_object

AGREE, SILHOUETTE, OCCLUDED, DISAGREE = 0, 1, 2, 3
STATUS = {AGREE: "agree", SILHOUETTE: "silhouette", OCCLUDED: "occluded", DISAGREE: "disagree"}
# Why a ray disagrees, in order of precedence.
MISSED_IN_FRONT, NOT_ON_SURFACE, FLIPPED, OFF_SURFACE, NORMAL_OFF = 1, 2, 3, 4, 5
# Single-precision slack: Blender's ray_cast works in float32 (2^-24 relative); its
# transforms and triangle tests lose a few dozen ulps of the coordinates' magnitude.
FLOAT32_SLACK = 2.0**-17
NORMAL_SLACK_DEG = 1e-3
# A face's normal from single-precision vertices: each vertex off by up to ROUNDING of the
# scene's magnitude turns the normal of a triangle of height h by up to ~2 ROUNDING mag / h
# (measured: 0.002 deg on the 0.03-high fan triangles of discs 16 from the origin).
ROUNDING = 2.0**-21
# From this many rays of a camera frame on, one depth pass over the shrunk primitives
# picks the rays that need the shells object by object (fewer: all rays are tried).
SHELL_PASS = 4096
JUDGE_CHUNK = 1 << 17  # hits judged at a time, by one thread


@dataclass(frozen=True)
class Tolerance:
    """Per-object allowances, from each mesh's own deviation from its ideal surface."""

    surface: np.ndarray  # (m,) how far inside the mesh may lie
    outside: np.ndarray  # (m,) how far outside (vertex rounding)
    normal_deg: np.ndarray  # (m,) face-normal spread
    slack: float  # single-precision allowance, scene units

    @property
    def shrink(self) -> np.ndarray:
        """How far each primitive moves in (negative) to lie inside its mesh."""
        return -(self.surface + self.slack)

    @property
    def grow(self) -> np.ndarray:
        """How far each primitive moves out to hold its mesh."""
        return self.outside + self.slack


@dataclass
class Comparison:
    status: np.ndarray  # (n,) AGREE / SILHOUETTE / OCCLUDED / DISAGREE
    reason: list  # (n,) None or why the ray disagrees
    surface_error: np.ndarray  # (n,) distance of the other hit from the analytic surface
    normal_error_deg: np.ndarray  # (n,) angle to the analytic normal at the same object
    flipped: np.ndarray  # (n,) the other normal faces the opposite way
    other: OtherHits
    tolerance: Tolerance
    why: np.ndarray  # (n,) 0 or the first reason it disagrees (MISSED_IN_FRONT, ...)

    @property
    def agree(self) -> np.ndarray:
        return self.status != DISAGREE


def tolerance(
    deviations: list[Deviation],
    result: Trace,
    surface: float | None = None,
    normal_deg: float | None = None,
) -> Tolerance:
    """Each modelled object's allowance: its own mesh's deviation, unless the caller sets one.

    ``surface`` (scene units) and ``normal_deg`` replace the mesh-derived allowances for
    every object: the accuracy a pipeline demands of the meshes, however fine they are.
    """
    m = len(deviations)
    sagitta = np.array([d.surface for d in deviations])
    outside = np.array([d.outside for d in deviations])
    if surface is not None:
        sagitta, outside = np.full(m, float(surface)), np.zeros(m)
    spread = np.array([d.normal_deg for d in deviations])
    if normal_deg is not None:
        spread = np.full(m, float(normal_deg))
    slack = scene_slack(result)
    altitude = np.array([d.altitude for d in deviations], dtype=np.float64)
    rounding = 2 * ROUNDING * (slack / FLOAT32_SLACK) / np.maximum(altitude, 1e-300)
    spread = spread + np.degrees(np.minimum(rounding, np.pi))
    return Tolerance(sagitta, outside, spread, slack=slack)


def scene_slack(trace: Trace) -> float:
    """Single-precision allowance: FLOAT32_SLACK times the scene's coordinate magnitude."""
    mags = [np.abs(trace.rays.origins).max(initial=0.0)]
    for s in trace.shapes:
        c, r = s.bounding_sphere()
        mags.append(np.abs(c).max() + r)
    return FLOAT32_SLACK * float(max(mags))


def _offset(trace: Trace, by: np.ndarray, shell: bool = False) -> list:
    """The primitives moved out (by > 0) or in along their normals.

    For the shell around a mesh an open tube keeps its ends open: only its wall has a mesh.
    """
    return offsets(trace.shapes, by, shell)


def offsets(shapes: list, by: np.ndarray, shell: bool = False) -> list:
    """``shapes`` each offset by its distance in ``by``, a kind's at once (its
    ``offset_all``)."""
    by = np.asarray(by, dtype=np.float64)
    out: list = [None] * len(shapes)
    for idx in by_kind(shapes, np.arange(len(shapes))):
        kind = type(shapes[int(idx[0])])
        moved = kind.offset_all([shapes[i] for i in idx.tolist()], by[idx], shell)
        for i, s in zip(idx.tolist(), moved, strict=True):
            out[i] = s
    return out


def shell_depth(trace: Trace, tol: Tolerance) -> np.ndarray | None:
    """Per ray of a camera frame, its nearest distance to the primitives shrunk by their
    allowances (inf: none), by one depth pass; None for other rays, or few of them
    (``_first_must``). It needs no other caster's answer, so it may be worked out while
    that caster runs."""
    if trace.rays.shape is None or len(trace.rays) <= SHELL_PASS:
        return None
    return nearest_depth(trace.rays, _offset(trace, tol.shrink, True), trace.bounds)


def _first_must(
    trace: Trace, tol: Tolerance, other_t: np.ndarray, shells: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Per ray, by when it must have met some mesh (inf: no such point) and which object;
    inf for a ray whose other hit (at ``other_t``) comes before any such point can.

    Each mesh lies in a shell between its primitive shrunk by the deviation and grown by
    the rounding. A ray that meets the inner surface (at t_in) and the outer one (t_out)
    crosses the shell, so it must cross the mesh by max(t_in, t_out): whether it starts
    outside (out, then in), inside (in, then out) or within the shell itself.

    That point is never nearer than the ray's nearest inner surface, nor than its exact
    hit (the exact surface lies between t_in and t_out): only rays whose other hit lies
    beyond both (by the slack) need the shells object by object. On a camera frame the
    nearest inner surface comes from one depth pass (``shells``, from ``shell_depth``);
    elsewhere the exact hit bounds it.
    """
    rays, n = trace.rays, len(trace.rays)
    first = np.full(n, np.inf)
    which = np.full(n, -1)
    shrink, grow = tol.shrink, tol.grow
    hit = trace.nearest >= 0
    lower = np.full(n, np.inf)
    lower[hit] = trace.hit_t[trace.nearest[hit]]
    if shells is not None:
        lower = np.maximum(lower, shells)
    # Half the slack as margin: the depth pass and the kernels below round differently.
    need = other_t > lower + 0.5 * tol.slack
    if not need.any():
        return first, which
    rows = np.flatnonzero(need)
    if trace.cull_codes is not None:  # the trace's own cull decisions, on these rays
        pairs = cull.candidates_of(trace.cull_codes[rows])
    else:  # culled again on these rays alone, not on all of them, and only against the
        # objects some ray of the trace survived culling for (a scatter's few in view)
        seen = np.flatnonzero(trace.candidate_objects)
        some = [trace.shapes[j] for j in seen]
        pairs = [
            (int(seen[j]), k) for j, k in cull.candidate_rays(rays.subset(rows), some, trace.bounds)
        ]
    # The shells of the objects these rays may meet (only those: each costs an offset).
    used = sorted({j for j, _ in pairs})
    at = {j: i for i, j in enumerate(used)}
    shapes = [trace.shapes[j] for j in used]
    inner = Packed(offsets(shapes, shrink[used], True))
    outer = Packed(offsets(shapes, grow[used], True))
    for j, k in pairs:  # inner within exact
        idx = rows[k]
        o, d = rays.o_at(idx), rays.d_at(idx)
        t_in, _ = intersect_one(inner, at[j], o, d)
        t_out, _ = intersect_one(outer, at[j], o, d)
        must = np.where(np.isfinite(t_in), np.maximum(t_in, t_out), np.inf)
        must = rays.clip(idx, must)  # a ray that ends first need not meet it
        better = must < first[idx]
        first[idx[better]], which[idx[better]] = must[better], j
    return first, which


def _errors(shapes: list, which: np.ndarray, p: np.ndarray, n: np.ndarray, allowed: np.ndarray):
    """(distance of each point p from the exact surface of its object ``shapes[which]``,
    all of one kind, angle in degrees of its normal n to the exact normal there): the
    angle is judged against every part of the surface the point is near (at a rim or an
    edge the mesh face may belong to either side), else against the nearest part."""
    cls = type(shapes[int(which[0])])
    dist, normals = cls.surface_parts_many(shapes, which, p)
    k = len(p)
    nearest = dist.argmin(axis=1)
    near = dist <= allowed[:, None]
    near[np.arange(k), nearest] = True
    # Most points are near one part only: their angle is to that part's normal alone.
    one = near.sum(axis=1) == 1
    angle = np.empty(k)
    angle[one] = _angle(normals[one, nearest[one]], n[one], cls.two_sided)
    many = np.flatnonzero(~one)  # at a rim or an edge: the least angle over the near parts
    if len(many):
        parts = normals.shape[1]
        each = _angle(
            normals[many].reshape(-1, 3), np.repeat(n[many], parts, axis=0), cls.two_sided
        ).reshape(-1, parts)
        angle[many] = np.where(near[many], each, np.inf).min(axis=1)
    return dist[np.arange(k), nearest], angle


def by_kind(shapes: list, x: np.ndarray):
    """The indices i of ``x`` (object indices) whose objects are of one kind, a kind at a
    time (each in x's order)."""
    kinds: dict[type, int] = {}
    code = np.array([kinds.setdefault(type(s), len(kinds)) for s in shapes], np.int64)
    of = code[x]
    for c in range(len(kinds)):
        sel = np.flatnonzero(of == c)
        if len(sel):
            yield sel


def _angle(a: np.ndarray, b: np.ndarray, two_sided: bool | np.ndarray) -> np.ndarray:
    """Degrees between the rows of a and b (unit vectors): atan2(|a x b|, a . b), exact
    near 0 where acos is not; a two-sided face's normal counts either way (per row, if
    ``two_sided`` is an array)."""
    cos = dot_rows(a, b)
    if np.any(two_sided):
        cos = np.where(two_sided, np.abs(cos), cos)
    return np.degrees(np.arctan2(norm_rows(cross_rows(a, b)), cos))


def _in_open_shell(trace: Trace, other: OtherHits, tol: Tolerance, rows, x) -> np.ndarray:
    """Whether the other hits (rays ``rows`` on objects ``x``) lie on an open mesh (an open
    tube's, an open cone's) where the exact surface lets the ray through.

    An open tube's mesh is not inside the exact solid: a ray entering an open end in the
    sliver between the ring polygon and the exact circle meets the mesh's side from
    outside, just below the rim, and may leave by the other end without touching the
    exact tube. Such a hit lies within the mesh's deviation of the exact surface: it is
    the mesh's deviation, like a silhouette, not a disagreement."""
    out = np.zeros(len(rows), bool)
    for j, sel in by_object(x, len(trace.shapes)):
        shape = trace.shapes[j]
        if shape.closed:
            continue
        dist = shape.surface_parts(other.point[rows[sel]])[0].min(axis=1)
        out[sel] = dist <= tol.surface[j] + tol.outside[j] + tol.slack
    return out


# Where the slack is more than this share of an object's bounding radius, the other
# caster's rounded points (and rays: Scene.ray_cast maps them into the object in single
# precision) say nothing of which part of it they are on.
LOOSE_POINTS = 0.1
# The least |cos| between the ray and the exact normal for a face's facing to tell a flip.
FACING = 0.1


def loose_objects(trace: Trace, tol: Tolerance) -> np.ndarray:
    """(m,) whether the slack is more than LOOSE_POINTS of each object's bounding radius."""
    radius = np.array([s.bounding_sphere()[1] for s in trace.shapes])
    return tol.slack > LOOSE_POINTS * radius


def _judge_at_exact_hits(
    trace: Trace,
    tol: Tolerance,
    rows,
    x,
    p_a,
    exact_normals,
    n_b,
    norm_err: np.ndarray,
    allowed_n: np.ndarray,
) -> np.ndarray:
    """Normals judged again at the exact hit on the same object (``p_a``, a point of its
    surface within ``gap`` of the face hit, which allowed_n allows for; ``exact_normals(k)``
    gives the normals there of the rows k) where the
    other caster's point judged them off, the nearer angle counting: against the part
    hit, and where that is off, the least angle over the parts within the mesh's
    deviation of it (at a rim or an edge the face may belong to either side). The other
    point stays the judge where it is right: an open tube's face hit through the sliver
    by its rim is the near wall, when the exact hit is the far one.

    The other caster's point may lie off the part its face belongs to by its rounding:
    float32 at 1e4 rounds to 1e-3, past a millimetre cone's apex, where the side's normal
    turns over. On an object the slack is that coarse on (``loose_objects``) the other
    caster has answered for a ray off by a share of the object, so that its face may be
    any part's: no angle is held against it (allowed_n 180), and a face is flipped when
    its normal faces the ray's way and the exact hit's the other (FACING). Returns, per
    row, whether it is flipped (rows of other objects: an angle over 90)."""
    loose = loose_objects(trace, tol)[x]
    two_sided = np.array([s.two_sided for s in trace.shapes])[x]
    need = np.flatnonzero(loose | (norm_err[rows] > allowed_n[rows]) | (norm_err[rows] > 90))
    if len(need):
        again = _angle(exact_normals(need), n_b[need], two_sided[need])
        off = np.flatnonzero((again > allowed_n[rows[need]]) | (again > 90))
        for sel in by_kind(trace.shapes, x[need[off]]):
            at = need[off[sel]]
            j = x[at]
            reach = tol.surface[j] + tol.outside[j] + 1e-12 * (1 + np.abs(p_a[at]).max(axis=1))
            least = _errors(trace.shapes, j, p_a[at], n_b[at], reach)[1]
            again[off[sel]] = np.minimum(again[off[sel]], least)
        r = rows[need]
        norm_err[r] = np.where(loose[need], again, np.minimum(norm_err[r], again))
    flipped = norm_err[rows] > 90
    at = np.flatnonzero(loose)
    if len(at):
        d = trace.rays.d_at(rows[at])
        d = np.broadcast_to(d, (3, len(at))).T
        face, exact = dot_rows(n_b[at], d), dot_rows(exact_normals(at), d)
        flipped[at] = ~two_sided[at] & (face * exact < 0) & (np.abs(exact) > FACING)
        allowed_n[rows[at]] = 180.0
    return flipped


def compare(
    trace: Trace, other: OtherHits, tol: Tolerance, shells: np.ndarray | bool = True
) -> Comparison:
    """Classify every ray's other answer against the analytic hits (all rays at once).

    ``shells``: ``shell_depth(trace, tol)`` if the caller has it (True: worked out here)."""
    rays, n = trace.rays, len(trace.rays)
    slack = tol.slack
    other_t = np.full(n, np.inf)
    hit = np.flatnonzero(other.obj != NO_HIT)
    off = other.point[hit] - rays.origins[hit]
    other_t[hit] = np.sqrt(np.einsum("ij,ij->i", off, off))
    why = np.zeros(n, dtype=np.int8)
    status = np.full(n, AGREE, dtype=np.int8)

    if shells is True:
        shells = shell_depth(trace, tol)
    first_must, in_obj = _first_must(trace, tol, other_t, shells)
    why[first_must + slack < other_t] = MISSED_IN_FRONT

    status[(other.obj == NO_HIT) & (trace.nearest >= 0)] = SILHOUETTE
    status[other.obj == UNMODELLED] = OCCLUDED

    # Rays where the other caster hit a modelled object X, and the exact hit on X itself:
    # the analytic nearest hit where X is the nearest object (most rays), else traced.
    packed = Packed(trace.shapes)
    rows = np.flatnonzero(other.obj >= 0)
    x = other.obj[rows]
    near = trace.nearest[rows]
    same = near >= 0
    same[same] = trace.hit_obj[near[same]] == x[same]
    t_x = np.empty(len(rows))
    t_x[same] = trace.hit_t[near[same]]
    rest = np.flatnonzero(~same)
    t_rest, part_rest = intersect_pairs(packed, rays, rows[rest], x[rest])
    t_x[rest] = rays.clip(rows[rest], t_rest)
    exact_t = np.full(n, np.inf)  # the exact hit on the object the other caster hit
    exact_t[rows] = t_x
    lost, found = ~np.isfinite(t_x), np.isfinite(t_x)
    if lost.any():  # no exact hit on X: fine if X grown by its rounding is hit (grazing)
        outer = Packed(_offset(trace, tol.grow))
        r = rows[lost]
        t_out, _ = intersect_pairs(outer, rays, r, x[lost])
        grazing = np.isfinite(t_out) | _in_open_shell(trace, other, tol, r, x[lost])
        status[r[grazing]] = SILHOUETTE
        why[r[~grazing & (why[r] == 0)]] = NOT_ON_SURFACE

    surf_err = np.full(n, np.nan)
    norm_err = np.full(n, np.nan)
    flipped = np.zeros(n, bool)
    allowed_s = np.full(n, np.nan)
    allowed_n = np.full(n, np.nan)
    # The exact hit on X, and the exact normal there.
    p_a = np.empty((len(rows), 3))
    p_a[same] = trace.hit_point[near[same]]
    ok = np.isfinite(t_x[rest])
    p_a[rest[ok]], n_rest = points_and_normals(
        packed, rays, rows[rest[ok]], t_rest[ok], x[rest[ok]], part_rest[ok]
    )
    # Where each row's exact normal is, gathered only for the rows that need it: a hit of
    # the trace (>= 0) or a row -1 - k of n_rest.
    src = np.where(same, near, -1)
    src[rest[ok]] = -1 - np.arange(int(ok.sum()))
    rows, x, p_a, src = rows[found], x[found], p_a[found], src[found]

    def exact_normals(k: np.ndarray) -> np.ndarray:
        at = src[k]
        out = np.empty((len(k), 3))
        mine = at >= 0
        out[mine] = trace.hit_normal[at[mine]]
        out[~mine] = n_rest[-1 - at[~mine]]
        return out

    if len(rows):
        p_b, n_b = other.point[rows], other.normal[rows]
        allowed_s[rows] = tol.surface[x] + tol.outside[x] + slack
        gap = norm_rows(p_a - p_b)  # a curved normal turns by gap / r
        curvature = np.array([s.curvature_radius() for s in trace.shapes])
        allowed_n[rows] = tol.normal_deg[x] + np.degrees(gap / curvature[x]) + NORMAL_SLACK_DEG

        # One formula per kind, on chunks of its hits shared between threads (numpy
        # releases the GIL in these large operations); each chunk writes its own rows.
        def judge(sel):
            surf, angle = _errors(trace.shapes, x[sel], p_b[sel], n_b[sel], allowed_s[rows[sel]])
            surf_err[rows[sel]], norm_err[rows[sel]] = surf, angle

        items = [
            sel[k : k + JUDGE_CHUNK]
            for sel in by_kind(trace.shapes, x)
            for k in range(0, len(sel), JUDGE_CHUNK)
        ]
        workers.each(judge, items, 1 if len(rows) < JUDGE_CHUNK else None)
        flipped[rows] = _judge_at_exact_hits(
            trace, tol, rows, x, p_a, exact_normals, n_b, norm_err, allowed_n
        )
        for code, bad in (
            (FLIPPED, flipped[rows]),
            (OFF_SURFACE, surf_err[rows] > allowed_s[rows]),
            (NORMAL_OFF, norm_err[rows] > allowed_n[rows]),
        ):
            why[rows[bad & (why[rows] == 0)]] = code

    status[why > 0] = DISAGREE
    names = [s.name for s in trace.shapes]
    reason: list = [None] * n
    for i in np.flatnonzero(why):  # words only for the rays that disagree
        hit = other.name[i] or "nothing"
        code = int(why[i])
        if code == MISSED_IN_FRONT and names[in_obj[i]] == hit and np.isfinite(exact_t[i]):
            # The same object: its hit lies behind the exact surface by more than allowed.
            j = in_obj[i]
            allowed = tol.surface[j] + tol.outside[j] + slack
            reason[i] = (
                f"ray_cast hit {hit} {other_t[i] - exact_t[i]:.3g} behind its exact surface "
                f"(allowed {allowed:.3g})"
            )
        elif code == MISSED_IN_FRONT:
            reason[i] = f"ray_cast hit {hit} but {names[in_obj[i]]} is in front"
        elif code == NOT_ON_SURFACE:
            reason[i] = f"ray_cast hit {hit}, which the exact surface misses"
        elif code == FLIPPED:
            reason[i] = f"flipped face on {hit}: its normal points inward"
        elif code == OFF_SURFACE:
            reason[i] = (
                f"ray_cast hit lies {surf_err[i]:.3g} from {hit}'s surface "
                f"(allowed {allowed_s[i]:.3g})"
            )
        else:
            reason[i] = (
                f"ray_cast normal is {norm_err[i]:.3g} deg off on {hit} "
                f"(allowed {allowed_n[i]:.3g})"
            )
    return Comparison(status, reason, surf_err, norm_err, flipped, other, tol, why)
