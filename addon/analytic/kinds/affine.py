"""Kinds that are affine images of a canonical shape: intersect in the shape's own frame.

A primitive x = origin + A s of a canonical shape (the unit sphere, the unit cylinder, a
unit cone, the unit square, the unit disc) intersects a ray by mapping the ray by A^-1
(t is the same in both spaces: an affine map keeps the ray parameter), solving there,
mapping the point back and the normal by the inverse transpose (pbrt's way: no shape
code handles arbitrary axes, and the closest-approach numerics stay the canonical
shape's). Distances to the surface come from the canonical ones to first order (the
canonical distance over the length of the pulled-back gradient): exact for flat parts,
and accurate for the near-surface points the comparison measures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np

from ..recognise.mesh import COARSEST, Deviation, Mesh, NotPrimitive, Recognition
from ..vec import angle_deg, apply, cross_rows, dot_rows, norm_rows, to_canonical, unit, unit_rows
from .base import Kind, MeshArrays, parallelepiped, transform, vec


@dataclass(frozen=True)
class AffineKind(Kind):
    """A canonical shape under the map s -> origin + A s (A's columns: the shape's axes)."""

    name: str
    origin: np.ndarray
    axes: np.ndarray  # (3, 3): columns are the images of the canonical x, y, z
    _inv: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", vec(self.origin, "origin"))
        a = np.asarray(self.axes, dtype=np.float64).reshape(3, 3)
        object.__setattr__(self, "axes", a)
        try:
            inv = np.linalg.inv(a)
        except np.linalg.LinAlgError:  # numpy's "Singular matrix" names nothing
            raise ValueError("its axes span no volume (they are degenerate)") from None
        object.__setattr__(self, "_inv", inv)

    @property
    def inv(self) -> np.ndarray:
        return self._inv

    # The canonical shape: subclasses give these.
    CANONICAL_CORNERS: ClassVar[np.ndarray]  # (8, 3) a box around the canonical solid

    @staticmethod
    def canonical_t(p: dict, o, d):
        raise NotImplementedError

    # Per part code: whether its canonical normal depends on the point (a curved part) or
    # is one vector (a flat one).
    LINEAR_PARTS: ClassVar[tuple[bool, ...]]

    def normal_forms(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per part code, the canonical outward normal as an affine function of the
        canonical point s: n = D s + e, (D, e) (unnormalised)."""
        raise NotImplementedError

    def canonical_parts(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, k) canonical distances of canonical points to each part, (n, k, 3) normals."""
        raise NotImplementedError

    def canonical_contains(self, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    @property
    def singular_normals(self) -> bool:
        """Whether its surface has a point without a normal (a pointed cone's apex):
        there the ideal normal of a mesh vertex is rounding, not geometry."""
        return False

    @classmethod
    def symmetry(cls, n: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The symmetry s -> R s + r0 of the canonical shape nearest to the linear map n
        (nearly one), as (R, r0); None if there is none near."""
        return None

    def gap_bounds(self, tri: np.ndarray, part: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per face (tri: (T, 3, 3) canonical vertices) upper bounds, over the whole
        triangle, of its canonical distance to its part (``canonical_parts``' column
        ``part``) and of that part's stretch (1 / |inv^T n|, n its canonical unit normal):
        what ``affine_deviation`` needs to skip faces. inf where there is none."""
        return np.full(len(tri), np.inf), np.full(len(tri), np.inf)

    def extra(self) -> dict:
        """Kind-specific packed parameters (per object scalars)."""
        return {}

    # -- bounds
    def corners(self) -> np.ndarray:
        return self.origin + self.CANONICAL_CORNERS @ self.axes.T

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        if bounds == "exercise":  # the exercise has no formula: min/max over a box around it
            return super().extent(axis, bounds)
        return self.tight_extent(axis)

    def tight_extent(self, axis) -> tuple[float, float]:
        return super().extent(axis, "tight")

    # -- intersection
    def world_normal_forms(self) -> tuple[np.ndarray, np.ndarray]:
        """The normal forms mapped to the world: n ~ K (x - origin) + k with K = inv^T D inv
        and k = inv^T e per part: (3, 3, parts) and (3, parts)."""
        forms = self.normal_forms()
        inv = self.inv
        k_mat = np.stack([inv.T @ d @ inv for d, _ in forms], axis=-1)
        k_vec = np.stack([inv.T @ e for _, e in forms], axis=-1)
        return k_mat, k_vec

    @classmethod
    def pack(cls, shapes) -> dict:
        forms = [s.world_normal_forms() for s in shapes]
        p = {
            "origin": np.array([s.origin for s in shapes]).T.reshape(3, -1),
            "inv": np.stack([s.inv for s in shapes], axis=-1),
            "K": np.stack([f[0] for f in forms], axis=-1),
            "k": np.stack([f[1] for f in forms], axis=-1),
        }
        for key in shapes[0].extra():
            p[key] = np.array([s.extra()[key] for s in shapes])
        return p

    @classmethod
    def hit(cls, p, o, d):
        oc, dc = to_canonical(p["inv"], p["origin"], o, d)
        return cls.canonical_t(p, oc, dc)

    @classmethod
    def surface(cls, p, x, part, out=None):
        """The hit point o + t d as it is (within an ulp or so of the surface: mapping it
        to the canonical shape and back would round as much) and the normal there: the
        canonical normal of the part hit, an affine function of the point, mapped by the
        inverse transpose once per object (``world_normal_forms``)."""
        rel = x - p["origin"]
        n = None
        for code, curved in enumerate(cls.LINEAR_PARTS):
            k_vec = p["k"][:, code]
            value = apply(p["K"][:, :, code], rel) + k_vec if curved else k_vec
            if n is None:
                n = np.array(np.broadcast_to(value, rel.shape))
            else:
                np.copyto(n, value, where=part == code)
        if out is not None and out is not x:
            out[...] = x
            x = out
        zero = ~n.any(axis=0)
        if zero.any():  # rounded onto the centre or the axis (from 2^53 sizes away): any normal
            n[:, zero] = np.array([[1.0], [0.0], [0.0]])
        return x, unit(n)

    # -- comparison
    def canonical(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.origin) @ self.inv.T

    def surface_parts(self, points):
        dist, normals = self.canonical_parts(self.canonical(points))
        world = normals @ self.inv  # the inverse transpose: (n, k, 3) rows
        g = norm_rows(world)  # np.linalg.norm's bits, a third of its time
        with np.errstate(divide="ignore", invalid="ignore"):
            return dist / g, unit_rows(world.reshape(-1, 3)).reshape(world.shape)

    def contains(self, points):
        return self.canonical_contains(self.canonical(points))

    def box_mesh(self) -> MeshArrays:
        """A plain mesh of the box around it (for shapes without a mesh of their own)."""
        return MeshArrays(
            parallelepiped(np.zeros(3), np.eye(3)), [], transform(self.axes, self.origin), {}
        )


def semi_axes_in(vectors: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The 2-D image in the (u, v) plane of an ellipse's or ellipsoid's semi-axis vectors
    (rows): (k, 2)."""
    return np.stack([vectors @ u, vectors @ v], axis=1)


def image_ellipse_of(centre: np.ndarray, vectors: np.ndarray, u, v, grow: float = 0.0):
    """(centre, Q) of the projection onto (u, v) of {centre + vectors^T s : |s| <= 1}, grown
    by ``grow``; None when the projection is flat (seen edge-on)."""
    b = semi_axes_in(vectors, u, v)  # (k, 2)
    top = float(np.abs(b).max())
    # Semi-axes beyond 1e60 or below 1e-60 (the README's range reaches 1e+-100) are scaled
    # to 1 first: the determinant is their fourth power, which would over- or underflow.
    scale = top if top > 0 and not 1e-60 < top < 1e60 else 1.0
    spread = (b / scale).T @ (b / scale)  # (2, 2): the projected shape matrix
    if np.linalg.det(spread) <= 1e-24 * np.trace(spread) ** 2:
        return None
    if grow > 0:  # a hair larger along both principal axes: conservative
        vals, vecs = np.linalg.eigh(spread)
        spread = (vecs * (np.sqrt(vals) + grow / scale) ** 2) @ vecs.T
    c = np.array([centre @ u, centre @ v])
    return c, np.linalg.inv(spread) / (scale * scale)


# How far towards its face's centroid a vertex is taken for its exact normal.
VERTEX_NUDGE = 1e-7
# Barycentric weights of a grid of points over a triangle, 11 to a side (its vertices too).
BARYCENTRIC = np.array([(a, b, 10 - a - b) for a in range(11) for b in range(11 - a)]) / 10
# Faces whose grid is worked first: enough that the best of them is close to the largest
# gap, so that the upper bounds of the rest rule most of them out.
FIRST_FACES = 16


def affine_deviation(mesh: Mesh, shape: AffineKind, within: float = 1e-9) -> Deviation:
    """The mesh's deviation from an affine primitive, each face against the surface part
    it belongs to (the nearest to its centroid: a cap face against its cap, a side face
    against the side), so that near a rim the other part cannot hide a gap: the largest
    distance over a grid of points on each face (bounded as in ``face_gaps``), vertex
    rounding, and its normal against the part's normals at its vertices.

    The grid is worked only on the faces that can hold the largest gap: those whose upper
    bound (``AffineKind.gap_bounds``, from their vertices) reaches the largest gap found
    on the faces of the highest bounds (branch and bound: the same maximum). A linked
    duplicate's mesh (``mesh.mapped``) takes its own mesh's mapped instead, where that
    bound holds (``MappedDeviation``). Points within ``within`` of its size from the
    solid count as in it (its boundary: a cap's rim edge)."""
    radius = shape.bounding_sphere()[1]
    if mesh.mapped is not None:
        bound = mesh.mapped.bound(mesh, shape)
        if bound is not None and bound.surface <= COARSEST * radius:
            far = mesh.mapped.residual
            if not far and bound.normal_deg < 90:
                return bound
            # An affine copy: its vertices within ``far`` of the mapped mesh the bound is
            # of, so every point of its faces is (a gap or a poke grows by at most that);
            # the normals, which that does not bound, are its own, each face against the
            # part it has in its own mesh (the bound holds only if they keep their parts).
            # So are they where the map gives no bound (90: a pointed cone's apex).
            part = mesh.linked.parts(type(shape))
            return Deviation(
                bound.surface + far,
                bound.outside + far,
                normal_spread(mesh, shape, mesh.v[mesh.t], part),
            )
    tri = mesh.v[mesh.t]  # (T, 3, 3)
    count = len(tri)
    part = shape.surface_parts(tri.mean(axis=1))[0].argmin(axis=1)
    canon_tri = shape.canonical(tri.reshape(-1, 3)).reshape(count, 3, 3)
    a_up, s_up = shape.gap_bounds(canon_tri, part)
    # A hair above: the grid's points are mapped from the world one by one (rounding).
    upper = np.nan_to_num((a_up + 1e-12) * s_up * (1 + 1e-9), nan=np.inf)
    order = np.argsort(-upper, kind="stable")
    first = order[:FIRST_FACES]
    # Near the solid: within ``within`` of its size, or off its boundary by the rounding of
    # Blender's single-precision vertices (a rim chord's gap to the side was lost so).
    centre = float(np.abs(shape.bounding_sphere()[0]).max())
    near = max(within * radius, 2.0**-20 * (radius + centre))
    sagitta = float(face_gaps(shape, tri[first], part[first], near).max())
    rest = order[FIRST_FACES:][upper[order[FIRST_FACES:]] >= sagitta]
    if len(rest):
        sagitta = max(sagitta, float(face_gaps(shape, tri[rest], part[rest], near).max()))
    spread = normal_spread(mesh, shape, tri, part)
    outside = ~shape.contains(mesh.v) if shape.closed else np.ones(len(mesh.v), bool)
    poke = float(np.where(outside, shape.surface_parts(mesh.v)[0].min(axis=1), 0).max())
    if sagitta > COARSEST * radius:
        raise NotPrimitive("too coarse to stand for its primitive")
    return Deviation(sagitta, poke, spread)


def normal_spread(mesh: Mesh, shape: AffineKind, tri: np.ndarray, part: np.ndarray) -> float:
    """The largest angle (degrees) between a face's normal and the exact normals of its
    part (``part``, per face of ``tri``, the mesh's (T, 3, 3) vertices) at its vertices:
    the normal forms the hits' normals come from (``world_normal_forms``).

    The exact normals are taken a hair inside the face, so that where the surface has no
    normal (a cone's apex) the face's own limit counts, not an arbitrary direction."""
    count = len(tri)
    toward = tri + VERTEX_NUDGE * (tri.mean(axis=1, keepdims=True) - tri)
    rel = toward.reshape(-1, 3) - shape.origin
    code = np.repeat(part, 3)
    k_mat, k_vec = shape.world_normal_forms()
    ideal = np.empty_like(rel)
    for c, curved in enumerate(type(shape).LINEAR_PARTS):
        at = code == c
        if at.any():
            ideal[at] = rel[at] @ k_mat[:, :, c].T + k_vec[:, c] if curved else k_vec[:, c]
    # One scale for all: the ratio of two normals' lengths is at most the shape's
    # condition squared, so that no square below under- or overflows.
    ideal = (ideal / np.abs(ideal).max()).reshape(count, 3, 3)  # (T, 3 vertices, 3)
    face_n = mesh.normal[:, None, :]
    # The angle to the face's normal or its opposite, whichever is nearer (atan2: exact
    # near 0, and 90 where they are perpendicular).
    worst = np.arctan2(norm_rows(cross_rows(face_n, ideal)), np.abs(dot_rows(face_n, ideal))).max()
    return float(np.degrees(worst))


def face_deviation(
    inv: np.ndarray, gap: np.ndarray, face_n: np.ndarray, vertex_n: np.ndarray
) -> tuple[float, float]:
    """The world deviation (gap, normal spread in degrees) of a mesh of an affine kind
    from its faces in canonical space, as ``affine_deviation`` measures it: each face's
    canonical gap (F,) times the largest stretch at its vertices, and the angle between
    its normal (F, 3) and the exact normals at its vertices (F, k, 3), all mapped to the
    world by the inverse transpose (``inv`` the inverse of the shape's axes)."""
    world_v = vertex_n @ inv  # rows: the inverse transpose of each normal
    stretch = 1 / np.linalg.norm(world_v, axis=-1)
    worst_gap = float((gap * stretch.max(axis=1)).max())
    face_w = unit_rows(face_n @ inv)
    spread = float(angle_deg(face_w[:, None, :], unit_rows(world_v)).max())
    return worst_gap, spread


def part_ambiguity(mesh: Mesh, shape: AffineKind) -> float:
    """How firmly the mesh's faces keep the parts affine_deviation gives them: the
    smallest ratio, over the faces, of their centroid's distance to its second nearest
    part to that to its nearest (inf for a shape of one part)."""
    dist = shape.surface_parts(mesh.v[mesh.t].mean(axis=1))[0]
    if dist.shape[1] < 2:
        return np.inf
    near = np.sort(dist, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(
            near[:, 0] > 0, near[:, 1] / near[:, 0], np.where(near[:, 1] > 0, np.inf, 1.0)
        )
    return float(ratio.min())


class OwnFits:
    """A mesh that objects share, in its own space, and its own fit as each kind that a
    duplicate's fit asks about (worked once, when first asked): what a kind's fit checks
    in its canonical frame (the same for every affine image) the duplicates need not
    check again, and their deviations are its own mapped (``MappedDeviation``)."""

    def __init__(self, mesh: Mesh, own: Recognition):
        self.mesh = mesh
        self.own = own  # its verdict in its own space
        self._found: dict = {type(own.shape): own}  # kind -> Recognition (or None): those known
        self._loose: dict = {}
        self._singular: dict = {}
        self._ambiguity: dict = {}
        self._parts: dict = {}

    @cached_property
    def affine_axes(self) -> np.ndarray:
        """Its own verdict's axes as the affine kind of its family (``Kind.as_affine``)."""
        return self.own.shape.as_affine().axes

    def found(self, kind: type) -> Recognition | None:
        """The mesh fitted as ``kind`` in its own space, or None if it is none."""
        if kind not in self._found:
            got = None
            try:
                got = kind.fit(self.mesh, np.eye(4))
            except (NotPrimitive, np.linalg.LinAlgError, ValueError):
                pass
            self._found[kind] = got
        return self._found[kind]

    def deviation(self, kind: type) -> Deviation:
        """The own fit's deviation with the points within 1e-4 of its size from the solid
        counted as in it: a point a shift of the fit could bring inside is in."""
        if kind not in self._loose:
            self._loose[kind] = affine_deviation(self.mesh, self.found(kind).shape, 1e-4)
        return self._loose[kind]

    def singular(self, kind: type) -> np.ndarray:
        """The singular values of the own fit's axes (as ``kind``, an affine kind)."""
        if kind not in self._singular:
            self._singular[kind] = np.linalg.svd(self.found(kind).shape.axes, compute_uv=False)
        return self._singular[kind]

    def parts(self, kind: type) -> np.ndarray:
        """Per face, the part of the own fit as ``kind`` (an affine kind that fits) its
        centroid is nearest, as affine_deviation gives them."""
        if kind not in self._parts:
            shape, mesh = self.found(kind).shape, self.mesh
            self._parts[kind] = shape.surface_parts(mesh.v[mesh.t].mean(axis=1))[0].argmin(axis=1)
        return self._parts[kind]

    def ambiguity(self, kind: type) -> float:
        """part_ambiguity of the own fit as ``kind`` (an affine kind that fits)."""
        if kind not in self._ambiguity:
            self._ambiguity[kind] = part_ambiguity(self.mesh, self.found(kind).shape)
        return self._ambiguity[kind]


@dataclass(frozen=True)
class MappedDeviation:
    """A linked duplicate's deviation bounded from its own mesh's under the object's map
    x -> L x + t: its own fit of the same kind (``mesh.linked``) and that fit's deviation.

    Were the world fit the own fit mapped, each face keeps its part when no face's
    centroid is within kappa (L's condition number) of being nearer another part (a
    world distance is the canonical one times a stretch that changes by a factor between
    L's smallest and largest singular values), a face's gap and a vertex's distance grow
    at most by L's largest singular value, and the angle theta between a face's normal
    and the surface's, both mapped by L^-T, to at most 2 atan(kappa tan(theta / 2)) (90
    where the surface has a point without a normal, ``singular_normals``). The
    world fit and the mapped own one are fits of the same points, apart by rounding and
    by which faces' normals chose their axes: how far apart is measured (``apart``) and
    added, and the own deviation counts the points near its solid as in it (a shift of
    the fit can bring a point on a cap's rim inside); two fits further apart than 1e-5
    give no bound (None)."""

    matrix: np.ndarray  # 4x4
    stretch: float  # L's largest singular value
    condition: float  # kappa
    # An affine copy's (``recognise_alike``): the farthest its vertices are from its own
    # mesh's mapped, in world units (0 for a linked duplicate: they are those).
    residual: float = 0.0
    _fitted: dict = field(default_factory=dict, repr=False, compare=False)  # shape -> apart

    def apart(self, own: AffineKind, kind: type, origin: np.ndarray, inv: np.ndarray) -> float:
        """How far a world fit of ``kind`` (its origin and inverse axes) is from the own fit
        ``own`` mapped: the largest distance, in the world fit's canonical frame, between
        where the two put a corner of the canonical box (up to the symmetry of the
        canonical shape nearest); inf if none is near. Two fits of the same structure
        (the same end plane, the same rings) are apart by rounding and by which faces'
        normals chose their axes."""
        return self.apart_and_skew(own, kind, origin, inv)[0]

    def apart_and_skew(
        self, own: AffineKind, kind: type, origin: np.ndarray, inv: np.ndarray
    ) -> tuple[float, float]:
        """apart, and how far the map between the two canonical frames is from that
        symmetry (inf, inf if none is near)."""
        lin = self.matrix[:3, :3]
        n = inv @ lin @ own.axes  # own canonical -> world canonical
        n0 = inv @ (lin @ own.origin + self.matrix[:3, 3] - origin)
        symmetry = kind.symmetry(n)
        if symmetry is None:
            return np.inf, np.inf
        r, r0 = symmetry
        apart = float(norm_rows(kind.CANONICAL_CORNERS @ (n - r).T + (n0 - r0)).max())
        return apart, float(np.abs(n - r).max())

    def fitted(self, mesh: Mesh, shape: AffineKind) -> tuple[Recognition | None, float, float]:
        """The own fit of the world fit's kind, and apart_and_skew of the two (the own fit
        None, if its mesh is none of that kind; worked once a world fit)."""
        seen = self._fitted.get(id(shape))
        if seen is None or seen[0] is not shape:
            found = mesh.known(type(shape))
            far = (
                (np.inf, np.inf)
                if found is None
                else self.apart_and_skew(found.shape, type(shape), shape.origin, shape.inv)
            )
            seen = self._fitted[id(shape)] = (shape, found, *far)
        return seen[1:]

    def same_fit(self, mesh: Mesh, shape: AffineKind) -> Recognition | None:
        """The own fit of the world fit's kind when the two are the same fit mapped
        (``apart``, to 1e-5): its checks in the canonical frame hold for the world fit."""
        found, apart, _ = self.fitted(mesh, shape)
        return found if apart <= 1e-5 else None

    def bound(self, mesh: Mesh, shape: AffineKind) -> Deviation | None:
        found, apart, skew = self.fitted(mesh, shape)
        if not apart <= 1e-5:  # not the same fit mapped (or no own fit)
            return None
        if not self.condition * (1 + 1e-6) < mesh.linked.ambiguity(type(shape)):
            return None
        try:
            dev = mesh.linked.deviation(type(shape))
        except NotPrimitive:  # too coarse, counted so
            return None
        sv = mesh.linked.singular(type(shape))
        # First order in the difference, generously: the stretch at a point, the normals.
        drift = 10 * float(sv[0] / sv[-1]) * (apart + skew)
        shift = 4 * apart * self.stretch * float(sv[0])  # world units
        grow = self.stretch * (1 + 1e-6 + drift)
        half = np.radians(dev.normal_deg) / 2
        # A face's normal is turned towards the surface's: they are at most 90 apart.
        turn = 90.0
        if half < np.pi / 4 and not shape.singular_normals:
            turn = float(np.degrees(2 * np.arctan(self.condition * np.tan(half))))
        turn = min(90.0, turn * (1 + 1e-6) + float(np.degrees(drift)) + 1e-9)
        return Deviation(grow * dev.surface + shift, grow * dev.outside + shift, turn)


def face_gaps(shape: AffineKind, tri: np.ndarray, part: np.ndarray, near: float) -> np.ndarray:
    """Per face (T, 3, 3 world vertices), its largest gap to its part over the grid, the
    points within ``near`` of the solid counted as in it.

    The first-order distance is a canonical distance over a stretch |grad|: bound it on
    each face by the largest of the first over the largest of the second (their largest
    need not be at one point, nor at a sample), a hair above the true largest."""
    count = len(tri)
    samples = np.einsum("kw,twc->tkc", BARYCENTRIC, tri)  # (T, points, 3)
    canon = shape.canonical(samples.reshape(-1, 3))
    canon_d, canon_n = shape.canonical_parts(canon)
    grad = np.linalg.norm(canon_n @ shape.inv, axis=2)  # (points, parts)
    at = np.arange(count)
    shape_tp = (count, samples.shape[1], -1)
    own_d = canon_d.reshape(shape_tp)[at, :, part]
    own_s = (1 / grad).reshape(shape_tp)[at, :, part]
    # Points outside the solid are the mesh poking out (rounding): not a gap. A point on
    # its boundary (a cap's rim edge) is no such point.
    on = (canon_d / grad).min(axis=1) <= near
    inside = (shape.canonical_contains(canon) | on).reshape(count, -1) | (not shape.closed)
    return np.where(inside, own_d, 0).max(axis=1) * own_s.max(axis=1)


def origin_distance(tri: np.ndarray) -> np.ndarray:
    """Per triangle (T, 3, 3) its distance from the origin: to the foot of the
    perpendicular on its plane when that lies inside it, else to the nearest edge."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.sum(n * n, axis=1)
    foot = n * (np.sum(a * n, axis=1) / np.where(nn > 0, nn, 1))[:, None]
    inside = nn > 0
    for x, y in ((a, b), (b, c), (c, a)):
        inside &= np.sum(np.cross(y - x, foot - x) * n, axis=1) >= 0
    best = np.where(inside, np.linalg.norm(foot, axis=1), np.inf)
    for x, y in ((a, b), (b, c), (c, a)):
        d = y - x
        t = np.clip(-np.sum(x * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(x + t[:, None] * d, axis=1))
    return best


def nearest_rotation(n: np.ndarray) -> np.ndarray:
    """The orthogonal matrix nearest to n (its polar factor)."""
    u, _, vt = np.linalg.svd(n)
    return u @ vt


def axial_symmetry(n: np.ndarray, flip: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """The symmetry nearest to n of a canonical shape of revolution about z spanning
    0 <= z <= 1: a rotation or reflection about z, and (if ``flip``: it is symmetric
    end to end) z -> 1 - z."""
    r = np.zeros((3, 3))
    r[:2, :2] = nearest_rotation(n[:2, :2])
    if n[2, 2] > 0:
        r[2, 2] = 1.0
        return r, np.zeros(3)
    if not flip:
        return None
    r[2, 2] = -1.0
    return r, np.array([0.0, 0.0, 1.0])


def radial_bounds(
    tri: np.ndarray, part: np.ndarray, inv: np.ndarray, g: float, parts: tuple
) -> tuple[np.ndarray, np.ndarray]:
    """``gap_bounds`` for canonical shapes of revolution about z: parts "side" (the segment
    from (rho, z) = (1, 0) to (1 - g, 1): g = 0 a cylinder's, 1 - ratio a cone's) and discs
    (z0, r0, normal) (rho <= r0 at z = z0), per face (tri: (T, 3, 3) canonical vertices)
    its part's index into ``parts``.

    Both bounds hold for every point of the triangle, from its vertices. The distance to
    the side is hypot(|h| / c, c * overshoot), h = 1 - g z - rho (c = sqrt(1 + g^2)) and
    the overshoot how far the foot on its line lies beyond its ends: with rho >= u.(x, y)
    for a unit u (the bisector of the vertices' radial directions), each term is at most
    a linear or a convex function, largest at a vertex. The side's stretch is
    1 / |inv^T n| for its unit normal n = (a e, b), e the radial direction at the point:
    over a triangle in a half plane about the axis (its points' directions e between its
    vertices') |inv^T n| >= w.inv^T n, linear in e, smallest at a vertex's. A disc's
    normal, and stretch, is one."""
    xy, z = tri[..., :2], tri[..., 2]
    rho = np.hypot(xy[..., 0], xy[..., 1])  # (T, 3)
    a_up = np.full(len(tri), np.inf)
    s_up = np.full(len(tri), np.inf)
    for index, what in enumerate(parts):
        mine = part == index
        if not mine.any():
            continue
        if what != "side":
            z0, r0, normal = what
            a_up[mine] = np.hypot(
                np.abs(z[mine] - z0).max(axis=1), np.maximum(rho[mine].max(axis=1) - r0, 0)
            )
            s_up[mine] = 1 / np.linalg.norm(np.asarray(normal, float) @ inv)
            continue
        t_xy, t_z, t_rho = xy[mine], z[mine], rho[mine]
        e = t_xy / np.maximum(t_rho, 1e-300)[..., None]  # (t, 3, 2) radial directions
        dots = np.stack([np.sum(e[:, i] * e[:, (i + 1) % 3], axis=1) for i in range(3)], 1)
        first = np.argmin(dots, axis=1)  # the most separated pair: first, first + 1
        at = np.arange(len(e))
        u = e[at, first] + e[at, (first + 1) % 3]
        u /= np.maximum(np.hypot(u[:, 0], u[:, 1]), 1e-300)[:, None]
        along = np.einsum("tvi,ti->tv", t_xy, u)  # <= rho
        c = np.hypot(1.0, g)
        h_in = 1 - g * t_z - along  # >= h
        h_out = t_rho + g * t_z - 1  # = -h
        past_top = (g * (1 - along) + t_z) / c**2 - 1  # >= f - 1, f the foot's parameter
        past_base = (g * (t_rho - 1) - t_z) / c**2  # = -f
        perp = np.maximum(np.maximum(h_in, h_out), 0).max(axis=1) / c
        over = c * np.maximum(np.maximum(past_top, past_base), 0).max(axis=1)
        a_up[mine] = np.hypot(perp, over)
        a, b = np.array([1.0, g]) / c
        w = a * u @ inv[:2] + b * inv[2]  # inv^T n at u
        w /= np.linalg.norm(w, axis=1)[:, None]
        q = w @ inv[:2].T  # (t, 2): w.inv^T n = a e.q + b w.inv[2]
        lin = a * np.einsum("tvi,ti->tv", e, q).min(axis=1) + b * (w @ inv[2])
        # Its vertices in a half plane about z (so are its points' directions), and -q
        # not among them (e.q is then smallest at one end).
        half = (np.einsum("tvi,ti->tv", e, u).min(axis=1) > 0) & (np.sum(q * u, 1) >= 0)
        s_up[mine] = np.where(half & (lin > 0), 1 / np.where(lin > 0, lin, 1), np.inf)
    return a_up, s_up
