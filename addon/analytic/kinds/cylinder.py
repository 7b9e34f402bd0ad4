"""Cylinder: end points C1, C2 and radius r (the seed's), capped or an open tube; and the
elliptic or oblique cylinder, any affine image of it ("cylinder" too in reports, its
params carrying its section).

The side by the closest approach in the plane across the axis (pbrt-v4 ``Cylinder``): a
ray parallel to the axis has a = 0 and never meets the side, on purpose; the caps are
tested as planes, so rays along the axis hit them. On a camera frame the same geometry
runs on the frame's column and row parts (``frame_kernel``). An elliptic cylinder is
the unit cylinder under its map (``affine``), intersected by the same kernel there.

Recognised from Blender's cylinder (NGON, TRIFAN or no caps) and the Geometry Nodes
one (rings along the side, rings in the caps): every vertex on a rim or in a cap plane,
the side's triangles between rim vertices tiling the inscribed prism, every candidate
axis tried (the first that fits may be wrong: a square tube fits along its sides too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import pixels
from ..pixels import Axes, Pinhole, summed
from ..recognise.mesh import (
    COARSEST,
    ON_SURFACE,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    Unlikely,
    circle_fit,
    conic_fit,
    level_counts,
    level_sizes,
    levels,
    perpendicular,
    principal_axes,
    regular_polygon,
    ring_angles,
    same_angles_rows,
)
from ..vec import (
    angle_deg,
    cross,
    cross_rows,
    diff_of_squares,
    dot,
    dot_rows,
    first_positive,
    length,
    norm,
    norm_rows,
    roots,
    unit_rows,
)
from .affine import (
    AffineKind,
    affine_deviation,
    axial_symmetry,
    face_deviation,
    image_ellipse_of,
    radial_bounds,
)
from .base import (
    Kind,
    MeshArrays,
    box_around,
    positive_length,
    spanning,
    transform,
    vec,
    vector_length,
)
from .resolution import Resolution, polygon_triangles, sagitta

SIDE, CAP1, CAP2 = 0, 1, 2  # parts: the side, the disc at c1, the disc at c2
# Blender's cylinder and cone take up to 10,000,000 vertices; suggestions stop well before.
MAX_SEGMENTS = 100_000
Z = np.array([0.0, 0.0, 1.0])
# Below this |axis x w| a cylinder counts as parallel to the rays (seed's second test).
PARALLEL_AXIS = 1e-9


@dataclass(frozen=True)
class Cylinder(Kind):
    name: str
    c1: np.ndarray
    c2: np.ndarray
    radius: float
    capped: bool = True
    key = "cylinder"
    kind = "cylinder"
    JSON = (
        {
            "c1": "[x, y, z]: the centre of one end",
            "c2": "[x, y, z]: the centre of the other",
            "radius": "r > 0",
            "capped": "true (default) or false: an open tube",
        },
        {
            "c1": "[x, y, z]: the centre of one end",
            "c2": "[x, y, z]: the centre of the other (an oblique cylinder: not square to "
            "the section)",
            "section": "[a, b]: the semi-axis vectors of its ends' ellipse",
            "capped": "true (default) or false: an open tube",
        },
    )
    _cache: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "c1", vec(self.c1, "c1"))
        object.__setattr__(self, "c2", vec(self.c2, "c2"))
        r = positive_length(self.radius, "radius")
        if np.array_equal(self.c1, self.c2):
            raise ValueError("c1 and c2 must differ")
        height = vector_length(self.c2 - self.c1, "height (|c2 - c1|)")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "capped", bool(self.capped))
        axis = (self.c2 - self.c1) / height
        a = cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 = a / length(a)
        basis = (e1, cross(axis, e1))
        for b in basis:
            b.flags.writeable = False  # shared by every caller
        ends, e1r = np.array((self.c1, self.c2)), e1 * r
        object.__setattr__(
            self,
            "_cache",
            {
                "height": height,
                "axis": axis,
                "across": basis,
                "corners": box_around(ends, e1r, cross(axis, e1r)),
                "sphere": ((self.c1 + self.c2) / 2, float(np.hypot(height / 2, r))),
            },
        )

    @property
    def height(self) -> float:
        return self._cache["height"]

    @property
    def axis(self) -> np.ndarray:
        """Unit vector from c1 to c2."""
        return self._cache["axis"]

    def across(self) -> np.ndarray:
        """A unit vector perpendicular to the axis (any one)."""
        return self._cache["across"][0]

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """across() and axis x across(): with the axis, a right-handed orthonormal basis."""
        return self._cache["across"]

    # -- parameters
    def params(self) -> dict:
        return {
            "c1": self.c1.tolist(),
            "c2": self.c2.tolist(),
            "radius": self.radius,
            "capped": self.capped,
        }

    @classmethod
    def read(cls, name, fields) -> Kind:
        capped = fields.flag("capped", True)
        c1, c2 = fields.vector("c1"), fields.vector("c2")
        if fields.has("section"):
            return EllipticCylinder.from_ends(name, c1, c2, fields.vectors("section", 2), capped)
        return cls(name, c1, c2, fields.number("radius"), capped)

    def describe(self) -> list[str]:
        return super().describe()[:-1] + ["capped" if self.capped else "open tube"]

    # -- bounds
    def corners(self) -> np.ndarray:
        return self._cache["corners"]

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        a, b = float(self.c1 @ axis), float(self.c2 @ axis)
        if bounds == "exercise":
            reach = self.radius
        else:
            # An end disc of unit normal k reaches r*sin(angle(k, axis)) = r*|k x axis|.
            reach = self.radius * length(cross(self.axis, axis))
        return min(a, b) - reach, max(a, b) + reach

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        return self._cache["sphere"]

    def image_disc(self, u, v, w, bounds):
        tilt = length(cross(self.axis, w))
        if tilt > PARALLEL_AXIS:
            return None
        mid = (self.c1 + self.c2) / 2
        # Exactly r when parallel; a hair larger keeps a barely tilted axis conservative.
        return np.array([mid @ u, mid @ v]), self.radius + self.height / 2 * tilt

    # -- intersection
    @staticmethod
    def pack(shapes) -> dict:
        return {
            "c1": np.array([s.c1 for s in shapes]).T.reshape(3, -1),
            "axis": np.array([s.axis for s in shapes]).T.reshape(3, -1),
            "height": np.array([s.height for s in shapes]),
            "radius": np.array([s.radius for s in shapes]),
            "capped": np.array([s.capped for s in shapes]),
        }

    @staticmethod
    def hit(p, o, d):
        return cylinder_t(o, d, p["c1"], p["axis"], p["height"], p["radius"], p["capped"])

    @staticmethod
    def surface(p, x, part, out=None):
        return cylinder_surface(x, p["c1"], p["axis"], p["height"], p["radius"], part, out)

    def frame_kernel(self, axes, pin, how, block, reach, test):
        if axes is not None:
            if reach[0] - axes.z >= self.bounding_sphere()[1]:
                return ortho_cylinder(axes, self)
            return None
        f = pin.origin - self.c1
        z, rho = f @ self.axis, length(f - (f @ self.axis) * self.axis)
        margin = 1e-9 * (1 + self.height + self.radius)
        if rho <= self.radius + margin and -margin <= z <= self.height + margin:
            return None  # the camera inside (or on) the cylinder: generic kernel
        return persp_cylinder(pin, self), False

    # -- comparison
    @property
    def closed(self) -> bool:
        return self.capped

    def surface_parts(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        k, h, r = self.axis, self.height, self.radius
        rel = p - self.c1
        z = rel @ k
        radial = rel - z[:, None] * k
        rho = np.linalg.norm(radial, axis=1)
        beyond = np.maximum(np.maximum(-z, z - h), 0)  # past the ends, along the axis
        side = np.hypot(rho - r, beyond)
        side_n = unit_rows(np.where(rho[:, None] > 0, radial, self.across()))
        if not self.capped:
            return side[:, None], side_n[:, None, :]
        out = np.maximum(rho - r, 0)  # outside the discs' rim
        dist = np.stack([side, np.hypot(z, out), np.hypot(z - h, out)], axis=1)
        normals = np.stack([side_n, np.broadcast_to(-k, p.shape), np.broadcast_to(k, p.shape)], 1)
        return dist, normals

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not self.capped:
            return np.zeros(len(p), bool)
        rel = p - self.c1
        z = rel @ self.axis
        rho = np.linalg.norm(rel - z[:, None] * self.axis, axis=1)
        return (z > 0) & (z < self.height) & (rho < self.radius)

    def offset(self, distance, shell=False) -> Cylinder:
        """Grown or shrunk by ``distance`` in radius and, unless an open tube's ``shell``,
        at both ends."""
        k = self.axis
        d = 0.0 if shell and not self.capped else max(distance, -0.49 * self.height)
        r = max(self.radius + distance, 1e-6 * self.radius)
        return Cylinder(self.name, self.c1 - d * k, self.c2 + d * k, r, self.capped)

    def curvature_radius(self) -> float:
        return self.radius

    def as_affine(self) -> EllipticCylinder:
        e1, e2 = self.basis()
        return EllipticCylinder(
            self.name,
            self.c1,
            np.stack([e1 * self.radius, e2 * self.radius, self.c2 - self.c1], axis=1),
            self.capped,
        )

    # -- meshes
    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        quick_topology(mesh)
        linked = linked_prism(mesh)
        if linked is not None and linked[1] > 1e-2:
            raise NotPrimitive("is an elliptic or oblique cylinder")
        reason = "its vertices are not on a cylinder's rims and ends"
        cands = axis_candidates(mesh)
        plausible = few_levels(mesh.v, mesh.tol, cands) if mesh.quick else [True] * len(cands)
        for k, ok in zip(cands, plausible, strict=True):  # every candidate: the first may fail
            if linked is not None and abs(k @ linked[0]) < 1 - 1e-6:
                ok = False  # not its axis: that fails
            if not ok:
                reason = None
                continue
            try:
                return fit_cylinder(mesh, k)
            except NotPrimitive as err:
                reason = str(err)
        raise NotPrimitive(reason) if reason else Unlikely("its vertices lie on too many levels")

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if self.capped else "NOTHING")
        verts, faces = cylinder_mesh(segments, fill, 1.0)
        m = np.eye(3)
        # Along a world axis the mesh is turned by permuting its coordinates, which is exact
        # (a rotation of 90 degrees is not: cos(pi/2) is -4.4e-8 in float32).
        along = np.flatnonzero(self.axis)
        if len(along) == 1:
            i, sign = int(along[0]), float(np.sign(self.axis[along[0]]))
            others = [a for a in range(3) if a != i]
            m = np.zeros((3, 3))
            m[i, 2], m[others[0], 0], m[others[1], 1] = sign, 1, sign  # a proper turn
        else:
            e1, e2 = self.basis()
            m = np.stack([e1, e2, self.axis], axis=1)
        scale = np.diag([self.radius, self.radius, self.height / 2])
        mid = (self.c1 + self.c2) / 2
        return MeshArrays(
            verts,
            faces,
            transform(m @ scale, mid),
            {"mesh": "cylinder", "segments": segments, "fill": fill},
        )

    # -- mesh resolution
    def resolution_levels(self, detail):
        return range(3, MAX_SEGMENTS + 1)

    def resolution_at(self, level, detail):
        """The sagitta r (1 - cos(pi / n)) of the rims' polygon, the side's face normals
        pi / n off the exact ones at the rims (the caps are flat: exact)."""
        return Resolution(
            "cylinder",
            {"segments": level},
            tube_triangles(level, detail),
            sagitta(self.radius, level),
            180.0 / level,
        )

    def resolution_now(self, detail):
        return self.resolution_at(detail["segments"], detail) if "segments" in detail else None

    def triangles_now(self, detail):
        return tube_triangles_now(detail)


@dataclass(frozen=True)
class EllipticCylinder(AffineKind):
    """The unit cylinder (x^2 + y^2 <= 1, 0 <= z <= 1) under origin + axes s: an elliptic
    section (axes' x and y columns) and an axis c2 - c1 (their z column) oblique to it."""

    capped: bool = True
    key = "elliptic_cylinder"
    kind = "cylinder"
    CANONICAL_CORNERS = box_around(
        np.array([[0.0, 0, 0], [0, 0, 1]]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "capped", bool(self.capped))
        spanning(self.axes.T, "axes")

    @classmethod
    def from_ends(cls, name, c1, c2, section, capped=True) -> EllipticCylinder:
        c1, c2 = vec(c1, "c1"), vec(c2, "c2")
        a, b = spanning(np.asarray(section, float), "section")
        if np.array_equal(c1, c2):
            raise ValueError("c1 and c2 must differ")
        vector_length(c2 - c1, "height (|c2 - c1|)")
        return cls(name, c1, np.stack([a, b, c2 - c1], axis=1), capped)

    @property
    def c1(self) -> np.ndarray:
        return self.origin

    @property
    def c2(self) -> np.ndarray:
        return self.origin + self.axes[:, 2]

    def params(self) -> dict:
        return {
            "c1": self.c1.tolist(),
            "c2": self.c2.tolist(),
            "section": self.axes[:, :2].T.tolist(),
            "capped": self.capped,
        }

    def describe(self) -> list[str]:
        return super().describe()[:-1] + [
            "capped" if self.capped else "open tube",
            "elliptic or oblique section",
        ]

    def extra(self) -> dict:
        return {"capped": self.capped}

    def tight_extent(self, axis):
        a = self.axes.T @ axis  # along the axis: the section's reach and the ends
        reach = float(np.hypot(a[0], a[1]))
        ends = (float(self.c1 @ axis), float(self.c2 @ axis))
        return min(ends) - reach, max(ends) + reach

    def bounding_sphere(self):
        """About the axis's midpoint m: a rim point m -+ h/2 + e (e in the section's plane, |e|
        at most its largest semi-axis) is within sqrt(|h|^2/4 + |e|^2 + |P h| |e|) of m, P
        the projection onto that plane."""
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
        tilt = length(cross(unit_rows(h), w))
        if bounds != "tight" or tilt > PARALLEL_AXIS:
            return None
        mid = self.origin + h / 2
        return image_ellipse_of(mid, self.axes[:, :2].T, u, v, grow=length(h) / 2 * tilt)

    def frame_kernel(self, axes, pin, how, block, reach, test):
        """The unit cylinder's kernels on the frame seen in its canonical space (``pixels``)."""
        m = pixels.mapped(self.inv, self.origin, axes, pin)
        unit = _unit_cylinder(self.capped)
        if axes is not None:
            if reach[0] - axes.z < self.bounding_sphere()[1]:
                return None
            kernel = ortho_cylinder(m.axes, unit)
            if kernel is None:
                return None
            return lambda rs, cs: _scaled(kernel(rs, cs), 1.0 / m.stretch)
        f = m.origin
        margin = 1e-9
        if np.hypot(f[0], f[1]) <= 1 + margin and -margin <= f[2] <= 1 + margin:
            return None  # the camera inside (or on) it: generic kernel
        return persp_cylinder(m, unit), False

    @staticmethod
    def canonical_t(p, o, d):
        z = np.array([[0.0], [0.0], [1.0]]).reshape((3,) + (1,) * (np.ndim(o) - 1))
        return cylinder_t(o, d, np.zeros_like(z), z, 1.0, 1.0, p["capped"])

    LINEAR_PARTS = (True, False, False)  # the side, the disc at c1, the disc at c2

    def normal_forms(self):
        zero = np.zeros((3, 3))
        return [
            (np.diag([1.0, 1.0, 0.0]), np.zeros(3)),
            (zero, np.array([0.0, 0, -1])),
            (zero, np.array([0.0, 0, 1])),
        ]

    def canonical_parts(self, s):
        return _unit_cylinder(self.capped).surface_parts(s)

    def canonical_contains(self, s):
        return _unit_cylinder(self.capped).contains(s)

    @classmethod
    def symmetry(cls, n):
        return axial_symmetry(n, flip=True)

    def gap_bounds(self, tri, part):
        caps = ((0.0, 1.0, (0.0, 0, -1)), (1.0, 1.0, (0.0, 0, 1))) if self.capped else ()
        return radial_bounds(tri, part, self.inv, 0.0, ("side", *caps))

    @property
    def closed(self) -> bool:
        return self.capped

    def offset(self, distance, shell=False) -> EllipticCylinder:
        # Each canonical direction grown by distance / (its world length): a shell at
        # least ``distance`` thick where the section is widest, to first order.
        a = self.axes
        lengths = np.linalg.norm(a, axis=0)
        grow = 1 + distance / lengths[:2].min()
        grow = max(grow, 1e-6)
        if shell and not self.capped:
            return EllipticCylinder(self.name, self.origin, a * [grow, grow, 1.0], self.capped)
        ends = max(distance, -0.49 * lengths[2]) / lengths[2]
        axes = a * [grow, grow, 1 + 2 * ends]
        return EllipticCylinder(self.name, self.origin - ends * a[:, 2], axes, self.capped)

    def curvature_radius(self) -> float:
        s = np.linalg.svd(self.axes[:, :2], compute_uv=False)
        return float(s[-1] ** 2 / s[0])  # an ellipse's tightest: b^2 / a

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return fit_affine_cylinder(mesh)

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if self.capped else "NOTHING")
        verts, faces = cylinder_mesh(segments, fill, 1.0)
        verts = verts * [1, 1, 0.5] + [0, 0, 0.5]  # z from 0 to 1, as the canonical shape
        return MeshArrays(
            verts,
            faces,
            transform(self.axes, self.origin),
            {"mesh": "cylinder", "segments": segments, "fill": fill},
        )

    # -- mesh resolution
    def resolution_levels(self, detail):
        return range(3, MAX_SEGMENTS + 1)

    def resolution_at(self, level, detail):
        """The unit cylinder's side faces under the map: each face's sagitta 1 - cos(pi / n)
        stretched, its normal against the exact ones at its rims (``face_deviation``)."""
        phi = 2 * np.pi * np.arange(level + 1) / level
        rim = np.c_[np.cos(phi), np.sin(phi), np.zeros(level + 1)]
        face_n = unit_rows((rim[:-1] + rim[1:]) / 2)
        gap = np.full(level, 1 - np.cos(np.pi / level))
        worst, spread = face_deviation(self.inv, gap, face_n, np.stack([rim[:-1], rim[1:]], 1))
        return Resolution(
            "cylinder", {"segments": level}, tube_triangles(level, detail), worst, spread
        )

    def resolution_now(self, detail):
        return self.resolution_at(detail["segments"], detail) if "segments" in detail else None

    def triangles_now(self, detail):
        return tube_triangles_now(detail)


_UNIT = {}


def _scaled(hit, factor: float):
    t, part = hit
    return t * factor, part


def _unit_cylinder(capped: bool) -> Cylinder:
    if capped not in _UNIT:
        _UNIT[capped] = Cylinder("unit", (0, 0, 0), (0, 0, 1), 1.0, capped)
    return _UNIT[capped]


# -- kernels ------------------------------------------------------------------------


def cylinder_t(o, d, c1, axis, height, radius, capped):
    """First hit with a finite cylinder: its side, and its end discs where capped."""
    f = o - c1
    fz, dz = dot(f, axis), dot(d, axis)
    fp = f - fz * axis  # components perpendicular to the axis
    dp = d - dz * axis
    a = dot(dp, dp)  # 0 for a ray parallel to the axis: it never meets the side
    b = dot(fp, dp)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = diff_of_squares(radius, norm(fp - (b / a) * dp))
        k = diff_of_squares(norm(fp), radius)
        sides = []
        for t in roots(b, a, disc, k):
            z = fz + t * dz
            sides.append(np.where((a > 0) & (disc > 0) & (z > 0) & (z < height), t, np.inf))
        caps = []
        for z_cap in (0.0, height):
            t = (z_cap - fz) / dz  # +-inf or NaN when dz = 0: never a hit below
            rho = fp + t * dp
            inside = dot(rho, rho) < radius * radius
            caps.append(np.where(capped & inside, t, np.inf))
        t, which = first_positive(sides[0], sides[1], caps[0], caps[1])
    part = np.array([SIDE, SIDE, CAP1, CAP2], dtype=np.int8)[which]
    return t, part


def cylinder_surface(p, c1, k, height, r, part, out=None):
    """Point snapped onto the part that was hit (side or end disc; into ``out`` if given)
    and its outward normal. Worked in place: temporaries cost more than the arithmetic."""
    radial = np.subtract(p, c1)
    z = dot(radial, k)
    radial -= z * k
    on_side = part == SIDE
    on_cap1 = part == CAP1
    n = radial / r  # length about 1 on the side
    with np.errstate(invalid="ignore", divide="ignore"):  # a cap's centre: replaced below
        length2 = n[0] * n[0]
        length2 += n[1] * n[1]
        length2 += n[2] * n[2]
        np.sqrt(length2, out=length2)
        n /= length2
    on_axis = on_side & (length2 == 0)
    if on_axis.any():  # a side hit rounded onto the axis (from 2^53 radii away): any radius
        ks = np.broadcast_to(k, n.shape)[:, on_axis]
        e = np.where(np.abs(ks[0]) < 0.9, np.array([[1.0], [0], [0]]), np.array([[0], [1.0], [0]]))
        e -= dot(e, ks) * ks
        n[:, on_axis] = e / norm(e)
    np.copyto(radial, n * r, where=on_side)  # on the side: snapped to the radius
    np.copyto(n, np.where(on_cap1, -1.0, 1.0) * k, where=~on_side)  # on a cap: its normal
    z_snap = np.where(on_side, z, np.where(on_cap1, 0.0, height))
    point = np.multiply(k, z_snap, out=out)
    point += c1
    point += radial
    return point, n


# Rays this close to parallel to a cylinder's axis (|axis x w|^2) go to the generic kernel.
ALONG_AXIS = 1e-6


def side(q, a, z0, dz, h, disc):
    """A root t = q / a of a cylinder's side where the ray meets it at 0 < z < h, else inf."""
    t = q / a
    z = z0 + t * dz
    return np.where((disc > 0) & (z > 0) & (z < h) & (t > 0), t, np.inf)


def ortho_cylinder(axes: Axes, cyl: Cylinder):
    """Near hit of parallel rays with a cylinder wholly in front of the camera's plane, as
    f(rs, cs) -> (t, part), or None when the rays run (nearly) along its axis.

    With dp the part of w across the axis (a = |dp|^2), the ray line passes the axis line
    at the signed distance s = f.n (n the unit normal to both) and the side's roots are
    t = (-b -+ sqrt(a (r^2 - s^2))) / a with b = f.dp; the entry cap's t is (z_cap - f.k) / dz
    and the ray is inside that disc when |b + a t| < sqrt(a (r^2 - s^2)). s, b, f.k and the
    cap's t and b + a t are all a column part plus a row part. An outside origin enters
    through the near root or through the entry cap; an open tube may also be met from
    inside, at the far root.
    """
    k, r, h = cyl.axis, cyl.radius, cyl.height
    dz = float(k @ axes.w)
    dp = axes.w - dz * k
    a = float(dp @ dp)
    if a < ALONG_AXIS:
        return None
    n = cross(k, dp)
    n /= length(n)
    along = np.array((n, -dp, k))  # s, -b and z: column and row parts
    (s_c, nb_c, z_c), (s_r, nb_r, z_r) = along @ (axes.cols - cyl.c1[:, None]), along @ axes.rows
    caps = cyl.capped and dz != 0
    if caps:
        z_cap, code = (0.0, CAP1) if dz > 0 else (h, CAP2)
        tc_c, tc_r = (z_cap - z_c) / dz, -z_r / dz
        u_c, u_r = a * tc_c - nb_c, a * tc_r - nb_r  # b + a t at the cap

    def kernel(rs: slice, cs: slice):
        s = s_c[None, cs] + s_r[rs, None]
        disc = (r - s) * (r + s)
        root = np.sqrt(a * disc)  # NaN where the line misses the tube
        nb, z0 = nb_c[None, cs] + nb_r[rs, None], z_c[None, cs] + z_r[rs, None]
        t = side(nb - root, a, z0, dz, h, disc)
        if not cyl.capped:
            return np.fmin(t, side(nb + root, a, z0, dz, h, disc)), np.int8(SIDE)
        if not caps:
            return t, np.int8(SIDE)
        tc = tc_c[None, cs] + tc_r[rs, None]
        cap = (np.abs(u_c[None, cs] + u_r[rs, None]) < root) & (tc > 0) & (tc < t)
        return np.where(cap, tc, t), np.where(cap, np.int8(code), np.int8(SIDE))

    return kernel


def persp_cylinder(pin: Pinhole, cyl: Cylinder):
    """Near hit of rays from one origin outside a cylinder, as f(rs, cs) -> (t, part).

    The geometry of ortho_cylinder() with the origin shared and in units of |L|: the
    part of L across the axis (a = its squared length, from two perpendiculars: no
    cancellation), b = f.L - (f.k) dz, s sqrt(a) = L.(f x k) (a triple product) and dz
    are each a column part plus a row part; t = t_L |L|. Only the cap facing the origin
    can be entered (none when the origin lies between the caps' planes).
    """
    k, r, h = cyl.axis, cyl.radius, cyl.height
    f = pin.origin - cyl.c1
    fz = float(f @ k)
    along = np.array((*cyl.basis(), k, fz * k - f, cross(f, k)))
    p1, p2, dz_p, nb_p, ss_p = zip(*pin.linear(along), strict=True)
    cap = None
    if cyl.capped and fz < 0:
        cap = (0.0 - fz, CAP1)
    elif cyl.capped and fz > h:
        cap = (h - fz, CAP2)

    def kernel(rs: slice, cs: slice):
        u1, u2 = summed(p1, rs, cs), summed(p2, rs, cs)
        a = u1 * u1 + u2 * u2
        dz, nb, ss = summed(dz_p, rs, cs), summed(nb_p, rs, cs), summed(ss_p, rs, cs)
        ra = np.sqrt(a) * r
        adisc = (ra - ss) * (ra + ss)  # a (r^2 - s^2)
        part = np.int8(SIDE)
        root = np.sqrt(adisc)
        t = side(nb - root, a, fz, dz, h, adisc)
        if not cyl.capped:
            t = np.fmin(t, side(nb + root, a, fz, dz, h, adisc))
        elif cap is not None:
            tc = cap[0] / dz
            inside = (np.abs(a * tc - nb) < root) & (tc > 0) & (tc < t)
            t = np.where(inside, tc, t)
            part = np.where(inside, np.int8(cap[1]), part)
        return pin.distance(t, rs, cs), part

    return kernel


# -- meshes -------------------------------------------------------------------------


def tube_triangles_now(detail: dict) -> int | None:
    """The triangles of the mesh a cylinder (right or elliptic) was read from."""
    return tube_triangles(detail["segments"], detail) if "segments" in detail else None


def tube_triangles(segments: int, detail: dict) -> int:
    """Blender's cylinder of ``segments``: the side's quads and the caps as ``detail`` has
    them filled (NGON when it does not say)."""
    fill = detail.get("fill", "NGON")
    return 2 * segments + (2 * polygon_triangles(segments, fill) if fill != "NOTHING" else 0)


def cylinder_mesh(segments: int, fill: str, radius: float) -> tuple[np.ndarray, list]:
    """Blender's cylinder: rings of ``segments`` at z = -1 and 1, caps NGON, TRIFAN or none."""
    phi = np.arange(segments) * 2 * np.pi / segments
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
    verts = [np.c_[ring, np.full(segments, -1.0)], np.c_[ring, np.ones(segments)]]
    faces = [
        (j, (j + 1) % segments, segments + (j + 1) % segments, segments + j)
        for j in range(segments)
    ]
    if fill == "NGON":
        faces += [tuple(range(segments))[::-1], tuple(range(segments, 2 * segments))]
    elif fill == "TRIFAN":
        hubs = 2 * segments
        verts.append(np.array([[0.0, 0, -1], [0.0, 0, 1]]))
        faces += [((j + 1) % segments, j, hubs) for j in range(segments)]
        faces += [(segments + j, segments + (j + 1) % segments, hubs + 1) for j in range(segments)]
    return np.vstack(verts), faces


def axis_candidates(mesh: Mesh) -> list[np.ndarray]:
    """Directions one of which is a cylinder's axis: a cap's normal, or the cross product
    of two side normals."""
    n0 = mesh.normal[0]
    dots = np.abs(mesh.normal @ n0)
    cands = [n0]
    for j in (int(np.argmin(dots)), int(np.argmax(dots < 0.99))):
        cands.append(mesh.normal[j])
        c = cross(n0, mesh.normal[j])  # np.cross's bits
        if math.sqrt(float(c @ c)) > 1e-6:  # np.linalg.norm's
            cands.append(unit_rows(c))
    return cands


def fit_cylinder(
    mesh: Mesh, k: np.ndarray, deviation: bool = True, known: Recognition | None = None
) -> Recognition:
    """The cylinder with axis k the mesh is, or NotPrimitive; with its deviation unless
    not asked (of a canonical mesh: only whether it is too coarse matters). ``known``: the
    same fit of the same mesh under another affine map (a linked duplicate's own mesh in
    its canonical frame): only the parameters are worked, its checks and detail hold."""
    tol = mesh.tol
    u, w = perpendicular(k)
    v = mesh.v
    z = v @ k
    xy = np.stack([v @ u, v @ w], axis=1)
    lo, hi = z.min(), z.max()
    if hi - lo <= tol:
        raise NotPrimitive("is flat along the axis")
    centre = circle_fit(xy)
    rel = xy - centre
    rho = np.sqrt(rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1])
    rim = rho >= rho.max() * (1 - ON_SURFACE)
    r = float(rho[rim].mean())  # the rims' radius, with their rounding averaged out
    if known is not None:
        tri_z = np.take(z, mesh.t)
        capped = bool(((np.abs(tri_z - lo) <= tol).all(axis=1)).any())
        axis_point = centre[0] * u + centre[1] * w
        if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the axis's main direction
            k, lo, hi = -k, -hi, -lo
        return Recognition(
            Cylinder("", axis_point + lo * k, axis_point + hi * k, r, capped), detail=known.detail
        )
    at_end = (np.abs(z - lo) <= tol) | (np.abs(z - hi) <= tol)
    if not np.all(rim | at_end):
        raise NotPrimitive("has vertices off its side and off its ends")
    values, level = levels(z[rim], tol)
    if abs(values[0] - lo) > tol or abs(values[-1] - hi) > tol:
        raise NotPrimitive("its side does not reach both ends")
    ang = ring_angles(rel[rim], level, len(values))  # (rings, segments), each sorted
    if ang is None or ang.shape[1] < 3 or not same_angles_rows(ang[0], ang[1:]).all():
        raise NotPrimitive("its rings are not one polygon, aligned")
    if not regular_polygon(ang[0]):  # five points are on some ellipse: a bevelled box's
        raise NotPrimitive("its rims are not regular polygons")
    rings, segments = ang.shape
    tri_z = z[mesh.t]
    off_lo, off_hi = np.abs(tri_z - lo) > tol, np.abs(tri_z - hi) > tol
    cap_lo = ~(off_lo[:, 0] | off_lo[:, 1] | off_lo[:, 2])
    cap_hi = ~(off_hi[:, 0] | off_hi[:, 1] | off_hi[:, 2])
    side = ~(cap_lo | cap_hi)
    if not rim[mesh.t[side]].all():
        raise NotPrimitive("has side faces off the rims (a cone, or another solid)")
    gaps = np.diff(np.concatenate([ang[0], ang[0][:1] + 2 * np.pi]))
    polygon = 0.5 * r * r * np.sin(gaps).sum()  # the inscribed rim polygon
    perimeter = 2 * r * np.sin(gaps / 2).sum()
    side_area = mesh.area2[side].sum() / 2
    if abs(side_area - perimeter * (hi - lo)) > ON_SURFACE * side_area:
        raise NotPrimitive("its side is not the prism between the rims")
    caps = [bool(c.any()) for c in (cap_lo, cap_hi)]
    if all(caps):
        for cap in (cap_lo, cap_hi):
            if abs(mesh.area2[cap].sum() / 2 - polygon) > ON_SURFACE * polygon:
                raise NotPrimitive("a cap does not cover its rim")
        mesh.check_closed()
    elif not any(caps):
        if not np.all(rim) or rings < 2:
            raise NotPrimitive("has end vertices but no caps")
        if mesh.topology.boundary_edges != 2 * segments or mesh.euler != 0:
            raise NotPrimitive("is not an open tube")
    else:
        raise NotPrimitive("is capped at one end only")
    # Deviation from the ideal surface, from the side faces (the caps are flat, exact).
    axis_point = centre[0] * u + centre[1] * w
    side_n = mesh.normal[side]
    corners = np.take(v, mesh.t[side], axis=0) - axis_point  # (s, 3, 3)
    depth = np.abs(np.einsum("ij,ij->i", side_n, corners[:, 0]))  # axis to face plane
    sagitta = float(np.maximum(r - depth, 0).max())
    if sagitta > COARSEST * r * (1 + 1e-6):
        raise NotPrimitive("too coarse to stand for a cylinder")
    dev = None
    if deviation:
        radial = unit_rows(corners - (corners @ k)[..., None] * k)
        outward = np.where(dot_rows(side_n, radial[:, 0]) < 0, -1.0, 1.0)[:, None] * side_n
        spread = float(angle_deg(outward[:, None, :], radial).max())
        poke = float(np.maximum(rho[rim] - r, 0).max())
        dev = Deviation(sagitta, poke, spread)
    if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the axis's main direction
        k, lo, hi = -k, -hi, -lo
    c1, c2 = axis_point + lo * k, axis_point + hi * k
    if all(caps):
        fans = int(np.sum(~rim & (rho <= tol)))
        fill = "TRIFAN" if fans == 2 and len(v) == 2 * segments + 2 else "NGON"
    else:
        fill = "NOTHING"
    detail = {"mesh": "cylinder", "segments": segments, "fill": fill}
    if rings > 2 or (all(caps) and fill == "NGON" and len(v) > 2 * segments):
        detail["vertices"] = len(v)  # rings along the side or inside the caps
    return Recognition(Cylinder("", c1, c2, r, all(caps)), deviation=dev, detail=detail)


def generator_candidates(mesh: Mesh) -> tuple[list[np.ndarray], np.ndarray]:
    """Directions that most faces are parallel to (a cylinder's or a prism's generator),
    best first: cross products of pairs of face normals, ranked by how many faces hold them;
    and (T, candidates) which faces hold each."""
    n = mesh.normal
    picks = n[np.unique(np.linspace(0, len(n) - 1, min(len(n), 12)).astype(int))]
    # Pairs a < b only: (b, a) gives -(a x b), a near duplicate that comes later.
    a, b = np.triu_indices(len(picks), 1)
    pairs = cross_rows(picks[a], picks[b])
    size = norm_rows(pairs)
    big = size > 1e-3
    cands = np.concatenate([pairs[big] / size[big, None], axis_candidates(mesh)])
    # Of directions within 1e-9 (in |cos|) of one kept before, only the first is kept.
    cands = cands[first_of_each(np.abs(cands @ cands.T) > 1 - 1e-9)]
    holds = np.abs(n @ np.ascontiguousarray(cands.T)) < 1e-6
    counts = np.count_nonzero(holds, axis=0)
    order = [i for i in np.argsort(-counts, kind="stable").tolist() if counts[i] >= 6]
    return [cands[i] for i in order], holds[:, order]


def first_of_each(near: np.ndarray) -> list[int]:
    """Indices kept going through them in order, each kept unless near[i, j] for a j kept
    before it: when no index is near only to dropped ones (nearness transitive, as for
    directions apart by rounding), those near no earlier one at all."""
    earlier = np.tril(near, -1)
    plain = ~earlier.any(axis=1)
    if earlier[:, plain].any(axis=1)[~plain].all():
        return np.flatnonzero(plain).tolist()
    kept: list[int] = []
    for i in range(len(near)):
        if not near[i, kept].any():
            kept.append(i)
    return kept


def linked_prism(mesh: Mesh) -> tuple[np.ndarray, float] | None:
    """For a linked duplicate whose own mesh is a cylinder (or an elliptic one) of 5 sides
    or more: the unit direction of its own axis under the object's map, and how far that
    image is from a right circular cylinder (the largest of its section's relative
    difference of lengths and its |cosines| between section and axis). A regular prism of
    5 sides or more fits fit_cylinder along its axis only, and only when its image is
    round within ON_SURFACE (its rim then holds every rim vertex): its own mesh's verdict
    decides the rest. None for any other mesh."""
    if mesh.mapped is None:
        return None
    own = mesh.linked.own
    if not isinstance(own.shape, (Cylinder, EllipticCylinder)) or own.detail["segments"] < 5:
        return None
    axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.affine_axes
    lengths = np.sqrt(np.einsum("ij,ij->j", axes, axes))
    u = axes / lengths
    skew = np.abs(u.T @ u - np.eye(3))[[0, 0, 1], [1, 2, 2]].max()
    return u[:, 2], float(max(abs(lengths[0] / lengths[1] - 1), skew))


def quick_topology(mesh: Mesh) -> None:
    """Unlikely unless the topology is a capped cylinder's (closed, genus 0) or an open
    tube's (Euler characteristic 0, with a boundary), as fit_cylinder requires."""
    top = mesh.topology
    if mesh.quick and not (top.closed or (top.euler == 0 and top.boundary_edges)):
        raise Unlikely("its topology is neither a capped cylinder's nor an open tube's")


def few_levels(v: np.ndarray, tol: float, axes: list[np.ndarray]) -> np.ndarray:
    """Per candidate axis, whether the points v lie on few enough levels along it for
    fit_cylinder to accept it: every vertex on a rim ring or at an end, each ring of
    ``segments`` >= 3 vertices, so at most V / 3 levels (a few more for rounding), each
    of 3 vertices or more."""
    count, smallest = level_sizes(v @ np.array(axes).T, tol)
    return (count <= len(v) // 3 + 4) & (smallest >= 3)


def fit_affine_cylinder(mesh: Mesh) -> Recognition:
    """An elliptic or oblique cylinder: the mesh mapped to a right circular one by the
    affine map its rims give (an ellipse in each end plane, joined along the side)."""
    reason = "its vertices are on no affine image of a cylinder"
    try:
        quick_topology(mesh)
    except Unlikely:
        raise NotPrimitive(reason) from None
    linked = linked_prism(mesh)
    if linked is not None:  # a copy's: its own mesh's generator, mapped, first
        found = _fit_along_generator(mesh, linked[0], np.abs(mesh.normal @ linked[0]) < 1e-6)
        if found is not None:
            return found
    cands, holds = generator_candidates(mesh)
    for k, side in zip(cands[:12], holds.T, strict=False):  # the side's faces hold k
        found = _fit_along_generator(mesh, k, side)
        if found is not None:
            return found
    raise NotPrimitive(reason)


def _fit_along_generator(mesh: Mesh, k: np.ndarray, side: np.ndarray) -> Recognition | None:
    """fit_affine_cylinder with the side's generator k (unit), held by the faces ``side``;
    None if the mesh is no such cylinder.

    A candidate from two faces' normals is off by their single-precision rounding (a
    small sheared cylinder's thin side faces: 1e-5), so that some side faces do not hold
    it to 1e-6: it is refined to the direction all the faces that hold it to 1e-3 are
    closest to parallel to (least squares), and the side is the faces that hold that to
    1e-4 (an end face is held to no better than 1e-3: checked below)."""
    loose = np.abs(mesh.normal @ k) < 1e-3
    if side.sum() < loose.sum() and loose.sum() >= 6:
        refined = np.linalg.svd(mesh.normal[loose], full_matrices=False)[2][-1]
        k = refined * np.sign(refined @ k)
        side = np.abs(mesh.normal @ k) < 1e-4
    if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the generator's main direction
        k = -k
    if side.all():  # an open tube: the rims' plane gives the ends
        loops = mesh.boundary_loops()
        if len(loops) != 2:
            return None
        n_end = plane_normal(mesh.v[loops[0]])
    else:
        n_end = mesh.normal[np.argmin(side)]  # the first face off the side
    if abs(n_end @ k) < 1e-3:
        return None
    n_end = n_end * np.sign(n_end @ k)
    h = mesh.v @ n_end
    lo, hi = h.min(), h.max()
    # In the canonical frame the vertices lie on few levels of z = (h - lo) / (hi - lo)
    # (fit_cylinder's test, its tolerance at most 2e-4 there: the unit rims span 2).
    if mesh.quick and level_counts(h, 2.1e-4 * (hi - lo)) > len(h) // 3 + 4:
        return None
    rim = np.unique(mesh.t[side])
    base = rim[np.abs(h[rim] - lo) <= mesh.tol]
    if len(base) < 3:
        return None
    u, w = perpendicular(n_end)
    ellipse = conic_fit(np.stack([mesh.v[base] @ u, mesh.v[base] @ w], axis=1))
    if ellipse is None:
        return None
    centre, q = ellipse
    (a0, a1), (b0, b1) = principal_axes(q)
    c1 = centre[0] * u + centre[1] * w + lo * n_end
    along = k * (hi - lo) / (k @ n_end)  # from the base plane to the top one along k
    axes = np.stack([a0 * u + a1 * w, b0 * u + b1 * w, along], axis=1)
    inv = np.linalg.inv(axes)
    canon = (mesh.v - c1) @ inv.T
    known = None  # a linked duplicate's, when this is its own mesh's fit mapped
    if mesh.mapped is not None:
        own = mesh.known(EllipticCylinder)
        if own is not None and mesh.mapped.apart(own.shape, EllipticCylinder, c1, inv) <= 1e-5:
            known = own
    try:
        found = fit_cylinder(mesh.moved(canon), Z, deviation=False, known=known)
    except NotPrimitive:
        return None
    canon = found.shape  # close to the unit cylinder: fold its own ends and radius in
    fold = axes * [canon.radius, canon.radius, canon.height]
    shape = EllipticCylinder("", c1 + axes @ canon.c1, fold, canon.capped)
    return Recognition(shape, deviation=affine_deviation(mesh, shape), detail=found.detail)


def plane_normal(points: np.ndarray) -> np.ndarray:
    """The unit normal of the least-squares plane through points."""
    return np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][-1]
