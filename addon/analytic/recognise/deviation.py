"""How far a mesh lies from an affine primitive: the deviation of a fitted mesh, face by
face against the part of the surface it belongs to, bounded so that most faces are not
sampled; and the pieces the kinds' recognisers give for it (``Recogniser.gap_bounds``,
``symmetry``).
"""

from __future__ import annotations

import numpy as np

from ..kinds.affine import AffineKind
from ..vec import angle_deg, cross_rows, dot_rows, norm_rows, unit_rows
from .base import Recogniser
from .mesh import COARSEST, Deviation, Mesh, NotPrimitive

# How far towards its face's centroid a vertex is taken for its exact normal.
VERTEX_NUDGE = 1e-7
# Barycentric weights of a grid of points over a triangle, 11 to a side (its vertices too).
BARYCENTRIC = np.array([(a, b, 10 - a - b) for a in range(11) for b in range(11 - a)]) / 10
# Faces whose grid is worked first: enough that the best of them is close to the largest
# gap, so that the upper bounds of the rest rule most of them out.
FIRST_FACES = 16


def affine_deviation(
    mesh: Mesh, shape: AffineKind, recogniser: type[Recogniser], within: float = 1e-9
) -> Deviation:
    """The mesh's deviation from an affine primitive, each face against the surface part
    it belongs to (the nearest to its centroid: a cap face against its cap, a side face
    against the side), so that near a rim the other part cannot hide a gap: the largest
    distance over a grid of points on each face (bounded as in ``face_gaps``), vertex
    rounding, and its normal against the part's normals at its vertices.

    The grid is worked only on the faces that can hold the largest gap: those whose upper
    bound (the kind's ``recogniser.gap_bounds``, from their vertices) reaches the largest gap found
    on the faces of the highest bounds (branch and bound: the same maximum). A linked
    duplicate's mesh (``mesh.mapped``) takes its own mesh's mapped instead, where that
    bound holds (``MappedDeviation``). Points within ``within`` of its size from the
    solid count as in it (its boundary: a cap's rim edge)."""
    radius = shape.bounding_sphere()[1]
    if mesh.mapped is not None:
        bound = mesh.mapped.bound(mesh, shape, recogniser)
        if bound is not None and bound.surface <= COARSEST * radius:
            far = mesh.mapped.residual
            if not far and bound.normal_deg < 90:
                return bound
            # An affine copy: its vertices within ``far`` of the mapped mesh the bound is
            # of, so every point of its faces is (a gap or a poke grows by at most that);
            # the normals, which that does not bound, are its own, each face against the
            # part it has in its own mesh (the bound holds only if they keep their parts).
            # So are they where the map gives no bound (90: a pointed cone's apex).
            part = mesh.linked.parts(recogniser)
            return Deviation(
                bound.surface + far,
                bound.outside + far,
                normal_spread(mesh, shape, mesh.v[mesh.t], part),
            )
    tri = mesh.v[mesh.t]  # (T, 3, 3)
    count = len(tri)
    part = shape.surface_parts(tri.mean(axis=1))[0].argmin(axis=1)
    canon_tri = shape.canonical(tri.reshape(-1, 3)).reshape(count, 3, 3)
    a_up, s_up = recogniser.gap_bounds(shape, canon_tri, part)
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
    part (``part`` (T,), per face of ``tri`` (T, 3, 3), the mesh's vertices) at its vertices:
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


def face_gaps(shape: AffineKind, tri: np.ndarray, part: np.ndarray, near: float) -> np.ndarray:
    """Per face (``tri`` (T, 3, 3) world vertices, ``part`` (T,) their parts), its largest
    gap (T,) to its part over the grid, the points within ``near`` of the solid counted as
    in it.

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
    """``Recogniser.gap_bounds`` for canonical shapes of revolution about z: parts "side"
    (the segment from (rho, z) = (1, 0) to (1 - g, 1): g = 0 a cylinder's, 1 - ratio a
    cone's) and discs (z0, r0, normal) (rho <= r0 at z = z0), per face (``tri`` (T, 3, 3)
    canonical vertices) its part's index (``part`` (T,)) into ``parts``.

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
