"""Ellipsoid: the unit sphere under centre + A s (A's columns the three semi-axis vectors).

A UV or ico sphere under any transform (a non-uniform scale, or a rotated child of an
unevenly scaled parent, which shears) is one. It intersects as the unit sphere in its
own frame (``affine``), with the closest-approach form of the quadratic for a direction
of any length there. Recognised in world space: the vertices on one quadric that is an
ellipsoid, and the mesh mapped to its unit sphere a UV or an ico sphere.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import pixels
from ..pixels import summed
from ..recognise.mesh import ON_SURFACE, Mesh, NotPrimitive, Recognition, perpendicular
from ..vec import diff_of_squares, dot, first_positive, norm, norm_rows, roots, unit_rows
from .affine import (
    AffineKind,
    affine_deviation,
    face_deviation,
    image_ellipse_of,
    nearest_rotation,
    origin_distance,
)
from .base import UNIT_CORNERS, MeshArrays, spanning, transform, vector_length
from .resolution import Resolution
from .sphere import (
    Sphere,
    ico_resolution,
    ortho_sphere,
    sphere_levels,
    sphere_structure,
    uv_sphere,
)

# Up to this many segments the deviation is worked out face by face; beyond, it follows
# the sagitta's law (the gap falls as 1 / n^2, the angle as 1 / n).
EXACT_SEGMENTS = 256

UNIT = Sphere("unit", (0, 0, 0), 1.0)


@dataclass(frozen=True)
class Ellipsoid(AffineKind):
    key = "ellipsoid"
    kind = "ellipsoid"
    JSON = (
        {
            "center": "[x, y, z]",
            "axes": "[a1, a2, a3]: the points center + s1 a1 + s2 a2 + s3 a3 with |s| <= 1 "
            "(semi-axis vectors, or any conjugate semi-diameters)",
        },
    )
    CANONICAL_CORNERS = UNIT_CORNERS * 2 - 1

    def __post_init__(self) -> None:
        super().__post_init__()
        spanning(self.axes.T, "axes")

    @property
    def center(self) -> np.ndarray:
        return self.origin

    def semi_axes(self) -> np.ndarray:
        """(3,) lengths of the principal semi-axes, largest first."""
        return np.linalg.svd(self.axes, compute_uv=False)

    def params(self) -> dict:
        return {"center": self.center.tolist(), "axes": self.axes.T.tolist()}

    @classmethod
    def read(cls, name, fields) -> Ellipsoid:
        axes = np.array(fields.vectors("axes", 3))
        for i, axis in enumerate(axes):  # in range before they are inverted
            vector_length(axis, f"axes {i + 1}'s length")
        return cls(name, fields.vector("center"), axes.T)

    def describe(self) -> list[str]:
        s = self.semi_axes()
        return super().describe() + [f"semi-axes {s[0]:.6g}, {s[1]:.6g}, {s[2]:.6g}"]

    def tight_extent(self, axis):
        c, reach = float(self.center @ axis), float(np.linalg.norm(self.axes.T @ axis))
        return c - reach, c + reach

    def bounding_sphere(self):
        return self.center, float(self.semi_axes()[0])

    def image_ellipse(self, u, v, w, bounds):
        if bounds != "tight":
            return None
        return image_ellipse_of(self.center, self.axes.T, u, v)

    def frame_kernel(self, axes, pin, how, block, reach, test):
        """The unit sphere's kernels on the frame seen in its canonical space (``pixels``)."""
        m = pixels.mapped(self.inv, self.origin, axes, pin)
        if axes is not None:
            if not reach[0] - axes.z > 0:  # wholly in front of the camera's plane
                return None
            kernel = ortho_sphere(m.axes, UNIT)
            return lambda rs, cs: (kernel(rs, cs)[0] / m.stretch, np.int8(0))
        if not float(m.origin @ m.origin) > 1 + 1e-9:
            return None  # the camera inside (or on) it: the far root, generic kernel
        return persp_ellipsoid(m), False

    @staticmethod
    def canonical_t(p, o, d):
        """The unit sphere about 0 for a direction of any length: a = |d|^2, closest
        approach l = o - (o.d / a) d, disc = 1 - |l|^2, roots q / a and k / q."""
        a, b = dot(d, d), dot(o, d)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            disc = diff_of_squares(1.0, norm(o - (b / a) * d))
            k = diff_of_squares(norm(o), 1.0)
            t0, t1 = roots(b, a, disc, k)
            t, _ = first_positive(t0, t1)
        t = np.where(disc > 0, t, np.inf)
        return t, np.zeros(t.shape, dtype=np.int8)

    LINEAR_PARTS = (True,)

    def normal_forms(self):
        return [(np.eye(3), np.zeros(3))]  # n = s on the unit sphere

    def canonical_parts(self, s):
        rho = np.linalg.norm(s, axis=1)
        return np.abs(rho - 1)[:, None], unit_rows(s)[:, None, :]

    def canonical_contains(self, s):
        return np.linalg.norm(s, axis=1) < 1

    @classmethod
    def symmetry(cls, n):
        return nearest_rotation(n), np.zeros(3)

    def gap_bounds(self, tri, part):
        """1 - |s| is at most 1 less the triangle's distance from the centre, |s| - 1
        (convex) largest at a vertex; the stretch |s| / |inv^T s| with |inv^T s| >=
        w.inv^T s (w: the centroid's inv^T s direction), linear in s."""
        rho = np.linalg.norm(tri, axis=2)  # (T, 3)
        a_up = np.maximum(np.maximum(1 - origin_distance(tri), rho.max(axis=1) - 1), 0)
        w = tri.mean(axis=1) @ self.inv
        w /= np.maximum(np.linalg.norm(w, axis=1), 1e-300)[:, None]
        lin = np.einsum("tvi,ti->tv", tri @ self.inv, w).min(axis=1)
        return a_up, np.where(lin > 0, rho.max(axis=1) / np.where(lin > 0, lin, 1), np.inf)

    def offset(self, distance, shell=False) -> Ellipsoid:
        """Scaled about its centre so that every surface point moves at least |distance|:
        the support function changes by (factor - 1) times at least the smallest semi-axis."""
        low = self.semi_axes()[-1]
        factor = max(1 + distance / low, 1e-6)
        return Ellipsoid(self.name, self.center, self.axes * factor)

    def curvature_radius(self) -> float:
        s = self.semi_axes()
        return float(s[-1] ** 2 / s[0])

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        c, axes = ellipsoid_fit(mesh.v)
        shape = Ellipsoid("", c, axes)
        # A linked duplicate's canonical mesh is its own's, when the fits agree.
        known = mesh.mapped.same_fit(mesh, shape) if mesh.mapped is not None else None
        if known is not None:  # its poles' axis, the own mesh's mapped into the world
            detail, to_world = dict(known.detail), mesh.mapped.matrix[:3, :3]
        else:
            canon = mesh.moved((mesh.v - c) @ np.linalg.inv(axes).T)
            if np.abs(norm_rows(canon.v) - 1).max() > ON_SURFACE:
                raise NotPrimitive("its vertices are not on one ellipsoid")
            detail, to_world = sphere_structure(canon, np.zeros(3)), axes
        if "axis" in detail:  # the poles' axis in the world
            detail["axis"] = [float(x) for x in unit_rows(to_world @ np.asarray(detail["axis"]))]
        return Recognition(shape, deviation=affine_deviation(mesh, shape), detail=detail)

    # -- mesh resolution
    def resolution_levels(self, detail):
        return sphere_levels(detail)

    def resolution_at(self, level, detail):
        if detail.get("mesh") == "ico_sphere":
            # An upper bound: the unit one's gap stretched by the longest semi-axis, its
            # angle by the ratio of the longest to the shortest.
            s = self.semi_axes()
            return ico_resolution(level, float(s[0]), float(s[0] / s[-1]))
        return self.uv_resolution(level, level // 2, detail)

    def resolution_now(self, detail):
        if detail.get("mesh") == "ico_sphere":
            return self.resolution_at(detail["subdivisions"], detail)
        if detail.get("mesh") == "uv_sphere":
            return self.uv_resolution(detail["segments"], detail["rings"], detail)
        return None

    def triangles_now(self, detail):
        if detail.get("mesh") in ("ico_sphere", "uv_sphere"):  # the sphere's, mapped
            return UNIT.triangles_now(detail)
        return None

    def uv_resolution(self, segments: int, rings: int, detail: dict) -> Resolution:
        """A UV sphere under the ellipsoid's map, its poles where the mesh read had them:
        each face's canonical gap and normals mapped to the world (``face_deviation``)."""
        pole = np.asarray(detail.get("axis", self.axes[:, 2]), dtype=np.float64)
        axis = unit_rows(self.inv @ pole)  # the poles' axis on the unit sphere
        scale = 1.0
        if segments > EXACT_SEGMENTS:
            scale = segments / EXACT_SEGMENTS
            segments, rings = EXACT_SEGMENTS, max(3, round(rings / scale))
        worst, spread = _uv_deviation(self.inv.tobytes(), segments, rings, tuple(axis))
        params = {"segments": round(segments * scale), "rings": round(rings * scale)}
        n, m = params["segments"], params["rings"]
        return Resolution("uv_sphere", params, 2 * n * (m - 1), worst / scale**2, spread / scale)

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        verts, faces = uv_sphere(segments, rings or max(3, segments // 2))
        return MeshArrays(
            verts,
            faces,
            transform(self.axes, self.center),
            {"mesh": "uv_sphere", "segments": segments},
        )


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


def persp_ellipsoid(m):
    """Near hit of rays from one origin f outside the unit sphere, in its canonical space,
    along L' = inv L: a = |L'|^2, b = f.L', and b^2 - a k = a - |f x L'|^2 (k = |f|^2 - 1),
    each part of L' and of f x L' a column part plus a row part; the near root
    k / (sqrt(disc) - b) adds two positive numbers."""
    f = m.origin
    k = float(f @ f) - 1.0
    comps = m.linear(np.eye(3))  # L' by component
    wedge = m.linear(np.array([[0.0, -f[2], f[1]], [f[2], 0.0, -f[0]], [-f[1], f[0], 0.0]]))
    b_p = m.linear(f[None])

    def kernel(rs: slice, cs: slice):
        lx, ly, lz = (summed((comps[0][i], comps[1][i]), rs, cs) for i in range(3))
        a = lx * lx + ly * ly + lz * lz
        wx, wy, wz = (summed((wedge[0][i], wedge[1][i]), rs, cs) for i in range(3))
        disc = a - (wx * wx + wy * wy + wz * wz)
        b = summed((b_p[0][0], b_p[1][0]), rs, cs)
        t = k / (np.sqrt(disc) - b)
        t = np.where((disc > 0) & (b < 0), t, np.inf)
        return m.distance(t, rs, cs), np.int8(0)

    return kernel
