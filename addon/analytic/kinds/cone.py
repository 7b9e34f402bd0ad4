"""Cone: Blender's cone, pointed (radius2 = 0) or truncated, capped or open, under any
transform: the canonical frustum under c1 + A s.

Canonically the base is the unit disc at z = 0 and the top the disc of radius s (the
ratio r2 / r1, 0 <= s < 1) at z = 1; the side is rho = 1 - g z with g = 1 - s, whose
(virtual) apex is at z = 1 / g. In coordinates V relative to the apex the side is the
quadric Q(V) = Vx^2 + Vy^2 - g^2 Vz^2 = 0, and along a ray V + t E the discriminant
B^2 - A C of Q(V + t E) = A t^2 + 2 B t + C equals g^2 (Wx^2 + Wy^2) - Wz^2 with W = V x E
(the cofactor form of the quadratic form: no cancellation of large squares, as the
closest approach does for a sphere), taken as a difference of two squares; the roots
are q / A and C / q with q = -B - sign(B) sqrt(disc), so A = 0 (a ray along a generator)
gives its one root. A ray through the apex of a pointed cone whose line lies inside the
cone crosses the surface there: it hits the apex (part APEX, normal along the axis).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import pixels
from ..pixels import summed
from ..recognise.mesh import (
    ON_SURFACE,
    Mesh,
    NotPrimitive,
    Recognition,
    Unlikely,
    conic_fit,
    levels,
    perpendicular,
    principal_axes,
    regular_polygon,
    ring_angles,
    same_angles_rows,
)
from ..vec import first_positive, max_rows, min_rows, unit_rows
from .affine import (
    AffineKind,
    affine_deviation,
    axial_symmetry,
    face_deviation,
    image_ellipse_of,
    radial_bounds,
)
from .base import (
    MeshArrays,
    box_around,
    positive_length,
    rounded_section,
    spanning,
    transform,
    vec,
    vector_length,
)
from .cylinder import MAX_SEGMENTS, PARALLEL_AXIS, plane_normal
from .resolution import Resolution, polygon_triangles

SIDE, BASE, TOP, APEX = 0, 1, 2, 3


@dataclass(frozen=True)
class Cone(AffineKind):
    """The canonical frustum of ``ratio`` s under origin (c1, the base's centre) + axes s:
    axes' x and y columns the base's semi-axis vectors, z column c2 - c1."""

    ratio: float = 0.0
    capped: bool = True
    key = "cone"
    kind = "cone"
    JSON = (
        {
            "c1": "[x, y, z]: the centre of the base",
            "c2": "[x, y, z]: the centre of the top (the apex of a pointed cone)",
            "radius1": "r1 > 0, the base's radius",
            "radius2": "0 <= r2 < r1, the top's (0: pointed)",
            "capped": "true (default) or false: open ends",
        },
        {
            "c1": "[x, y, z]: the centre of the wider end",
            "c2": "[x, y, z]: the centre of the narrower end (the apex)",
            "section": "[a, b]: the semi-axis vectors of the wider end's ellipse",
            "ratio": "radius2 / radius1 in [0, 1)",
            "capped": "true (default) or false: open ends",
        },
    )
    CANONICAL_CORNERS = box_around(
        np.array([[0.0, 0, 0], [0, 0, 1]]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        s = float(self.ratio)
        if not 0 <= s < 1:
            raise ValueError(f"ratio (radius2 / radius1) must be in [0, 1), got {self.ratio}")
        object.__setattr__(self, "ratio", s)
        object.__setattr__(self, "capped", bool(self.capped))
        spanning(self.axes.T, "axes")

    @classmethod
    def right(cls, name, c1, c2, radius1, radius2, capped=True) -> Cone:
        """A right circular cone from its end centres and radii (either end the wider)."""
        c1, c2 = vec(c1, "c1"), vec(c2, "c2")
        r1, r2 = positive_length(radius1, "radius1"), float(radius2)
        if not (np.isfinite(r2) and r2 >= 0):
            raise ValueError(f"radius2 must be finite and >= 0, got {radius2}")
        if r2 > r1:  # the base is the wider end
            positive_length(r2, "radius2")
            c1, c2, r1, r2 = c2, c1, r2, r1
        if r2 == r1:
            raise ValueError("radius1 and radius2 are equal: that is a cylinder")
        h = c2 - c1
        height = vector_length(h, "height (|c2 - c1|)")
        u, w = perpendicular(h / height)
        return cls(name, c1, np.stack([u * r1, w * r1, h], axis=1), r2 / r1, capped)

    @property
    def c1(self) -> np.ndarray:
        return self.origin

    @property
    def c2(self) -> np.ndarray:
        return self.origin + self.axes[:, 2]

    def circular(self) -> tuple[float, float] | None:
        """(radius1, radius2) if it is a right circular cone."""
        a, b, h = self.axes.T
        r = np.linalg.norm(a)
        tol = 1e-9 * max(r, np.linalg.norm(h))
        if abs(np.linalg.norm(b) - r) > tol or max(abs(a @ b), abs(a @ h), abs(b @ h)) > tol * (
            r + np.linalg.norm(h)
        ):
            return None
        return float(r), float(r * self.ratio)

    def params(self) -> dict:
        out = {"c1": self.c1.tolist(), "c2": self.c2.tolist()}
        radii = self.circular()
        if radii is not None:
            out |= {"radius1": radii[0], "radius2": radii[1]}
        else:
            out |= {"section": self.axes[:, :2].T.tolist(), "ratio": self.ratio}
        return out | {"capped": self.capped}

    @classmethod
    def read(cls, name, fields) -> Cone:
        capped = fields.flag("capped", True)
        c1, c2 = fields.vector("c1"), fields.vector("c2")
        if fields.has("section"):
            a, b = spanning(np.array(fields.vectors("section", 2)), "section")
            h = vec(c2, "c2") - vec(c1, "c1")
            vector_length(h, "height (|c2 - c1|)")
            return cls(name, c1, np.stack([a, b, h], axis=1), fields.number("ratio"), capped)
        return cls.right(name, c1, c2, fields.number("radius1"), fields.number("radius2"), capped)

    def describe(self) -> list[str]:
        lines = super().describe()[:-1]
        return lines + [
            ("pointed" if self.ratio == 0 else "truncated")
            + (", capped" if self.capped else ", open")
        ]

    def extra(self) -> dict:
        return {"ratio": self.ratio, "capped": self.capped}

    def tight_extent(self, axis):
        a = self.axes.T @ axis
        reach = float(np.hypot(a[0], a[1]))
        base, top = float(self.c1 @ axis), float(self.c2 @ axis)
        lo = min(base - reach, top - self.ratio * reach)
        hi = max(base + reach, top + self.ratio * reach)
        return lo, hi

    def corners(self) -> np.ndarray:
        """A box-like hull around the frustum: the base's ellipse's box and the top's."""
        s = self.ratio
        canon = np.array(
            [[x * r, y * r, z] for z, r in ((0.0, 1.0), (1.0, s)) for x in (-1, 1) for y in (-1, 1)]
        )
        return self.origin + canon @ self.axes.T

    def bounding_sphere(self):
        """About the axis's midpoint m: a base rim point m - h/2 + e (e in the base's plane,
        |e| at most its largest semi-axis) is within sqrt(|h|^2/4 + |e|^2 + |P h| |e|) of m,
        P the projection onto that plane; the top's rim, s e, nearer still."""
        return self._sphere

    @cached_property
    def _sphere(self) -> tuple[np.ndarray, float]:
        h = self.axes[:, 2]
        sec = self.axes[:, :2]
        widest = float(np.linalg.svd(sec, compute_uv=False)[0])
        basis, _ = np.linalg.qr(sec)
        along = float(np.linalg.norm(basis.T @ h))
        return self.origin + h / 2, float(np.sqrt(h @ h / 4 + widest**2 + along * widest))

    def image_ellipse(self, u, v, w, bounds):
        h = self.axes[:, 2]
        tilt = float(np.linalg.norm(np.cross(h / np.linalg.norm(h), w)))
        if bounds != "tight" or tilt > PARALLEL_AXIS:
            return None  # along its axis a cone projects onto its base
        grow = np.linalg.norm(h) * tilt
        return image_ellipse_of(self.origin, self.axes[:, :2].T, u, v, grow=grow)

    def frame_kernel(self, axes, pin, how, block, reach, test):
        """The canonical frustum on the frame seen in its canonical space (``pixels``):
        relative to the apex V and along E, the side's B, the cofactor W = V x E and, per
        ray, V or E are column parts plus row parts (``canonical_t``'s arithmetic)."""
        m = pixels.mapped(self.inv, self.origin, axes, pin)
        if axes is not None:
            if not reach[0] - axes.z > 0:
                return None
            return ortho_cone(m, self.ratio, self.capped)
        f = m.origin
        g = 1 - self.ratio
        rho = np.hypot(f[0], f[1])
        margin = 1e-9
        if rho <= 1 - g * f[2] + margin and -margin <= f[2] <= 1 + margin:
            return None  # the camera inside (or on) it: generic kernel
        return persp_cone(m, self.ratio, self.capped), False

    @staticmethod
    def canonical_t(p, o, d):
        s = p["ratio"]
        g = 1 - s
        za = 1 / g
        vz = o[2] - za  # relative to the apex
        a = d[0] * d[0] + d[1] * d[1] - g * g * (d[2] * d[2])
        b = o[0] * d[0] + o[1] * d[1] - g * g * (vz * d[2])
        c = o[0] * o[0] + o[1] * o[1] - g * g * (vz * vz)
        wx, wy, wz = o[1] * d[2] - vz * d[1], vz * d[0] - o[0] * d[2], o[0] * d[1] - o[1] * d[0]
        gw = g * np.sqrt(wx * wx + wy * wy)
        disc = (gw - np.abs(wz)) * (gw + np.abs(wz))  # B^2 - A C, the cofactor form
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            q = -b - np.copysign(np.sqrt(np.maximum(disc, 0)), b)
            cands = []
            for t in (q / a, c / q):
                z = o[2] + t * d[2]
                cands.append(np.where((disc > 0) & (z > 0) & (z < 1), t, np.inf))
            capped = p["capped"]
            t = -o[2] / d[2]
            x, y = o[0] + t * d[0], o[1] + t * d[1]
            cands.append(np.where(capped & (x * x + y * y < 1), t, np.inf))
            t = (1 - o[2]) / d[2]
            x, y = o[0] + t * d[0], o[1] + t * d[1]
            cands.append(np.where(capped & (s > 0) & (x * x + y * y < s * s), t, np.inf))
            # Through the apex of a pointed cone, the line inside the cone: a crossing.
            through = (s == 0) & (wx == 0) & (wy == 0) & (wz == 0) & (a < 0)
            t = -(o[0] * d[0] + o[1] * d[1] + vz * d[2]) / (d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
            cands.append(np.where(through, t, np.inf))
            t, which = first_positive(*cands)
        part = np.array([SIDE, SIDE, BASE, TOP, APEX], dtype=np.int8)[which]
        return t, part

    LINEAR_PARTS = (True, False, False, False)  # the side, the base, the top, the apex

    def normal_forms(self):
        """On the side rho = 1 - g z the normal is (x, y, g (1 - g z)): affine in s."""
        g = 1 - self.ratio
        zero = np.zeros((3, 3))
        up, down = np.array([0.0, 0, 1]), np.array([0.0, 0, -1])
        return [(np.diag([1.0, 1.0, -g * g]), g * up), (zero, down), (zero, up), (zero, up)]

    def canonical_parts(self, s):
        g = 1 - self.ratio
        rho = np.hypot(s[:, 0], s[:, 1])
        radial = np.where(rho[:, None] > 0, s[:, :2] / np.where(rho > 0, rho, 1)[:, None], [1, 0])
        # The side in the (rho, z) half plane: the segment from (1, 0) to (s, 1).
        p = np.stack([rho - 1, s[:, 2]], axis=1)
        seg = np.array([-g, 1.0])
        f = np.clip(p @ seg / (seg @ seg), 0, 1)
        side = np.linalg.norm(p - f[:, None] * seg, axis=1)
        n_side = np.array([1.0, g]) / np.hypot(1.0, g)
        normals = [np.c_[radial * n_side[0], np.full(len(s), n_side[1])]]
        dist = [side]
        if self.capped:
            dist.append(np.hypot(s[:, 2], np.maximum(rho - 1, 0)))
            normals.append(np.broadcast_to([0.0, 0, -1], s.shape))
            if self.ratio > 0:
                dist.append(np.hypot(s[:, 2] - 1, np.maximum(rho - self.ratio, 0)))
                normals.append(np.broadcast_to([0.0, 0, 1], s.shape))
        return np.stack(dist, axis=1), np.stack(normals, axis=1)

    @property
    def singular_normals(self) -> bool:
        return self.ratio == 0  # the apex

    @classmethod
    def symmetry(cls, n):
        return axial_symmetry(n, flip=False)

    def gap_bounds(self, tri, part):
        parts = ["side"]
        if self.capped:  # canonical_parts' columns: the side, the base, the top
            parts.append((0.0, 1.0, (0.0, 0, -1)))
            if self.ratio > 0:
                parts.append((1.0, self.ratio, (0.0, 0, 1)))
        return radial_bounds(tri, part, self.inv, 1 - self.ratio, tuple(parts))

    def canonical_contains(self, s):
        if not self.capped:
            return np.zeros(len(s), bool)
        rho = np.hypot(s[:, 0], s[:, 1])
        return (s[:, 2] > 0) & (s[:, 2] < 1) & (rho < 1 - (1 - self.ratio) * s[:, 2])

    @property
    def closed(self) -> bool:
        return self.capped

    def offset(self, distance, shell=False) -> Cone:
        """Scaled about an inner point so that every surface point moves at least
        |distance|: that point's canonical distance to the surface times the map's smallest
        stretch bounds the world one from below."""
        g = 1 - self.ratio
        z0 = 0.25 if self.ratio == 0 else 0.5
        inner = min(z0, 1 - z0, (1 - g * z0) / np.hypot(1.0, g))
        low = inner * np.linalg.svd(self.axes, compute_uv=False)[-1]
        factor = max(1 + distance / low, 1e-6)
        centre = self.origin + self.axes[:, 2] * z0
        return Cone(
            self.name,
            centre + (self.origin - centre) * factor,
            self.axes * factor,
            self.ratio,
            self.capped,
        )

    def curvature_radius(self) -> float:
        low = np.linalg.svd(self.axes[:, :2], compute_uv=False)
        return float(low[-1] ** 2 / low[0] * (1 + self.ratio) / 2)  # at mid height

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return fit_cone(mesh)

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if self.capped else "NOTHING")
        verts, faces = cone_mesh(segments, self.ratio, fill)
        return MeshArrays(
            verts,
            faces,
            transform(self.axes, self.origin),
            {"mesh": "cone", "segments": segments, "fill": fill},
        )

    # -- mesh resolution
    def resolution_levels(self, detail):
        return range(3, MAX_SEGMENTS + 1)

    def resolution_at(self, level, detail):
        """The canonical frustum's side faces under the map (``face_deviation``). A side face
        between the rims at phi -+ pi / n has the normal (cos phi, sin phi, g c) (g = 1 - the
        ratio, c = cos(pi / n)) and lies deepest at its base edge's middle, (1 - c) /
        sqrt(1 + g^2) inside the side, whose normal at angle a is (cos a, sin a, g) /
        sqrt(1 + g^2); at a pointed cone's apex the face's own angle counts. For a right
        circular cone: the gap r1 (1 - c) h / L (L the slant length). The caps are flat."""
        g, c = 1 - self.ratio, np.cos(np.pi / level)
        phi = 2 * np.pi * np.arange(level + 1) / level
        mid = phi[:-1] + np.pi / level
        face_n = unit_rows(np.c_[np.cos(mid), np.sin(mid), np.full(level, g * c)])
        side = lambda a: np.c_[np.cos(a), np.sin(a), np.full(len(a), g)]  # noqa: E731
        vertex_n = unit_rows(np.stack([side(phi[:-1]), side(phi[1:]), side(mid)], axis=1))
        gap = np.full(level, (1 - c) / np.hypot(1.0, g))
        worst, spread = face_deviation(self.inv, gap, face_n, vertex_n)
        return Resolution(
            "cone", {"segments": level}, cone_triangles(level, self.ratio, detail), worst, spread
        )

    def resolution_now(self, detail):
        return self.resolution_at(detail["segments"], detail) if "segments" in detail else None

    def triangles_now(self, detail):
        if "segments" not in detail:
            return None
        return cone_triangles(detail["segments"], self.ratio, detail)


def cone_triangles(segments: int, ratio: float, detail: dict) -> int:
    """Blender's cone of ``segments``: the side (triangles to the apex, or quads) and its
    ends as ``detail`` has them filled (NGON when it does not say)."""
    fill = detail.get("fill", "NGON")
    ends = 0 if fill == "NOTHING" else polygon_triangles(segments, fill) * (1 + (ratio > 0))
    return segments * (1 + (ratio > 0)) + ends


def cone_mesh(segments: int, ratio: float, fill: str) -> tuple[np.ndarray, list]:
    """Blender's cone in canonical coordinates: base ring at z = 0 (radius 1), the top ring
    (radius ``ratio``) or the apex at z = 1, caps NGON, TRIFAN or none."""
    phi = np.arange(segments) * 2 * np.pi / segments
    ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    verts = [np.c_[ring, np.zeros(segments)]]
    n = segments
    if ratio == 0:
        verts.append([[0.0, 0, 1]])
        faces = [(j, (j + 1) % n, n) for j in range(n)]
    else:
        verts.append(np.c_[ring * ratio, np.ones(n)])
        faces = [(j, (j + 1) % n, n + (j + 1) % n, n + j) for j in range(n)]
    top = ratio > 0
    if fill == "NGON":
        faces.append(tuple(range(n))[::-1])
        if top:
            faces.append(tuple(range(n, 2 * n)))
    elif fill == "TRIFAN":
        hub = len(np.vstack(verts))
        verts.append([[0.0, 0, 0]])
        faces += [((j + 1) % n, j, hub) for j in range(n)]
        if top:
            verts.append([[0.0, 0, 1]])
            faces += [(n + j, n + (j + 1) % n, hub + 1) for j in range(n)]
    return np.vstack(verts), faces


def _main_positive(n: np.ndarray) -> np.ndarray:
    """Rows n each turned so that its largest component (the first of equals) is positive."""
    a = np.abs(n)
    main = np.where(
        a[:, 0] >= a[:, 1], np.where(a[:, 0] >= a[:, 2], 0, 2), np.where(a[:, 1] >= a[:, 2], 1, 2)
    )
    return n * np.where(n[np.arange(len(n)), main] < 0, -1, 1)[:, None]


def copied_end(mesh: Mesh) -> np.ndarray | None:
    """For an affine copy of a mesh that is a cone in its own space: the normal of its own
    end planes (canonical z = const) under the map, the inverse transpose of its axes'
    third row, turned as _end_normals turns them. Its first candidate: the faces' own
    normals often lead to it only by way of a failed try (an open cone's).

    Not a linked duplicate's: its vertices are its own mesh's mapped, so that the fit
    alone is reproduced to the bit from the same candidates; a copy's vertices are
    rounded apart from the mapped ones (``MappedDeviation.residual``), and so is any fit
    of them from the fit alone."""
    if mesh.mapped is None or not mesh.mapped.residual:
        return None
    if not isinstance(mesh.linked.own.shape, Cone):
        return None
    axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.own.shape.axes
    return _main_positive(unit_rows(np.linalg.inv(axes)[2])[None])[0]


def _end_normals(mesh: Mesh) -> list[np.ndarray]:
    """Candidate normals of a cone's end planes: the most common face normal (a cap's),
    and the planes of the boundary loops (an open end's rim)."""
    n = _main_positive(mesh.normal)
    common = _most_common(n, 6)
    out = [_plane_of_faces(mesh, n, common), common]
    for loop in mesh.boundary_loops():
        if len(loop) >= 3:
            out.append(plane_normal(mesh.v[loop]))
    # To 4 decimals too, last: a small sheared cone's cap faces round their normals apart
    # by 1e-5 (single-precision vertices), so that to 6 the most common is a side quad's.
    coarse = _most_common(n, 4)
    for m in (_plane_of_faces(mesh, n, coarse), coarse):
        if not any(np.array_equal(m, known) for known in out):
            out.append(m)
    return out


# Faces whose normals are this near (radians) one are taken to lie in its plane.
IN_PLANE = 1e-3


def _plane_of_faces(mesh: Mesh, n: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The least-squares plane's normal through the vertices of the faces whose normals
    ``n`` lie within IN_PLANE of ``normal`` (turned its way): a cap's, from all its
    vertices, where one fan triangle's single-precision normal may be 0.01 deg off."""
    near = np.flatnonzero(n @ normal >= np.cos(IN_PLANE) * np.linalg.norm(normal))
    verts = np.unique(mesh.t[near])
    if len(verts) < 3:
        return normal
    out = plane_normal(mesh.v[verts])
    return out if out @ normal >= 0 else -out


def _most_common(n: np.ndarray, decimals: int) -> np.ndarray:
    """The most common of the rows n (to ``decimals``), the first in lexicographic order of
    equals, its first row: as np.unique(axis=0) gives them, by one stable sort."""
    keys = np.round(n, decimals)
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))
    ks = keys[order]
    differ = ks[1:] != ks[:-1]
    starts = np.flatnonzero(np.r_[True, differ[:, 0] | differ[:, 1] | differ[:, 2]])
    counts = np.diff(np.r_[starts, len(n)])
    return n[order[starts[np.argmax(counts)]]]


def fit_cone(mesh: Mesh) -> Recognition:
    """The cone the mesh is: rings in parallel end planes (the wider one the base), the
    side's faces between neighbouring rings, all on one affine image of a frustum."""
    top = mesh.topology
    if mesh.quick and not (top.closed or len(top.boundary_loops) in (1, 2)):
        raise Unlikely("its topology is not a cone's")  # _check_canonical's own checks
    last = NotPrimitive("its vertices are not on a cone's rings")
    mapped = copied_end(mesh)
    if mapped is not None:
        try:
            return _fit_along(mesh, mapped)
        except NotPrimitive:
            pass  # its own end planes are not the mapped ones: its faces tell
    for n_end in _end_normals(mesh):
        try:
            return _fit_along(mesh, unit_rows(n_end))
        except NotPrimitive as err:
            last = err  # the reason is the last end plane's (Unlikely: a quick test's)
    raise last


def _fit_along(mesh: Mesh, n_end: np.ndarray) -> Recognition:
    tol = mesh.tol
    h = mesh.v @ n_end
    values, level = levels(h, tol)
    if len(values) < 2:
        raise NotPrimitive("is flat")
    # Every level but the ends' and the apex's holds a ring of >= 3 side vertices.
    if mesh.quick and len(values) > len(mesh.v) // 3 + 5:
        raise Unlikely("its vertices lie on too many levels")
    tl = level[mesh.t]
    cap = (tl[:, 0] == tl[:, 1]) & (tl[:, 0] == tl[:, 2])
    side_v = vertices_of(mesh, ~cap)
    u, w = perpendicular(n_end)
    ends = [side_v[level[side_v] == lv] for lv in (0, len(values) - 1)]
    sizes = [
        np.ptp(mesh.v[r] @ np.stack([u, w], 1), axis=0).max() if len(r) > 1 else 0.0 for r in ends
    ]
    base_i = int(np.argmax(sizes))
    base, top = ends[base_i], ends[1 - base_i]
    if len(base) < 3:
        raise NotPrimitive("has no base ring")
    ellipse = conic_fit(np.stack([mesh.v[base] @ u, mesh.v[base] @ w], axis=1))
    if ellipse is None:
        raise NotPrimitive("its base ring is no ellipse")
    centre, q = ellipse
    (a0, a1), (b0, b1) = principal_axes(q)
    c1 = centre[0] * u + centre[1] * w + values[[0, -1][base_i]] * n_end
    # The section's semi-axes, each turned its main way: the same whichever way n_end was
    # (a rim's plane comes from an SVD, of either sign).
    a, b = _main_positive(np.stack([a0 * u + a1 * w, b0 * u + b1 * w]))
    if len(top) == 1:  # pointed: the apex
        apex = mesh.v[top[0]]
        ratio = 0.0
    else:
        ellipse_t = conic_fit(np.stack([mesh.v[top] @ u, mesh.v[top] @ w], axis=1))
        if ellipse_t is None:
            raise NotPrimitive("its top ring is no ellipse")
        ct, qt = ellipse_t
        ratio = float(np.sqrt(np.sqrt(np.linalg.det(q) / np.linalg.det(qt))))
        apex = ct[0] * u + ct[1] * w + values[[-1, 0][base_i]] * n_end
        if not 0 < ratio < 1 - 1e-4:
            raise NotPrimitive("its rings are of one size: a cylinder, not a cone")
    a, b = rounded_section(a, b, apex - c1)  # a right circular cone's, if nearly
    axes = np.stack([a, b, apex - c1], axis=1)
    if abs(np.linalg.det(axes)) < 1e-12 * np.abs(axes).max() ** 3:
        raise NotPrimitive("is degenerate")
    capped = bool(cap.any())
    shape = Cone("", c1, axes, ratio, capped)
    # A linked duplicate's canonical mesh is its own's, when the fits agree.
    known = mesh.mapped.same_fit(mesh, shape) if mesh.mapped is not None else None
    if known is not None:
        detail = known.detail
    else:
        s = (mesh.v - c1) @ np.linalg.inv(axes).T  # canonical coordinates
        _check_canonical(mesh, s, ratio, cap, level, side_v)
        fans = int(np.sum(np.hypot(s[:, 0], s[:, 1]) < ON_SURFACE))
        fill = "NOTHING" if not capped else ("TRIFAN" if fans > (ratio == 0) else "NGON")
        detail = {
            "mesh": "cone",
            "segments": len(base),
            "fill": fill,
            "pointed": ratio == 0,
            "vertices": len(mesh.v),
        }
    return Recognition(shape, deviation=affine_deviation(mesh, shape), detail=detail)


def vertices_of(mesh: Mesh, faces: np.ndarray) -> np.ndarray:
    """The vertices of the faces selected (sorted, as np.unique gives them)."""
    used = np.zeros(len(mesh.v), bool)
    used[mesh.t[faces]] = True
    return np.flatnonzero(used)


def _check_canonical(mesh: Mesh, s: np.ndarray, ratio: float, cap, level, side_v) -> None:
    """A frustum's mesh in canonical coordinates s: NotPrimitive if it is not one."""
    g = 1 - ratio
    rho = np.hypot(s[:, 0], s[:, 1])
    z = s[:, 2]
    if z.min() < -ON_SURFACE or z.max() > 1 + ON_SURFACE:
        raise NotPrimitive("has vertices beyond its ends")
    apex = (rho < ON_SURFACE) & (np.abs(z - 1) < ON_SURFACE) & (ratio == 0)
    on_side = np.abs(rho - (1 - g * z)) <= ON_SURFACE * 2
    if not np.all(on_side[side_v] | apex[side_v]):
        raise NotPrimitive("its side is not a cone's")
    cap_v = vertices_of(mesh, cap)
    flat = (np.abs(z[cap_v]) <= ON_SURFACE) | (np.abs(z[cap_v] - 1) <= ON_SURFACE)
    if not flat.all():
        raise NotPrimitive("has faces off its side and off its ends")
    tri = level[mesh.t[~cap]]
    if (max_rows(tri) - min_rows(tri)).max(initial=0) > 1:
        raise NotPrimitive("has side faces across its rings")
    ring_v = side_v[~apex[side_v]]  # the rings, level by level (the apex is none)
    _, ring = np.unique(level[ring_v], return_inverse=True)
    ang = ring_angles(s[ring_v, :2], ring, ring.max(initial=-1) + 1)
    if ang is None or not same_angles_rows(ang[0], ang[1:]).all():
        raise NotPrimitive("its rings are not one polygon, aligned")
    if not regular_polygon(ang[0]):
        raise NotPrimitive("its rings are not regular polygons")
    if cap.any():
        mesh.check_closed()
    else:
        loops = 1 if ratio == 0 else 2
        if len(mesh.boundary_loops()) != loops:
            raise NotPrimitive("is open where a cone is not")


def _cone_roots(a, b, c, wx, wy, wz, g, vz, ez, za):
    """The side's roots (t along E, inf where none) from the quadratic's terms and the
    cofactor W, as canonical_t forms them (in place: temporaries cost more than the
    arithmetic); z = vz + za + t ez in (0, 1) on the frustum."""
    gw = wx * wx
    gw += wy * wy
    np.sqrt(gw, out=gw)
    gw *= g
    az = np.abs(wz)
    disc = gw - az
    gw += az
    disc *= gw  # (g |W_xy| - |W_z|)(g |W_xy| + |W_z|)
    ok = disc > 0
    np.maximum(disc, 0, out=disc)
    np.sqrt(disc, out=disc)
    q = np.copysign(disc, b, out=disc)
    q += b
    np.negative(q, out=q)  # q = -b - sign(b) sqrt(disc)
    oz = vz + za
    out = []
    for t in (q / a, c / q):
        z = t * ez
        z += oz
        out.append(np.where(ok & (z > 0) & (z < 1), t, np.inf))
    return out


def _cone_caps(ratio, capped, oz, oxy, exy, ez):
    """The caps' crossings: the base (z = 0, radius 1) and the top (z = 1, radius s)."""
    if not capped:
        return []
    out = []
    for z_cap, r in ((0.0, 1.0), (1.0, ratio)):
        if r == 0:
            continue
        t = (z_cap - oz) / ez
        x, y = oxy[0] + t * exy[0], oxy[1] + t * exy[1]
        out.append(np.where(x * x + y * y < r * r, t, np.inf))
    return out


PARTS = np.array([SIDE, SIDE, BASE, TOP], dtype=np.int8)


def ortho_cone(m, ratio: float, capped: bool):
    """Parallel rays: the canonical origins relative to the apex, V = column part + row part;
    the direction E common, so A is one number and B and W are column plus row parts."""
    g = 1 - ratio
    za = 1 / g
    (vxc, vyc, ozc), (vxr, vyr, ozr) = m.cols, m.rows
    ex, ey, ez = m.d.tolist()
    a = ex * ex + ey * ey - g * g * ez * ez
    # b = vx ex + vy ey - g^2 (oz - za) ez and W = V x E, by linearity in V.
    bc, br = vxc * ex + vyc * ey - g * g * (ozc - za) * ez, vxr * ex + vyr * ey - g * g * ozr * ez
    wxc, wxr = vyc * ez - (ozc - za) * ey, vyr * ez - ozr * ey
    wyc, wyr = (ozc - za) * ex - vxc * ez, ozr * ex - vxr * ez
    wzc, wzr = vxc * ey - vyc * ex, vxr * ey - vyr * ex
    parts = PARTS if ratio > 0 else PARTS[:3]

    def kernel(rs, cs):
        vx, vy = vxc[None, cs] + vxr[rs, None], vyc[None, cs] + vyr[rs, None]
        oz = ozc[None, cs] + ozr[rs, None]
        vz = oz - za
        c = vx * vx + vy * vy - g * g * (vz * vz)
        b = bc[None, cs] + br[rs, None]
        w = [pc[None, cs] + pr[rs, None] for pc, pr in ((wxc, wxr), (wyc, wyr), (wzc, wzr))]
        cands = _cone_roots(a, b, c, *w, g, vz, ez, za)
        cands += _cone_caps(ratio, capped, oz, (vx, vy), (ex, ey), ez)
        t, which = first_positive(*cands)
        return t, parts[which] if len(cands) > 2 else np.int8(SIDE)

    return kernel


def persp_cone(m, ratio: float, capped: bool):
    """Rays from one origin f: V = f - apex common, E = L' a column part plus a row part
    per component, so A is quadratic in them and B and W = V x E are linear."""
    g = 1 - ratio
    za = 1 / g
    f = m.origin
    vx, vy, vz = float(f[0]), float(f[1]), float(f[2]) - za
    c = vx * vx + vy * vy - g * g * vz * vz
    comps = m.linear(np.eye(3))
    b_p = m.linear(np.array([[vx, vy, -g * g * vz]]))
    wedge = m.linear(np.array([[0.0, -vz, vy], [vz, 0.0, -vx], [-vy, vx, 0.0]]))
    parts = PARTS if ratio > 0 else PARTS[:3]

    def kernel(rs, cs):
        ex, ey, ez = (summed((comps[0][i], comps[1][i]), rs, cs) for i in range(3))
        a = ex * ex + ey * ey - g * g * (ez * ez)
        b = summed((b_p[0][0], b_p[1][0]), rs, cs)
        w = [summed((wedge[0][i], wedge[1][i]), rs, cs) for i in range(3)]
        cands = _cone_roots(a, b, c, *w, g, vz, ez, za)
        cands += _cone_caps(ratio, capped, f[2], (vx, vy), (ex, ey), ez)
        t, which = first_positive(*cands)
        return m.distance(t, rs, cs), parts[which] if len(cands) > 2 else np.int8(SIDE)

    return kernel
