"""Triangle meshes as the recognisers see them (numpy; bpy reads the data elsewhere).

A mesh is recognised in world space (its vertices under the object's matrix), by its
topology and geometry, never by its name: each kind's recogniser (``recognise/<kind>.py``)
tries it, using the topology facts and the fitting helpers here. Coincident vertices are welded
first (an Edge Split duplicates them without moving any). Blender stores vertices and
matrices in single precision; the model is exact with respect to that stored data. The
deviation of a mesh from its ideal surface (how far its faces lie inside it, how far its
face normals turn) is measured from the faces themselves: it bounds how much Blender's
ray_cast on the mesh may honestly differ from the analytic answer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..vec import cross_rows, dot_rows, norm_rows

# Blender's own primitives put vertices up to ~1.1e-5 (relative) off the ideal
# surface (ico sphere, 1 subdivision); anything within this counts as on it.
ON_SURFACE = 1e-4
# Unit face normals this close (1 - |cos|) are parallel: one face of a box.
PARALLEL = 1e-6
# A primitive is read only when its mesh's deepest gap is at most this share of its radius.
COARSEST = 0.75


@dataclass(frozen=True)
class Deviation:
    """How far a mesh may lie from its ideal surface, in world units / degrees."""

    surface: float  # deepest gap between a face and the ideal surface (the sagitta)
    outside: float  # farthest a vertex pokes outside the ideal surface (float noise)
    normal_deg: float  # largest angle between a face normal and the ideal normal on it
    altitude: float = np.inf  # the smallest triangle's height: how rounding turns its normal

    def as_dict(self) -> dict:
        return {
            "surface": self.surface,
            "outside": self.outside,
            "normal_deg": self.normal_deg,
            "altitude": self.altitude,
        }

    @classmethod
    def quick(cls, surface: float, outside: float, normal_deg: float, altitude: float) -> Deviation:
        """The same as ``Deviation(...)`` at a third of its cost (a frozen dataclass's
        __init__ sets each field through object.__setattr__): for 10^6 instances."""
        made = object.__new__(cls)
        d = made.__dict__
        d["surface"], d["outside"], d["normal_deg"], d["altitude"] = (
            surface,
            outside,
            normal_deg,
            altitude,
        )
        return made


@dataclass(frozen=True)
class Recognition:
    """A recognised primitive in world space, or the reason there is none."""

    shape: object | None  # a kinds.Kind
    reason: str | None = None
    deviation: Deviation | None = None
    detail: dict | None = None

    @classmethod
    def quick(cls, shape, reason, deviation, detail) -> Recognition:
        """The same as ``Recognition(...)``, quicker (see ``Deviation.quick``)."""
        made = object.__new__(cls)
        d = made.__dict__
        d["shape"], d["reason"], d["deviation"], d["detail"] = shape, reason, deviation, detail
        return made


class NotPrimitive(Exception):
    """The mesh is not the primitive being tried; the message says why."""


class Unlikely(NotPrimitive):
    """Rejected by a quick test that the fit's own checks imply (its topology, how many
    levels its vertices lie on): the recogniser reruns the full fit when it needs the
    reason, which is the full fit's."""


# Weights of a vertex's sort key for spotting coincident vertices (any irrational-ish
# numbers: equal rows give equal keys, so keys all distinct prove the rows distinct).
WELD_KEY = (1.0, 0.7548776662466927, 0.5698402909980532)


def weld(verts: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices at the same place made one (an Edge Split moves none, it duplicates them),
    and the triangles renumbered; unused vertices kept (check_basic names them)."""
    v = np.ascontiguousarray(verts, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if not len(v):
        return v, t
    if np.isfinite(v).all():  # the common case first: a sort shows no two rows alike
        a, b, c = WELD_KEY
        key = np.sort(v[:, 0] * a + v[:, 1] * b + v[:, 2] * c)  # elementwise: exact per row
        if not (key[1:] == key[:-1]).any():
            return v, t
    rows = np.ascontiguousarray(v + 0.0).view(np.dtype((np.void, 24))).ravel()  # -0 is 0
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    if len(first) == len(v):
        return v, t
    return v[first], inverse.reshape(-1)[t]


class Topology:
    """The facts of a triangle list alone (no coordinates): one per distinct list, shared
    by every mesh that has it (linked duplicates, the same primitive built many times)."""

    def __init__(self, tris: np.ndarray, vertex_count: int):
        self.t = tris
        self.nv = nv = vertex_count
        edges = np.sort(tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        key = edges[:, 0] * nv + edges[:, 1]
        self.edge_key, self.edge_inverse, self.edge_faces = np.unique(
            key, return_inverse=True, return_counts=True
        )
        self.euler = nv - len(self.edge_key) + len(tris)
        self.closed = bool(np.all(self.edge_faces == 2)) and self.euler == 2
        self.boundary_edges = int(np.sum(self.edge_faces == 1))

    @cached_property
    def all_used(self) -> bool:
        """Whether every vertex belongs to a face."""
        return len(np.unique(self.t)) == self.nv

    @cached_property
    def fans(self) -> np.ndarray:
        """How many triangles meet at each vertex."""
        return np.bincount(self.t.ravel(), minlength=self.nv)

    @cached_property
    def most_fanned(self) -> np.ndarray:
        """The vertices by how many triangles meet at each, most first (stably)."""
        return np.argsort(-self.fans, kind="stable")

    @cached_property
    def neighbours(self) -> np.ndarray:
        """How many edges meet at each vertex."""
        nv = self.nv
        return np.bincount(np.r_[self.edge_key // nv, self.edge_key % nv], minlength=nv)

    @cached_property
    def edge_face_pairs(self) -> np.ndarray:
        """The two triangles (E, 2) of every interior edge."""
        face_of = np.repeat(np.arange(len(self.t)), 3)
        order = np.argsort(self.edge_inverse, kind="stable")
        inv = self.edge_inverse[order]
        pair = np.flatnonzero(inv[1:] == inv[:-1])
        return np.stack([face_of[order][pair], face_of[order][pair + 1]], axis=1)

    @cached_property
    def boundary_loops(self) -> tuple[np.ndarray, ...]:
        """The vertices of each closed loop of boundary edges (edges of one face)."""
        boundary = self.edge_key[self.edge_faces == 1]
        nv = self.nv
        nxt: dict[int, list[int]] = {}
        for a, b in zip((boundary // nv).tolist(), (boundary % nv).tolist(), strict=True):
            nxt.setdefault(a, []).append(b)
            nxt.setdefault(b, []).append(a)
        loops, seen = [], set()
        for start in nxt:
            if start in seen:
                continue
            loop, stack = [], [start]
            while stack:
                x = stack.pop()
                if x in seen:
                    continue
                seen.add(x)
                loop.append(x)
                stack.extend(nxt[x])
            loops.append(np.array(loop))
        return tuple(loops)


def extent(v: np.ndarray) -> float:
    """The largest extent of points along the coordinate axes (0 for none)."""
    if not len(v):
        return 0.0
    # Column by column: a reduction along the long axis of (n, 3) costs five times more.
    return float(max(v[:, i].max() - v[:, i].min() for i in range(3)))


def topology(tris: np.ndarray, vertex_count: int, cache: dict | None = None) -> Topology:
    """The Topology of a triangle list, from ``cache`` (a dict the caller keeps for one
    scene) when it has seen the same list before."""
    if cache is None:
        return Topology(tris, vertex_count)
    key = (vertex_count, tris.tobytes())
    found = cache.get(key)
    if found is None:
        found = cache[key] = Topology(tris, vertex_count)
    return found


class Mesh:
    """Triangle mesh arrays (world space) and the topology facts the recognisers share."""

    def __init__(
        self, verts: np.ndarray, tris: np.ndarray, topo: Topology | None = None, quick: bool = False
    ):
        self.quick = quick  # whether the fits may reject it by their quick tests (Unlikely)
        # A linked duplicate's: its own mesh's fits (linked.OwnFits) and the object's map
        # of its deviation (linked.MappedDeviation).
        self.linked = None
        self.mapped = None
        self.v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
        self.t = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
        self.topology = topo if topo is not None else Topology(self.t, len(self.v))
        self.size = extent(self.v)
        self.tol = ON_SURFACE * self.size

    @cached_property
    def _faces(self) -> tuple[np.ndarray, np.ndarray]:
        tri = np.take(self.v, self.t, axis=0)  # (np.take: a fifth of v[t]'s cost)
        a = tri[:, 0]
        cross = cross_rows(tri[:, 1] - a, tri[:, 2] - a)
        area2 = norm_rows(cross)
        return area2, cross / np.where(area2 == 0, 1, area2)[:, None]

    @property
    def area2(self) -> np.ndarray:
        """Twice the triangles' areas (worked when first asked, with the normals)."""
        return self._faces[0]

    @property
    def normal(self) -> np.ndarray:
        """The triangles' unit normals (by the right-hand rule)."""
        return self._faces[1]

    @cached_property
    def altitude(self) -> float:
        """The smallest triangle's smallest height (twice its area over its longest edge):
        how far single-precision vertices may turn a face's normal."""
        tri = np.take(self.v, self.t, axis=0)
        edges = (tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2])
        longest = np.sqrt(np.maximum.reduce([dot_rows(e, e) for e in edges]))
        heights = self.area2 / np.where(longest > 0, longest, 1)
        return float(heights.min()) if len(heights) else np.inf

    def known(self, recogniser: type) -> Recognition | None:
        """For a linked duplicate's mesh, its own mesh's fit by ``recogniser`` (None
        otherwise, or if it is none there): what that fit checked in the kind's canonical
        frame, the same for every affine image, need not be checked again."""
        return self.linked.found(recogniser) if self.linked is not None else None

    def moved(self, verts: np.ndarray) -> Mesh:
        """The same triangles on other coordinates (a canonical frame's)."""
        return Mesh(verts, self.t, self.topology, self.quick)  # not mapped: another frame

    @property
    def edge_key(self) -> np.ndarray:
        return self.topology.edge_key

    @property
    def edge_faces(self) -> np.ndarray:
        return self.topology.edge_faces

    @property
    def euler(self) -> int:
        return self.topology.euler

    def check_basic(self) -> None:
        if len(self.v) < 4 or len(self.t) < 2:
            raise NotPrimitive(
                f"has too few vertices or faces ({len(self.v)} vertices, {len(self.t)} triangles)"
            )
        if not np.all(np.isfinite(self.v)):
            raise NotPrimitive("has non-finite vertex coordinates")
        if not self.topology.all_used:
            raise NotPrimitive("has vertices that belong to no face")
        if self.size == 0 or np.any(self.area2 <= 1e-12 * self.size**2):
            raise NotPrimitive("has degenerate (zero-area) faces")
        if self.edge_faces.max() > 2:
            raise NotPrimitive("is not manifold (an edge has more than two faces)")

    def check_closed(self) -> None:
        if not self.topology.closed:
            raise NotPrimitive("is not a closed surface of genus 0")

    def edge_face_pairs(self) -> np.ndarray:
        """The two triangles (E, 2) of every interior edge."""
        return self.topology.edge_face_pairs

    def boundary_loops(self) -> tuple[np.ndarray, ...]:
        """The vertices of each closed loop of boundary edges (edges of one face)."""
        return self.topology.boundary_loops

    def neighbours(self) -> np.ndarray:
        """How many edges meet at each vertex."""
        return self.topology.neighbours


def affine(matrix: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ matrix[:3, :3].T + matrix[:3, 3]


def circle_fit(xy: np.ndarray) -> np.ndarray:
    """Centre of the least-squares circle through 2-D points (algebraic: |p|^2 = 2 c.p + k).

    Points on concentric regular polygons (a cylinder's rims and its caps' inner rings)
    give their common centre exactly."""
    a = np.concatenate([2 * xy, np.ones((len(xy), 1))], axis=1)
    b = xy[:, 0] * xy[:, 0] + xy[:, 1] * xy[:, 1]
    return np.linalg.lstsq(a, b, rcond=None)[0][:2]


def level_counts(z: np.ndarray, tol: float) -> np.ndarray:
    """How many distinct values (within tol, as ``levels`` finds them) each column of z has."""
    return 1 + np.sum(np.diff(np.sort(z, axis=0), axis=0) > tol, axis=0)


def level_sizes(z: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """For each column of z (V, C): how many levels (as ``levels`` finds them) it has, and
    how many values the smallest of them holds."""
    brk = np.diff(np.sort(z, axis=0), axis=0) > tol  # (V - 1, C)
    edge = np.ones((1, brk.shape[1]), bool)
    col, row = np.nonzero(np.concatenate([edge, brk, edge]).T)  # by column, then row
    runs = np.diff(row)  # within a column: the levels' sizes; across columns: negative
    first = np.r_[0, np.flatnonzero(np.diff(col)) + 1]  # each column's first mark
    sizes = np.where(runs > 0, runs, len(z) + 1)
    return np.diff(np.r_[first, len(col)]) - 1, np.minimum.reduceat(sizes, first)


def levels(z: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values of z (within tol, sorted) and each entry's level index."""
    order = np.argsort(z, kind="stable")
    zs = z[order]
    starts = np.empty(len(z), bool)
    starts[:1] = True
    np.greater(zs[1:] - zs[:-1], tol, out=starts[1:])
    level = np.empty(len(z), np.int64)
    level[order] = np.cumsum(starts) - 1
    return zs[starts], level


def same_angles_rows(a: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """For each row of sorted angles (R, len(a)), whether it holds a's angles on the circle
    (a vertex may sit at -pi in one, +pi in the other)."""
    ok = np.zeros(len(rows), bool)
    if not rows.size:
        return ok | (rows.shape[1] == 0)
    # Each row as it is, and rolled by one either way (np.roll's result, by slices).
    for row in (
        rows,
        np.concatenate([rows[:, -1:], rows[:, :-1]], axis=1),
        np.concatenate([rows[:, 1:], rows[:, :1]], axis=1),
    ):
        d = row - a
        # The difference wrapped to (-pi, pi]: np.angle(np.exp(1j * d)), the same bits.
        ok |= np.abs(np.arctan2(np.sin(d), np.cos(d))).max(axis=1) <= ON_SURFACE
    return ok


def ring_angles(rel: np.ndarray, level: np.ndarray, count: int) -> np.ndarray | None:
    """(count, n) the sorted angles about 0 of the 2-D points rel on each of ``count``
    levels (as np.sort of each level's angles), or None unless every level has n of them."""
    per = np.bincount(level, minlength=count)
    if not len(per) or per.min() != per.max():
        return None
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    order = np.lexsort((ang, level))
    return ang[order].reshape(count, -1)


def conic_fit(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The ellipse through 2-D points (least squares): its centre and Q with
    (p - c)^T Q (p - c) = 1 on it, or None when the points are on no ellipse."""
    centre0 = xy.mean(axis=0)
    scale = np.abs(xy - centre0).max() or 1.0
    p = (xy - centre0) / scale
    x, y = p.T
    a = np.stack([x * x, x * y, y * y, x, y], axis=1)
    try:
        sol, *_ = np.linalg.lstsq(a, np.ones(len(p)), rcond=None)
    except np.linalg.LinAlgError:
        return None
    qa, qb, qc, qd, qe = sol
    m = np.array([[qa, qb / 2], [qb / 2, qc]])
    if np.linalg.det(m) <= 0 or qa <= 0:
        return None
    c = np.linalg.solve(2 * m, [-qd, -qe])  # the centre: gradient zero
    k = 1 + c @ m @ c
    if k <= 0:
        return None
    q = m / k / scale**2
    return centre0 + c * scale, q


def principal_axes(q: np.ndarray) -> np.ndarray:
    """An ellipse's semi-axis vectors (its principal axes, scaled) as rows (2, 2), from its
    ``q`` (2, 2)."""
    vals, vecs = np.linalg.eigh(q)
    return (vecs / np.sqrt(vals)).T


def regular_polygon(angles: np.ndarray) -> bool:
    """Sorted angles (of >= 3 points about a centre) equally spaced around the circle."""
    n = len(angles)
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    return n >= 3 and bool(np.abs(gaps - 2 * np.pi / n).max() <= ON_SURFACE)


def plane_normal(points: np.ndarray) -> np.ndarray:
    """The unit normal (3,) of the least-squares plane through ``points`` (n, 3)."""
    return np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][-1]


def flat_mesh(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plane of a flat, open, disc-like mesh: a point on it (3,), its unit normal (3,),
    and the in-plane basis (2, 3); NotPrimitive if it is not one flat sheet."""
    centre = mesh.v.mean(axis=0)
    _, sv, vt = np.linalg.svd(mesh.v - centre, full_matrices=False)
    n = vt[2]
    if np.abs((mesh.v - centre) @ n).max() > mesh.tol:
        raise NotPrimitive("is not flat")
    if np.any(mesh.edge_faces > 2) or mesh.euler != 1 or len(mesh.boundary_loops()) != 1:
        raise NotPrimitive("is not one flat sheet with one outline")
    return centre, n, vt[:2]


# A fitted ellipse this round (relatively: its semi-axes' lengths, their cosine with each
# other and with the axis it is square to) is a circle's, rounded apart by single-precision
# vertices: a few 1e-7 of the coordinates, which for a small object away from the origin
# is up to 1e-6 of its size or more. A tenth of ON_SURFACE, the fits' own tolerance.
ROUND = 1e-5


def rounded_section(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> tuple:
    """A fitted ellipse's semi-axis vectors ``a``, ``b`` (3,) made a circle's when they are
    one to within ROUND, square to ``axis`` (3,) (a cone's height, a disc's normal): of
    their mean length, ``a``'s direction less its part along the axis, and ``b`` turned
    square to both. Otherwise as they are."""
    ra, rb = math.sqrt(float(a @ a)), math.sqrt(float(b @ b))
    h = axis / math.sqrt(float(axis @ axis))
    r = (ra + rb) / 2
    if not (
        abs(ra - rb) <= ROUND * r
        and abs(a @ b) <= ROUND * ra * rb
        and max(abs(a @ h) / ra, abs(b @ h) / rb) <= ROUND
    ):
        return a, b
    e1 = a - (a @ h) * h
    e1 = e1 / math.sqrt(float(e1 @ e1))
    e2 = np.cross(h, e1)
    return r * e1, (r if e2 @ b >= 0 else -r) * e2
