"""Mesh -> primitive, from triangles and vertices alone (numpy; bpy reads the data elsewhere).

A mesh is recognised by its geometry, never by its name:

* a cube: 8 vertices forming a parallelepiped, 12 triangles on its 6 faces;
* a cylinder: two equal parallel rings of vertices on one circle's projection (plus a
  centre vertex per end for triangle-fan caps), the side between them, caps at both
  ends or none (an open tube);
* a sphere: a closed, convex triangle mesh whose vertices all lie on one sphere
  (UV and ico spheres of any resolution).

Recognition works in the mesh's own coordinates; ``matrix_world`` then maps the
primitive into the scene. Blender stores both in single precision; the model is exact
with respect to that stored data. The deviation of the mesh from the ideal surface
(how far its faces lie inside it, how far its face normals turn from the ideal ones)
is measured here from the faces themselves: it bounds how much Blender's ray_cast on
the mesh may honestly differ from the analytic answer.

A 4-vertex capped cylinder is a square prism, which is a box, and is recognised so.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np

from ..analytic.shapes import Box, Cylinder, Shape, Sphere
from ..model import Deviation

# Blender's own primitives put vertices up to ~1.1e-5 (relative) off the ideal
# surface (ico sphere, 1 subdivision); anything within this counts as on it.
ON_SURFACE = 1e-4
# Single-precision transforms are orthogonal to ~1e-7; a scale anisotropy above this
# is real (an ellipsoid, an elliptic cylinder), not rounding.
ISOTROPIC = 4e-6


@dataclass(frozen=True)
class Found:
    """A recognised primitive in world space, or the reason there is none."""

    shape: Shape | None
    reason: str | None = None
    deviation: Deviation | None = None
    detail: dict | None = None


class NotPrimitive(Exception):
    """The mesh is not the primitive being tried; the message says why."""


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n == 0, 1, n)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit vectors, accurate near 0 (atan2 of |a x b| and a.b)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, -1)))


class Mesh:
    """Triangle mesh arrays and the topology facts the recognisers share."""

    def __init__(self, verts: np.ndarray, tris: np.ndarray):
        self.v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
        self.t = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
        a, b, c = (self.v[self.t[:, i]] for i in range(3))
        cross = np.cross(b - a, c - a)
        self.area2 = np.linalg.norm(cross, axis=1)  # twice the triangle areas
        self.normal = _unit(cross)
        edges = np.sort(self.t[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        key = edges[:, 0] * len(self.v) + edges[:, 1]
        self.edge_key, self.edge_inverse, self.edge_faces = np.unique(
            key, return_inverse=True, return_counts=True
        )
        self.size = float(np.ptp(self.v, axis=0).max()) if len(self.v) else 0.0

    @property
    def euler(self) -> int:
        return len(self.v) - len(self.edge_key) + len(self.t)

    def check_basic(self) -> None:
        if len(self.v) < 4 or len(self.t) < 2:
            raise NotPrimitive(f"too few vertices or faces ({len(self.v)}, {len(self.t)})")
        if not np.all(np.isfinite(self.v)):
            raise NotPrimitive("has non-finite vertex coordinates")
        if len(np.unique(self.t)) != len(self.v):
            raise NotPrimitive("has vertices that belong to no face")
        if self.size == 0 or np.any(self.area2 <= 1e-12 * self.size**2):
            raise NotPrimitive("has degenerate (zero-area) faces")
        if self.edge_faces.max() > 2:
            raise NotPrimitive("is not manifold (an edge has more than two faces)")

    def check_closed(self) -> None:
        if np.any(self.edge_faces != 2) or self.euler != 2:
            raise NotPrimitive("is not a closed surface of genus 0")

    def edge_face_pairs(self) -> np.ndarray:
        """(E, 2) the two triangles of every interior edge."""
        face_of = np.repeat(np.arange(len(self.t)), 3)
        order = np.argsort(self.edge_inverse, kind="stable")
        inv = self.edge_inverse[order]
        pair = np.flatnonzero(inv[1:] == inv[:-1])
        return np.stack([face_of[order][pair], face_of[order][pair + 1]], axis=1)


def _affine(matrix: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ matrix[:3, :3].T + matrix[:3, 3]


def _isotropy(images: np.ndarray) -> float:
    """Largest relative departure of the Gram matrix of ``images`` (rows) from s^2 I."""
    gram = images @ images.T
    s2 = np.trace(gram) / len(gram)
    return float(np.abs(gram - s2 * np.eye(len(gram))).max() / s2)


# -- box -------------------------------------------------------------------------------


def box_from(mesh: Mesh, matrix: np.ndarray) -> Found:
    if len(mesh.v) != 8 or len(mesh.t) != 12:
        raise NotPrimitive("is not 8 vertices and 6 faces")
    mesh.check_closed()
    v = mesh.v
    apex_i = int(np.lexsort((v[:, 2], v[:, 1], v[:, 0], v.sum(axis=1)))[0])
    rel = np.delete(v - v[apex_i], apex_i, axis=0)
    tol = ON_SURFACE * mesh.size
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    edges = None
    for combo in combinations(range(7), 3):
        e = rel[list(combo)]
        sums = corners @ e
        dist = np.linalg.norm(sums[:, None] - (v - v[apex_i])[None], axis=2)
        if dist.min(axis=1).max() <= tol and len(set(dist.argmin(axis=1))) == 8:
            edges = e
            break
    if edges is None:
        raise NotPrimitive("8 vertices that are not a parallelepiped")
    # Order the edges along the local axes they follow most (e1 ~ x, e2 ~ y, e3 ~ z).
    edges = edges[np.argsort(np.argmax(np.abs(edges), axis=1), kind="stable")]
    grad = np.linalg.inv(edges.T)
    s = (v - v[apex_i]) @ grad.T
    on_face = [
        np.any(np.all(np.abs(s[tri] - val) < ON_SURFACE, axis=0))
        for tri in mesh.t
        for val in (0, 1)
    ]
    if sum(on_face) != 12:
        raise NotPrimitive("has faces across the inside of a parallelepiped")
    try:
        shape = Box("", _affine(matrix, v[apex_i]), edges @ matrix[:3, :3].T)
    except ValueError as err:
        raise NotPrimitive(f"is a cube under a degenerate transform ({err})") from None
    return Found(shape, deviation=Deviation(0.0, 0.0, 0.0), detail={"mesh": "cube"})


# -- cylinder --------------------------------------------------------------------------


def _axis_candidates(mesh: Mesh) -> list[np.ndarray]:
    n0 = mesh.normal[0]
    j = int(np.argmin(np.abs(mesh.normal @ n0)))
    cands = [n0, mesh.normal[j]]
    c = np.cross(n0, mesh.normal[j])
    if np.linalg.norm(c) > 1e-6:
        cands.append(c / np.linalg.norm(c))
    return cands


def _circle_fit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares circle through 2-D points (algebraic: |p|^2 = 2 c.p + k)."""
    a = np.c_[2 * xy, np.ones(len(xy))]
    sol = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    c = sol[:2]
    return c, float(np.sqrt(sol[2] + c @ c))


@dataclass(frozen=True)
class _Rings:
    """A cylinder fitted in mesh coordinates: axis k through ``point``, rings at lo, hi."""

    k: np.ndarray
    point: np.ndarray
    radius: float
    lo: float
    hi: float
    level: np.ndarray  # 0 or 1 per vertex: which ring
    hub: np.ndarray  # True for a triangle fan's centre vertex
    angles: np.ndarray  # sorted angles of the ring's vertices about the axis


def _same_angles(a: np.ndarray, b: np.ndarray) -> bool:
    """Sorted angles equal on the circle (a vertex may sit at -pi in one, +pi in the other)."""
    for shift in (0, 1, -1):
        d = np.roll(b, shift) - a
        if np.abs(np.angle(np.exp(1j * d))).max() <= ON_SURFACE:
            return True
    return False


def _fit_rings(mesh: Mesh, k: np.ndarray) -> _Rings:
    """Fit a cylinder with axis k to the mesh's vertices; NotPrimitive if they do not fit."""
    u = _unit(np.cross(k, [1.0, 0, 0] if abs(k[0]) < 0.9 else [0, 1.0, 0]))
    w = np.cross(k, u)
    z = mesh.v @ k
    xy = np.stack([mesh.v @ u, mesh.v @ w], axis=1)
    lo, hi = z.min(), z.max()
    tol = ON_SURFACE * mesh.size
    level = np.where(np.abs(z - lo) <= tol, 0, np.where(np.abs(z - hi) <= tol, 1, -1))
    if np.any(level < 0) or hi - lo <= tol:
        raise NotPrimitive("vertices are not on two parallel rings")
    # Triangle-fan caps add one vertex at each ring's centre: leave them out of the fit.
    centre, radius = _circle_fit(xy)
    hub = np.linalg.norm(xy - centre, axis=1) < 0.5 * radius
    if hub.any():
        centre, radius = _circle_fit(xy[~hub])
    rho = np.linalg.norm(xy - centre, axis=1)
    if np.any(np.abs(rho[~hub] - radius) > ON_SURFACE * radius) or np.any(
        rho[hub] > ON_SURFACE * radius
    ):
        raise NotPrimitive("rings are not circles about one axis")
    rings = [~hub & (level == i) for i in (0, 1)]
    hubs = [int(np.sum(hub & (level == i))) for i in (0, 1)]
    if rings[0].sum() != rings[1].sum() or rings[0].sum() < 3 or hubs[0] != hubs[1] or hubs[0] > 1:
        raise NotPrimitive("rings differ in their vertices")
    rel = [xy[r] - centre for r in rings]
    ang = [np.sort(np.arctan2(p[:, 1], p[:, 0])) for p in rel]
    if not _same_angles(ang[0], ang[1]):
        raise NotPrimitive("the two rings are not aligned")
    point = centre[0] * u + centre[1] * w
    return _Rings(k, point, radius, lo, hi, level, hub, ang[0])


def cylinder_from(mesh: Mesh, matrix: np.ndarray) -> Found:
    rings, reason = None, "vertices are not on two parallel rings"
    for k in _axis_candidates(mesh):
        try:
            rings = _fit_rings(mesh, k)
            break
        except NotPrimitive as err:
            reason = str(err)
    if rings is None:
        raise NotPrimitive(reason)
    k, r = rings.k, rings.radius
    if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the axis's main direction
        rings = replace(rings, k=-k, lo=-rings.hi, hi=-rings.lo, level=1 - rings.level)
        k = rings.k
    fan = bool(rings.hub.any())
    segments = len(rings.angles)
    gaps = np.diff(np.r_[rings.angles, rings.angles[0] + 2 * np.pi])
    polygon_area = 0.5 * r * r * np.sin(gaps).sum()  # the inscribed ring polygon
    perimeter = 2 * r * np.sin(gaps / 2).sum()
    tri_level = rings.level[mesh.t]
    cap = np.all(tri_level == tri_level[:, :1], axis=1)
    cap_ends = {int(x) for x in tri_level[cap, 0]}
    side_area = mesh.area2[~cap].sum() / 2
    if abs(side_area - perimeter * (rings.hi - rings.lo)) > ON_SURFACE * side_area:
        raise NotPrimitive("its side is not the tube between the rings")
    if cap_ends == {0, 1}:
        for end in (0, 1):
            area = mesh.area2[cap & (tri_level[:, 0] == end)].sum() / 2
            if abs(area - polygon_area) > ON_SURFACE * polygon_area:
                raise NotPrimitive("a cap does not cover its ring")
        mesh.check_closed()
        capped = True
    elif not cap_ends:
        if fan:
            raise NotPrimitive("has centre vertices but no caps")
        if int(np.sum(mesh.edge_faces == 1)) != 2 * segments or mesh.euler != 0:
            raise NotPrimitive("is not an open tube")
        capped = False
    else:
        raise NotPrimitive("is capped at one end only")
    # Deviation from the ideal surface, from the side faces (the caps are flat, exact).
    side_n = mesh.normal[~cap]
    corners = mesh.v[mesh.t[~cap]] - rings.point  # (s, 3, 3)
    radial = _unit(corners - (corners @ k)[..., None] * k)
    outward = np.where(np.sum(side_n * radial[:, 0], axis=1) < 0, -1.0, 1.0)[:, None] * side_n
    depth = np.abs(np.einsum("ij,ij->i", side_n, corners[:, 0]))  # axis to face plane
    sagitta = float(np.maximum(r - depth, 0).max())
    spread = float(_angle_deg(outward[:, None, :], radial).max())
    rel = mesh.v[~rings.hub] - rings.point
    poke = float(np.maximum(np.linalg.norm(rel - (rel @ k)[:, None] * k, axis=1) - r, 0).max())
    # World space: the section must stay a circle and the axis perpendicular to it.
    u = _unit(np.cross(k, [1.0, 0, 0] if abs(k[0]) < 0.9 else [0, 1.0, 0]))
    images = np.stack([u, np.cross(k, u), k]) @ matrix[:3, :3].T
    gram = images @ images.T
    sect = (gram[0, 0] + gram[1, 1]) / 2
    if sect == 0 or gram[2, 2] == 0:
        return Found(None, "cylinder under a degenerate transform (zero scale)")
    if abs(gram[0, 0] - gram[1, 1]) > ISOTROPIC * sect or abs(gram[0, 1]) > ISOTROPIC * sect:
        return Found(None, "cylinder scaled unevenly across its axis: its section is an ellipse")
    if max(abs(gram[0, 2]), abs(gram[1, 2])) > ISOTROPIC * np.sqrt(sect * gram[2, 2]):
        return Found(None, "sheared cylinder: its axis is not perpendicular to its section")
    scale = float(np.sqrt(sect))
    c1 = _affine(matrix, rings.point + rings.lo * k)
    c2 = _affine(matrix, rings.point + rings.hi * k)
    fill = "TRIFAN" if fan else ("NGON" if capped else "NOTHING")
    return Found(
        Cylinder("", c1, c2, r * scale, capped),
        deviation=Deviation(sagitta * scale, poke * scale, spread),
        detail={"mesh": "cylinder", "segments": segments, "fill": fill},
    )


# -- sphere ----------------------------------------------------------------------------


def sphere_from(mesh: Mesh, matrix: np.ndarray) -> Found:
    mesh.check_closed()
    v = mesh.v
    a = np.c_[2 * v, np.ones(len(v))]
    sol = np.linalg.lstsq(a, (v**2).sum(axis=1), rcond=None)[0]
    c = sol[:3]
    radius = float(np.sqrt(sol[3] + c @ c))
    rho = np.linalg.norm(v - c, axis=1)
    if np.abs(rho - radius).max() > ON_SURFACE * radius:
        raise NotPrimitive("vertices are not on one sphere")
    to_face = mesh.v[mesh.t[:, 0]] - c
    plane = np.einsum("ij,ij->i", mesh.normal, to_face)
    outward = np.where(plane < 0, -1.0, 1.0)[:, None] * mesh.normal
    depth = np.abs(plane)  # distance from the centre to each face's plane
    if depth.min() <= 0:
        raise NotPrimitive("a face passes through the centre")
    # Local convexity across every edge (with a closed genus-0 surface: convex).
    f1, f2 = mesh.edge_face_pairs().T
    centroid2 = v[mesh.t[f2]].mean(axis=1)
    bulge = np.einsum("ij,ij->i", outward[f1], centroid2 - v[mesh.t[f1, 0]])
    if bulge.max() > ON_SURFACE * radius:
        raise NotPrimitive("is not convex")
    sagitta = float(np.maximum(radius - depth, 0).max())
    if sagitta > 0.75 * radius:
        raise NotPrimitive("too coarse to stand for a sphere")
    ideal = _unit(v[mesh.t] - c)
    spread = float(_angle_deg(outward[:, None, :], ideal).max())
    poke = float(np.maximum(rho - radius, 0).max())
    m3 = matrix[:3, :3]
    if _isotropy(m3.T) > ISOTROPIC:
        return Found(None, "sphere scaled non-uniformly: it is an ellipsoid")
    scale = float(np.sqrt(np.trace(m3.T @ m3) / 3))
    if scale == 0:
        return Found(None, "sphere under a degenerate transform (zero scale)")
    return Found(
        Sphere("", _affine(matrix, c), radius * scale),
        deviation=Deviation(sagitta * scale, poke * scale, spread),
        detail={"mesh": "sphere", "vertices": len(v), "faces": len(mesh.t)},
    )


def recognise_mesh(verts: np.ndarray, tris: np.ndarray, matrix: np.ndarray) -> Found:
    """The primitive these triangles form under ``matrix`` (4x4), or why they form none."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if not np.all(np.isfinite(matrix)):
        return Found(None, "its transform is not finite (NaN or inf)")
    singular = np.linalg.svd(matrix[:3, :3], compute_uv=False)
    if singular[-1] <= 1e-12 * max(singular[0], 1e-300):
        return Found(None, "its transform is singular (a zero scale flattens it)")
    mesh = Mesh(verts, tris)
    try:
        mesh.check_basic()
    except NotPrimitive as err:
        return Found(None, f"not a sphere, cylinder or cube: it {err}")
    reasons = []
    for kind, attempt in (("cube", box_from), ("cylinder", cylinder_from), ("sphere", sphere_from)):
        try:
            return attempt(mesh, matrix)
        except NotPrimitive as err:
            reasons.append(f"{kind}: {err}")
    return Found(
        None,
        f"not a sphere, cylinder or cube ({len(mesh.v)} vertices, {len(mesh.t)} triangles; "
        + "; ".join(reasons)
        + ")",
    )
