"""Reading a mesh as an ellipsoid: its vertices on one quadric that is an ellipsoid, and
the mesh mapped to its unit sphere a UV or an ico sphere (``spheres``); its deviation
face by face (``deviation``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..kinds import Ellipsoid
from ..kinds.base import perpendicular
from ..vec import norm_rows, unit_rows
from .base import MeshArrays, Recogniser, transform
from .deviation import affine_deviation, face_deviation, nearest_rotation
from .mesh import ON_SURFACE, Mesh, NotPrimitive, Recognition
from .resolution import Resolution
from .spheres import ico_resolution, sphere_levels, sphere_structure, sphere_triangles, uv_sphere

# Up to this many segments the deviation is worked out face by face; beyond, it follows
# the sagitta's law (the gap falls as 1 / n^2, the angle as 1 / n).
EXACT_SEGMENTS = 256


class EllipsoidRecogniser(Recogniser):
    kind = Ellipsoid

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        c, axes = ellipsoid_fit(mesh.v)
        shape = Ellipsoid("", c, axes)
        # A linked duplicate's canonical mesh is its own's, when the fits agree.
        known = mesh.mapped.same_fit(mesh, shape, cls) if mesh.mapped is not None else None
        if known is not None:  # its poles' axis, the own mesh's mapped into the world
            detail, to_world = dict(known.detail), mesh.mapped.matrix[:3, :3]
        else:
            canon = mesh.moved((mesh.v - c) @ np.linalg.inv(axes).T)
            if np.abs(norm_rows(canon.v) - 1).max() > ON_SURFACE:
                raise NotPrimitive("its vertices are not on one ellipsoid")
            detail, to_world = sphere_structure(canon, np.zeros(3)), axes
        if "axis" in detail:  # the poles' axis in the world
            detail["axis"] = [float(x) for x in unit_rows(to_world @ np.asarray(detail["axis"]))]
        return Recognition(shape, deviation=affine_deviation(mesh, shape, cls), detail=detail)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        verts, faces = uv_sphere(segments, rings or max(3, segments // 2))
        return MeshArrays(
            verts,
            faces,
            transform(shape.axes, shape.center),
            {"mesh": "uv_sphere", "segments": segments},
        )

    @staticmethod
    def symmetry(n):
        return nearest_rotation(n), np.zeros(3)

    @staticmethod
    def gap_bounds(shape, tri, part):
        """1 - |s| is at most 1 less the triangle's distance from the centre, |s| - 1
        (convex) largest at a vertex; the stretch |s| / |inv^T s| with |inv^T s| >=
        w.inv^T s (w: the centroid's inv^T s direction), linear in s."""
        rho = np.linalg.norm(tri, axis=2)  # (T, 3)
        a_up = np.maximum(np.maximum(1 - origin_distance(tri), rho.max(axis=1) - 1), 0)
        w = tri.mean(axis=1) @ shape.inv
        w /= np.maximum(np.linalg.norm(w, axis=1), 1e-300)[:, None]
        lin = np.einsum("tvi,ti->tv", tri @ shape.inv, w).min(axis=1)
        return a_up, np.where(lin > 0, rho.max(axis=1) / np.where(lin > 0, lin, 1), np.inf)

    # -- mesh resolution
    @staticmethod
    def resolution_levels(shape, detail):
        return sphere_levels(detail)

    @classmethod
    def resolution_at(cls, shape, level, detail):
        if detail.get("mesh") == "ico_sphere":
            # An upper bound: the unit one's gap stretched by the longest semi-axis, its
            # angle by the ratio of the longest to the shortest.
            s = shape.semi_axes()
            return ico_resolution(level, float(s[0]), float(s[0] / s[-1]))
        return uv_resolution(shape, level, level // 2, detail)

    @classmethod
    def resolution_now(cls, shape, detail):
        if detail.get("mesh") == "ico_sphere":
            return cls.resolution_at(shape, detail["subdivisions"], detail)
        if detail.get("mesh") == "uv_sphere":
            return uv_resolution(shape, detail["segments"], detail["rings"], detail)
        return None

    @staticmethod
    def triangles_now(shape, detail):
        return sphere_triangles(detail)  # the sphere's, mapped


def uv_resolution(shape: Ellipsoid, segments: int, rings: int, detail: dict) -> Resolution:
    """A UV sphere under the ellipsoid's map, its poles where the mesh read had them:
    each face's canonical gap and normals mapped to the world (``face_deviation``)."""
    pole = np.asarray(detail.get("axis", shape.axes[:, 2]), dtype=np.float64)
    axis = unit_rows(shape.inv @ pole)  # the poles' axis on the unit sphere
    scale = 1.0
    if segments > EXACT_SEGMENTS:
        scale = segments / EXACT_SEGMENTS
        segments, rings = EXACT_SEGMENTS, max(3, round(rings / scale))
    worst, spread = _uv_deviation(shape.inv.tobytes(), segments, rings, tuple(axis))
    params = {"segments": round(segments * scale), "rings": round(rings * scale)}
    n, m = params["segments"], params["rings"]
    return Resolution("uv_sphere", params, 2 * n * (m - 1), worst / scale**2, spread / scale)


@lru_cache(maxsize=64)
def _uv_deviation(inv: bytes, segments: int, rings: int, axis: tuple) -> tuple:
    """``face_deviation`` of a UV sphere under a map (kept: a search asks again)."""
    inv = np.frombuffer(inv).reshape(3, 3)
    return face_deviation(inv, *uv_faces(segments, rings, np.array(axis)))


def uv_faces(segments: int, rings: int, axis: np.ndarray):
    """A unit UV sphere with its poles along ``axis``, face by face: each face's canonical
    gap 1 - d (d: its plane's distance from the centre), unit normal, and its vertices
    (the sphere's normals there), pole triangles padded to four by repeating a vertex."""
    verts, faces = uv_sphere(segments, rings)
    u, w = perpendicular(axis)
    verts = verts @ np.stack([u, w, axis])
    quads = np.array([f if len(f) == 4 else (*f, f[-1]) for f in faces])
    corner = verts[quads]  # (F, 4, 3)
    normal = unit_rows(np.cross(corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0]))
    d = np.einsum("ij,ij->i", normal, corner[:, 0])
    normal *= np.where(d < 0, -1.0, 1.0)[:, None]  # outward
    return 1 - np.abs(d), normal, corner


def ellipsoid_fit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and symmetric semi-axis matrix A of the least-squares quadric through the
    points, (x - c)^T A^-2 (x - c) = 1; NotPrimitive when that quadric is no ellipsoid."""
    mean = v.mean(axis=0)
    scale = np.abs(v - mean).max() or 1.0
    x, y, z = ((v - mean) / scale).T
    a = np.stack([x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, x, y, z], axis=1)
    sol = np.linalg.lstsq(a, np.ones(len(v)), rcond=None)[0]
    q = np.array([[sol[0], sol[3], sol[4]], [sol[3], sol[1], sol[5]], [sol[4], sol[5], sol[2]]])
    vals = np.linalg.eigvalsh(q)
    if vals[0] <= 0:
        raise NotPrimitive("its vertices are on no ellipsoid")
    centre = np.linalg.solve(2 * q, -sol[6:])
    k = 1 + centre @ q @ centre
    if k <= 0:
        raise NotPrimitive("its vertices are on no ellipsoid")
    vals, vecs = np.linalg.eigh(q / k)
    if vals[0] <= 0:
        raise NotPrimitive("its vertices are on no ellipsoid")
    semi = (vecs / np.sqrt(vals)) @ vecs.T  # A = (Q / k)^(-1/2), symmetric
    return mean + centre * scale, semi * scale


def origin_distance(tri: np.ndarray) -> np.ndarray:
    """Per triangle of ``tri`` (T, 3, 3), its distance (T,) from the origin: to the foot of the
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
