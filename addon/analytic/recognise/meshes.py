"""Mesh -> primitive: the kinds' recognisers tried in order on the welded world-space mesh.

Each kind's recogniser (``recognise/<kind>.py``, tried in ``FITS`` order) reads the mesh
by topology and geometry, in world space, so that the same solid gets the same verdict
whatever route built it; ``mesh`` holds the shared topology facts. The first kind that
fits is the answer, with its mesh's deviation from the exact surface; when none does, the
reason names each kind's objection.

A mesh that many objects share (linked duplicates), and meshes that are affine copies of
one another (``affine_copies``), are recognised once, in the first one's own space; each
object then only needs the kinds an affine map takes that kind to (``FAMILIES``), fitted
in its world space on its own vertices, and its deviation is its own mesh's mapped
(``recognise_alike``). Each object's fit is a job; the command line shares the jobs out
over forked processes (``share``, from ``farm.pool``).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..kinds import table_name
from ..vec import norm_rows
from . import FAMILIES, FITS, RECOGNISERS
from .base import Recogniser
from .linked import MappedDeviation, OwnFits
from .mesh import Mesh, NotPrimitive, Recognition, Unlikely, affine, topology, weld
from .place import placed, similar

NAMES = "a sphere, ellipsoid, cylinder, cone, box, plane or disc"
# A linked duplicate whose map stretches some direction this many times more than another
# is recognised on its own: far from a similarity, tolerances and thresholds of the fits
# (relative to the world extent, angles between face normals) could decide otherwise.
LINKED_CONDITION = 1e4
# Meshes of the same triangles are affine copies when one map takes each vertex of one to
# within this fraction of the extent of the other's (copies built apart round their
# single-precision vertices apart: ~1e-7).
ALIKE = 1e-6
# Vertices spread this much less across some direction than along the widest are flat
# (single-precision rounding of a turned plane: ~1e-7).
FLAT = 1e-6


def transform_problem(matrix: np.ndarray) -> tuple[str | None, np.ndarray | None]:
    """Why a 4x4 object matrix cannot place a primitive (or None), and its linear part's
    singular values (None if it is not finite)."""
    if not np.isfinite(matrix).all():
        return "its transform is not finite (NaN or inf)", None
    singular = np.linalg.svd(matrix[:3, :3], compute_uv=False)
    if singular[-1] <= 1e-12 * max(singular[0], 1e-300):
        return "its transform is singular (a zero scale flattens it)", singular
    return None, singular


def recognise_mesh(
    verts: np.ndarray, tris: np.ndarray, matrix: np.ndarray, cache: dict | None = None
) -> Recognition:
    """The primitive these triangles form under ``matrix`` (4x4), or why they form none.

    ``cache`` (a dict kept by the caller for one scene) shares the topology of meshes
    with the same triangles."""
    matrix = np.asarray(matrix, dtype=np.float64)
    problem, _ = transform_problem(matrix)
    if problem:
        return Recognition(None, problem)
    own, tris = weld(verts, tris)
    mesh = Mesh(affine(matrix, own), tris, topology(tris, len(own), cache), quick=True)
    return recognise_welded(mesh, matrix)


def with_altitude(found: Recognition, mesh: Mesh) -> Recognition:
    """``found`` with its mesh's smallest triangle height, which bounds how far float32
    rounding may turn a face's normal (``compare``'s allowance)."""
    if found.deviation is None:
        return found
    return replace(found, deviation=replace(found.deviation, altitude=mesh.altitude))


def recognise_welded(mesh: Mesh, matrix: np.ndarray) -> Recognition:
    """recognise_mesh on a welded world-space mesh (quick tests allowed)."""
    try:
        mesh.check_basic()
    except NotPrimitive as err:
        return Recognition(None, f"not {NAMES}: it {err}")
    local = np.linalg.inv(matrix)
    # Each kind's reason in words: an exception kept here would keep this frame through
    # its traceback (a cycle, and with it every caller's objects until a collection).
    reasons: dict = {}
    unlikely = []  # the kinds a quick test rejected
    for rec in FITS:
        try:
            return with_altitude(rec.fit(mesh, local), mesh)
        except NotPrimitive as err:
            reasons[rec] = str(err)
            if isinstance(err, Unlikely):
                unlikely.append(rec)
        except (np.linalg.LinAlgError, ValueError) as err:  # a degenerate fit
            reasons[rec] = f"degenerate ({err})"
    # None fits. A kind its quick tests rejected gets its full fit's reason.
    mesh.quick = False
    for rec in unlikely:
        try:
            # only if a quick test was wrong: then it is
            return with_altitude(rec.fit(mesh, local), mesh)
        except NotPrimitive as full:
            reasons[rec] = str(full)
        except (np.linalg.LinAlgError, ValueError) as full:
            reasons[rec] = f"degenerate ({full})"
    what = f"{len(mesh.v)} vertices, {len(mesh.t)} triangles"
    why = "; ".join(f"{_named(rec)}: {err}" for rec, err in reasons.items())
    return Recognition(None, f"not {NAMES} ({what}; {why})")


def _named(rec: type[Recogniser]) -> str:
    """A recogniser's kind in a reason's words ("elliptic cylinder")."""
    return table_name(rec.kind).replace("_", " ")


def first_fit(
    mesh: Mesh, matrix: np.ndarray, kinds: tuple[type[Recogniser], ...]
) -> Recognition | None:
    """The first of the recognisers ``kinds`` (in FITS order) that the mesh is, or None."""
    local = np.linalg.inv(matrix) if any(k.own_frame for k in kinds) else None
    for rec in kinds:
        try:
            return with_altitude(rec.fit(mesh, local), mesh)
        except (NotPrimitive, np.linalg.LinAlgError, ValueError):
            continue
    return None


def recognise_shared(
    verts: np.ndarray, tris: np.ndarray, matrices: list[np.ndarray], cache: dict | None = None
) -> list[Recognition]:
    """recognise_mesh of one mesh under each matrix (linked duplicates: objects of one
    mesh, each with its own transform), the mesh recognised once (``recognise_alike``)."""
    return recognise_alike([(verts, tris, matrices)], cache)[0]


@dataclass(frozen=True)
class VertexSpread:
    """Vertices about their centroid ``c`` by their singular value decomposition
    (``x - c = u diag(s) vt``): what affine_copies needs of the mesh copies are of."""

    c: np.ndarray
    x: np.ndarray  # the vertices less c
    u: np.ndarray
    s: np.ndarray
    vt: np.ndarray

    @classmethod
    def of(cls, v: np.ndarray) -> VertexSpread:
        c = v.mean(axis=0)
        x = v - c
        u, s, vt = np.linalg.svd(x, full_matrices=False)
        return cls(c, x, u, s, vt)

    @property
    def rank(self) -> int:
        """3, 2 for a flat mesh (a third value of rounding only), 1 or 0 on a line."""
        s = self.s
        return 0 if not s[0] > 0 else 3 if s[2] > FLAT * s[0] else 2 if s[1] > FLAT * s[0] else 1


def affine_signatures(vs: np.ndarray) -> np.ndarray:
    """Per mesh of ``vs`` (N, V, 3), a few numbers an affine map leaves alone: how far some
    vertices are from the centroid in the frame that makes the vertices' covariance the
    identity (what is left of an affine map there is a rotation), in the directions they
    span (``VertexSpread.rank``). Copies' are equal to within rounding. (N, 8), all at once (a
    batch of 3x3 eigenproblems): a few microseconds a mesh, not a hundred."""
    count, n = vs.shape[:2]
    if n < 4:
        return np.zeros((count, 0))
    x = vs - vs.mean(axis=1, keepdims=True)
    lam, e = np.linalg.eigh(x.transpose(0, 2, 1) @ x)  # ascending: squared singular values
    spans = lam > FLAT**2 * lam[:, -1:]
    some = x[:, np.linspace(0, n - 1, 8).astype(int)] @ e
    # Only the directions a mesh spans count (VertexSpread.rank: a flat mesh spans 2).
    with np.errstate(divide="ignore", invalid="ignore"):
        norm = np.where(spans[:, None, :], some**2 / lam[:, None, :], 0.0)
    return np.sqrt(n * norm.sum(axis=2))


# Vertices (copies x vertices) affine_copies works at a time: its arrays stay small.
COPY_BATCH = 1 << 18


def affine_copies(own: VertexSpread, vs: np.ndarray) -> list[tuple[np.ndarray, float] | None]:
    """Per mesh of ``vs`` (N, V, 3: welded vertices of the same triangles as ``own``'s, row
    for row), the 4x4 affine map A with its vertices ~ A ``own``'s and the largest distance
    of a vertex from its image; None if ``own`` lies on a line or the map leaves a vertex
    further than ALIKE of the extent. In batches of 3x3 maps.

    A flat mesh fixes the map in its plane only: off it, the map takes the unit normal to
    the image's, scaled by the geometric mean of the plane's two stretches."""
    count = len(vs)
    keep = own.rank
    if keep < 2:
        return [None] * count
    out: list = []
    step = max(1, COPY_BATCH // max(vs.shape[1], 1))
    u, s, vt = own.u[:, :keep], own.s[:keep], own.vt
    for lo in range(0, count, step):
        v = vs[lo : lo + step]
        c = v.mean(axis=1)
        y = v - c[:, None]
        rows = vt[:keep].T @ ((u.T @ y) / s[:, None])  # y ~ own.x @ rows, (n, 3, 3)
        flat_ok = np.ones(len(v), bool)
        if keep == 2:
            normal = np.cross(vt[0] @ rows, vt[1] @ rows)
            area = np.sqrt(np.einsum("ni,ni->n", normal, normal))
            flat_ok = area > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                rows = rows + np.sqrt(area)[:, None, None] * (
                    vt[2][None, :, None] * (normal / area[:, None])[:, None, :]
                )
        off = y - own.x @ rows
        residual = np.sqrt(np.einsum("nvi,nvi->nv", off, off).max(axis=1))
        size = np.maximum(np.ptp(v, axis=1).max(axis=1), 1e-300)
        for k in range(len(v)):
            if not (flat_ok[k] and residual[k] <= ALIKE * size[k]):
                out.append(None)
                continue
            a = np.eye(4)
            a[:3, :3] = rows[k].T
            a[:3, 3] = c[k] - rows[k].T @ own.c
            out.append((a, float(residual[k])))
    return out


# A job's base when its object is its mesh's own refusal, under a similarity.
REFUSED = -2

# How recognition's jobs may be shared out: called with ``run(place, here)`` and the
# count of jobs, it returns every job's answer in order (``farm.pool.forked``).
Share = Callable[[Callable[[int, bool], Recognition], int], list[Recognition]]


def recognise_alike(
    meshes: list[tuple[np.ndarray, np.ndarray, list[np.ndarray]]],
    cache: dict | None = None,
    share: Share | None = None,
) -> list[list[Recognition]]:
    """recognise_mesh of each mesh (vertices, triangles) under each of its matrices, the
    meshes that are one another's affine copies recognised once.

    Meshes of the same welded triangles whose vertices one affine map takes to another's
    (linked duplicates, and the same primitive added again and moved, scaled or turned
    with its transform applied: copies to within rounding, ``affine_copies``) are the first
    one's under the composed map, each object then fitted as a linked duplicate is, on
    its own vertices; its deviation bound is the copy's plus how far its vertices are
    from the copy's (``MappedDeviation.residual``)."""
    out: list[list[Recognition | None]] = [[None] * len(m[2]) for m in meshes]
    cache = {} if cache is None else cache
    # (vertex count, hash of the welded triangles) -> the first meshes of their affine
    # signature, each with the meshes of its signature [(mesh index, welded vertices)],
    # and their signatures (a row each): a mesh is taken for a copy of the first whose
    # signature is its own to within 1e-6 (``affine_copies`` checks that).
    welded = [weld(verts, tris) for verts, tris, _ in meshes]
    keys = [
        (len(v), t.shape, hashlib.blake2b(np.ascontiguousarray(t).data).digest()) for v, t in welded
    ]
    of_key: dict = {}
    for i, key in enumerate(keys):
        of_key.setdefault(key, []).append(i)
    signs: list = [None] * len(meshes)
    for same in of_key.values():  # the meshes of one key together
        for i, sign in zip(
            same, affine_signatures(np.stack([welded[i][0] for i in same])), strict=True
        ):
            signs[i] = sign
    groups: dict = {}
    for i, ((v, t), key, sign) in enumerate(zip(welded, keys, signs, strict=True)):
        firsts, signatures = groups.setdefault(key, ([], []))
        near = []
        if len(v) and signatures:
            gap = np.abs(np.array(signatures) - sign).max(axis=1, initial=0)
            near = np.flatnonzero(gap <= 1e-6 * (1 + np.abs(sign).max(initial=0))).tolist()
        for at in near:
            if np.array_equal(t, firsts[at][1]):
                firsts[at][2].append((i, v))
                break
        else:
            firsts.append((v, t, [(i, v)]))
            signatures.append(sign)
    # Each object's recognition as a job (mesh, matrix, its base or -1, its welded
    # vertices, and for a copy the map from the base's space to the own mesh's): the own
    # meshes are recognised first, once.
    bases: list[CopyBase] = []
    jobs: list[tuple] = []
    for firsts, _ in groups.values():
        for _, own_t, alike in firsts:
            if len(alike) == 1 and len(meshes[alike[0][0]][2]) == 1:  # one object
                jobs.append((alike[0][0], 0, -1, None, None))
            else:
                _plan_copies(meshes, alike, own_t, bases, jobs, cache)
    for (i, j, *_), found in zip(jobs, _run_jobs(meshes, bases, jobs, cache, share), strict=True):
        out[i][j] = found
    return out  # type: ignore[return-value]


@dataclass
class CopyBase:
    """A mesh its copies are recognised from: in its own space, its fits there."""

    v: np.ndarray
    t: np.ndarray
    topo: object  # mesh.Topology
    fits: OwnFits
    family: tuple  # the kinds its copies can be, by their recognisers (FAMILIES)
    thinnest: float  # check_basic's measure: its thinnest face's area over its extent^2
    spread: VertexSpread  # of the mesh its copies are copies of (this one, or lifted from it)

    @classmethod
    def of(
        cls, v: np.ndarray, t: np.ndarray, topo, found: Recognition, spread: VertexSpread
    ) -> CopyBase:
        mesh = Mesh(v, t, topo, quick=True)
        return cls(
            v,
            t,
            topo,
            OwnFits(mesh, found, RECOGNISERS[type(found.shape)]),
            FAMILIES[type(found.shape)],
            float(mesh.area2.min()) / mesh.size**2,
            spread,
        )


def _plan_copies(meshes, alike, own_t, bases: list, jobs: list, cache) -> None:
    """The jobs of the meshes ``alike`` names (index, welded vertices), of the triangles
    ``own_t`` and the first one's signature: that one recognised in its own space (the
    base of their jobs), or each on its own if it is nothing there."""
    own_v = alike[0][1]
    topo = topology(own_t, len(own_v), cache)
    own = recognise_welded(Mesh(own_v, own_t, topo, quick=True), np.eye(4))
    if own.shape is None:
        # No primitive: nor is it under a similarity (the recognisers' tolerances are
        # relative), so the objects of this very mesh under one are refused with its own
        # reason, once; the others (and the copies) are recognised on their own.
        first = alike[0][0]
        alike_own = similar(np.asarray(meshes[first][2], dtype=np.float64).reshape(-1, 4, 4))[0]
        for i, _ in alike:
            for j in range(len(meshes[i][2])):
                refused = i == first and bool(alike_own[j])
                jobs.append((i, j, REFUSED, None, own) if refused else (i, j, -1, None, None))
        return
    spread = VertexSpread.of(own_v)
    first = other = CopyBase.of(own_v, own_t, topo, own, spread)
    lift = np.eye(4)
    if type(own.shape) is not first.family[0].kind and len(alike) > 1:
        # An affine image (an ellipsoid, say): its copies are recognised from it where it
        # is the exact kind, so that those of that kind share what the fit knows (a
        # sphere's structure). Its own objects keep its own space: their vertices are it.
        lifted = RECOGNISERS[type(own.shape)].as_affine(own.shape)
        to = np.eye(4)
        to[:3, :3], to[:3, 3] = lifted.axes, lifted.origin
        exact_v = affine(np.linalg.inv(to), own_v)
        exact = recognise_welded(Mesh(exact_v, own_t, topo, quick=True), np.eye(4))
        if type(exact.shape) is first.family[0].kind:
            other, lift = CopyBase.of(exact_v, own_t, topo, exact, spread), to
    bases += [first] if other is first else [first, other]
    at_first, at_other = len(bases) - (1 if other is first else 2), len(bases) - 1
    # The maps of the copies from the first (all at once): None for one that is no copy.
    others = [v for _, v in alike[1:]]
    copies = [None] + (affine_copies(spread, np.stack(others)) if others else [])
    for k, (i, v) in enumerate(alike):
        if k == 0:  # the first one's own objects: in its own space
            base, to_base = at_first, np.eye(4)
        elif copies[k] is None:
            base, to_base = -1, None  # not a copy after all: on its own
        else:
            base, to_base = at_other, copies[k][0] @ lift
        jobs += [(i, j, base, v, to_base) for j in range(len(meshes[i][2]))]


def _run_job(meshes, bases, job, cache) -> Recognition:
    """One object's recognition: as a copy of its base where that settles it, else alone.
    A job's ``to_base`` maps its base's space to its own mesh's (``_plan_copies``)."""
    i, j, base, v, to_base = job
    verts, tris, matrices = meshes[i]
    matrix = np.asarray(matrices[j], dtype=np.float64)
    found = None
    if base >= 0:
        found = _as_copy(bases[base], v, matrix, to_base)
    return found if found is not None else recognise_mesh(verts, tris, matrix, cache)


def _run_jobs(meshes, bases, jobs, cache, share: Share | None) -> list[Recognition]:
    """Every job's Recognition, in order: placed where its object's matrix moves its base's
    own fit as a similarity (``_placed_jobs``), the others fitted here or shared out by
    ``share`` (the command line's forked processes, ``farm.pool``), which calls a job by
    its place in the list and, in this process, with the scene's topology cache."""
    out = _placed_jobs(meshes, bases, jobs)
    rest = [q for q, found in enumerate(out) if found is None]

    def run(k: int, here: bool) -> Recognition:
        return _run_job(meshes, bases, jobs[rest[k]], cache if here else {})

    fitted = [run(k, True) for k in range(len(rest))] if share is None else share(run, len(rest))
    for q, found in zip(rest, fitted, strict=True):
        out[q] = found
    return out


def _placed_jobs(meshes, bases, jobs) -> list[Recognition | None]:
    """Per job, its base's own fit placed under the object's matrix (``place.placed``):
    for the objects of a base's own mesh (linked duplicates, instances), all of a base's
    matrices at once; its mesh's own refusal (REFUSED); None for the others."""
    out: list[Recognition | None] = [None] * len(jobs)
    of_base: dict[int, list[int]] = {}
    for q, (_, _, base, v, refusal) in enumerate(jobs):
        if base == REFUSED:
            out[q] = refusal
        elif base >= 0 and v is bases[base].v:
            of_base.setdefault(base, []).append(q)
    for base, qs in of_base.items():
        mesh_of = {jobs[q][0] for q in qs}
        if len(mesh_of) == 1:  # one mesh's matrices (a prototype's instances): as an array
            matrices = np.asarray(meshes[mesh_of.pop()][2])[[jobs[q][1] for q in qs]]
        else:
            matrices = np.stack([np.asarray(meshes[jobs[q][0]][2][jobs[q][1]]) for q in qs])
        for q, found in zip(qs, placed(bases[base].fits.own, bases[base].v, matrices), strict=True):
            out[q] = found
    return out


def _as_copy(
    base: CopyBase, v: np.ndarray, matrix: np.ndarray, to_base: np.ndarray
) -> Recognition | None:
    """The object of matrix ``matrix`` and welded vertices ``v`` (``to_base`` times the
    base's) recognised as a copy of ``base``, or None if that does not settle it."""
    problem, _ = transform_problem(matrix)
    if problem:
        return Recognition(None, problem)
    composed = matrix @ to_base
    _, singular = transform_problem(composed)
    if singular is None:
        return None
    condition = float(singular[0] / singular[-1])
    # check_basic passes as it did for its own mesh: the topology is the same, and a
    # face's area over the squared extent shrinks at most 3 kappa^2 times; only the
    # coordinates could overflow.
    if not (condition <= LINKED_CONDITION and base.thinnest > 3e-12 * condition**2):
        return None
    mapped = affine(composed, base.v)
    world = mapped if v is base.v else affine(matrix, v)
    if not np.isfinite(world).all():
        return None
    # Every point of a face is this near its counterpart on the mapped mesh (barycentric).
    residual = 0.0 if world is mapped else float(norm_rows(world - mapped).max()) * (1 + 1e-9)
    mesh = Mesh(world, base.t, base.topo, quick=True)
    mesh.linked = base.fits
    mesh.mapped = MappedDeviation(composed, float(singular[0]), condition, residual)
    return first_fit(mesh, matrix, base.family)
