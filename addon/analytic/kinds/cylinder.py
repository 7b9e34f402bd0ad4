"""Cylinder: end points C1, C2 and radius r (the seed's), capped or an open tube; and the
elliptic or oblique cylinder, any affine image of it ("cylinder" too in reports, its
params carrying its section).

The side by the closest approach in the plane across the axis (pbrt-v4 ``Cylinder``): a
ray parallel to the axis has a = 0 and never meets the side, on purpose; the caps are
tested as planes, so rays along the axis hit them. On a camera frame the same geometry
runs on the frame's column and row parts (``frame_kernel``). An elliptic cylinder is
the unit cylinder under its map (``axial``), intersected by the same kernels there.

The circular one keeps its own kernels in world space: the unit cylinder's under a map
(``EllipticCylinder``'s) costs 15 % more on an orthographic frame of cylinders (4 % on a
perspective one) and half as much again per ray by the generic kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import pixels
from ..pixels import Axes, Frame, FrameBatch, FrameKernel, Pinhole, ball_pairs, ball_terms, summed
from ..vec import (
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
from .affine import image_ellipse_of
from .axial import PARALLEL_AXIS, AxialKind
from .base import (
    LENGTHS,
    MAX_COORDINATE,
    SIGNS,
    ImageDisc,
    Kind,
    positive_length,
    spanning,
    vec,
    vector_length,
)

SIDE, CAP1, CAP2 = 0, 1, 2  # parts: the side, the disc at c1, the disc at c2


@dataclass(frozen=True)
class Cylinder(Kind):
    name: str
    c1: np.ndarray
    c2: np.ndarray
    radius: float
    capped: bool = True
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
        cache = _derived(self.c1[None], self.c2[None], np.array([r]), np.array([height]))
        object.__setattr__(self, "_cache", cache[0])

    @classmethod
    def many(cls, name: str, c1, c2, radius, capped: bool) -> list[Cylinder | None]:
        """n cylinders ``c1``, ``c2`` (n, 3), ``radius`` (n,) at once, each as the
        constructor makes it, and None for those it would refuse (out of range): a
        scatter's placed instances and offsets, without a constructor call each."""
        c1 = np.array(c1, dtype=np.float64).reshape(-1, 3)
        c2 = np.array(c2, dtype=np.float64).reshape(-1, 3)
        radius = np.array(radius, dtype=np.float64).reshape(-1)
        with np.errstate(all="ignore"):
            height = np.linalg.norm(c2 - c1, axis=1)
            ok = np.ones(len(c1), bool)
            for v in (c1, c2):
                ok &= np.isfinite(v).all(axis=1) & (np.abs(v).max(axis=1) <= MAX_COORDINATE)
            for length_ in (radius, height):
                ok &= (length_ >= LENGTHS[0]) & (length_ <= LENGTHS[1])
        keep = np.flatnonzero(ok)
        caches = _derived(c1[keep], c2[keep], radius[keep], height[keep])
        out: list[Cylinder | None] = [None] * len(c1)
        for k, cache in zip(keep.tolist(), caches, strict=True):
            made = object.__new__(cls)
            fields = {"name": name, "c1": c1[k], "c2": c2[k], "radius": float(radius[k])}
            made.__dict__.update(fields, capped=bool(capped), _cache=cache)
            out[k] = made
        return out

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

    def image_outline(self, u, v, w, bounds):
        tilt = length(cross(self.axis, w))
        if tilt > PARALLEL_AXIS:
            return None
        mid = (self.c1 + self.c2) / 2
        # Exactly r when parallel; a hair larger keeps a barely tilted axis conservative.
        return ImageDisc(np.array([mid @ u, mid @ v]), self.radius + self.height / 2 * tilt)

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

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        if frame.axes is not None:
            if frame.ahead >= self.bounding_sphere()[1]:
                kernel = ortho_cylinder(frame.axes, self)
                return FrameKernel(kernel) if kernel is not None else None
            return None
        pin = frame.pin
        c1, axis, e1, e2, radius, height, _ = _arrays([self])
        fz, g = cylinder_terms(pin, c1, axis, e1, e2)
        if camera_inside(pin, c1, axis, radius, height, fz)[0]:
            return None  # the camera inside (or on) the cylinder: generic kernel
        parts = [pin.parts(*row) for row in g[0].tolist()]
        return FrameKernel(persp_cylinder(pin, self, float(fz[0]), parts))

    @staticmethod
    def frame_batch(pin, shapes, blocks, balls) -> FrameBatch:
        """persp_cylinder's arithmetic pair by pair (the same products in the same order:
        its bits), for the cylinders it would take: their bounding spheres wholly beyond
        the near plane, the camera outside them; ``ok`` their bounding spheres' test."""
        c1, axis, e1, e2, radius, height, capped = _arrays(shapes)
        fz, g = cylinder_terms(pin, c1, axis, e1, e2)
        terms = ball_terms(pin, *balls)
        taken = pin.balls_beyond_near(terms) & (terms.k > 1e-9 * terms.r2)
        taken &= ~camera_inside(pin, c1, axis, radius, height, fz)
        # The cap facing the camera, where capped: its plane's z less the camera's, and code.
        below, above = capped & (fz < 0), capped & (fz > height)
        cap_z = np.where(below, 0.0 - fz, np.where(above, height - fz, np.nan))
        cap_code = np.where(below, np.int8(CAP1), np.int8(CAP2))
        has_cap, tube = below | above, ~capped
        x_all, y_all, z, near = pin.x, pin.y, pin.z, pin.near
        n0, n1 = pin.n

        def run(p):
            ml, disc = ball_pairs(pin, terms, p)
            ok = (ml > 0) & (disc > 0)
            t, part = np.full(len(ok), np.inf), np.full(len(ok), np.int8(SIDE))
            at = np.flatnonzero(ok)  # the side and caps only where the sphere's test passes
            t[at], part[at] = pairs(p.rows[at], p.cols[at], p.j[at])
            return t, part, ok

        def pairs(rows, cols, j):
            x, y = x_all[cols], y_all[rows]

            def along(q):  # persp_cylinder's summed(pin.parts(...)): column part + row part
                gq = g[j, q]
                return (gq[:, 0] * x + gq[:, 2] * z) + gq[:, 1] * y

            u1, u2 = along(0), along(1)
            a = u1 * u1 + u2 * u2
            dz, nb, ss = along(2), along(3), along(4)
            ra = np.sqrt(a) * radius[j]
            adisc = (ra - ss) * (ra + ss)
            root = np.sqrt(adisc)
            z0, h = fz[j], height[j]
            t = side(nb - root, a, z0, dz, h, adisc)
            open_ = tube[j]
            if open_.any():
                far = side(
                    nb[open_] + root[open_], a[open_], z0[open_], dz[open_], h[open_], adisc[open_]
                )
                t[open_] = np.fmin(t[open_], far)
            part = np.full(len(t), np.int8(SIDE))
            capped_ = np.flatnonzero(has_cap[j])
            if len(capped_):
                k = j[capped_]
                tc = cap_z[k] / dz[capped_]
                inside = (np.abs(a[capped_] * tc - nb[capped_]) < root[capped_]) & (tc > 0)
                inside &= tc < t[capped_]
                hit = capped_[inside]
                t[hit], part[hit] = tc[inside], cap_code[k[inside]]
            if near:
                t -= near
            t *= np.sqrt(n0[cols] + n1[rows])
            return t, part

        return FrameBatch(taken, run)

    # -- comparison
    @property
    def closed(self) -> bool:
        return self.capped

    def surface_parts(self, points):
        dist, normals = Cylinder.surface_parts_many([self], np.zeros(len(points), np.intp), points)
        parts = 3 if self.capped else 1  # an open tube: its side alone
        return dist[:, :parts], normals[:, :parts]

    @staticmethod
    def surface_parts_many(shapes, which, points):
        """Distances to the side (within its height) and the end discs, and their outward
        normals, each point with its own cylinder's axis; an open tube's discs at inf."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        used, at = np.unique(which, return_inverse=True)  # the cylinders of these points
        c1, axis, e1, _, radius, height, capped = _arrays([shapes[j] for j in used.tolist()])
        k, h, r = axis[at], height[at], radius[at]
        rel = p - c1[at]
        z = dot_rows(rel, k)
        radial = rel - z[:, None] * k
        rho = norm_rows(radial)
        beyond = np.maximum(np.maximum(-z, z - h), 0)  # past the ends, along the axis
        side = np.hypot(rho - r, beyond)
        side_n = unit_rows(np.where(rho[:, None] > 0, radial, e1[at]))
        out = np.maximum(rho - r, 0)  # outside the discs' rim
        dist = np.stack([side, np.hypot(z, out), np.hypot(z - h, out)], axis=1)
        normals = np.stack([side_n, -k, k], axis=1)
        tube = ~capped[at]
        dist[tube, 1:], normals[tube, 1:] = np.inf, 0.0
        return dist, normals

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not self.capped:
            return np.zeros(len(p), bool)
        rel = p - self.c1
        z = rel @ self.axis
        rho = np.linalg.norm(rel - z[:, None] * self.axis, axis=1)
        return (z > 0) & (z < self.height) & (rho < self.radius)

    def moved(self, lin, t) -> Cylinder:
        c1, c2 = lin @ self.c1 + t, lin @ self.c2 + t
        return Cylinder(self.name, c1, c2, length(lin[:, 0]) * self.radius, self.capped)

    def moved_all(self, lin, t) -> list[Cylinder | None]:
        c1, c2 = lin @ self.c1 + t, lin @ self.c2 + t
        scale = np.array([length(col) for col in lin[:, :, 0].tolist()])
        return Cylinder.many(self.name, c1, c2, scale * self.radius, self.capped)

    def offset(self, distance, shell=False) -> Cylinder:
        """Grown or shrunk by ``distance`` in radius and, unless an open tube's ``shell``,
        at both ends."""
        return Cylinder.offset_all([self], np.array([distance]), shell)[0]

    @staticmethod
    def offset_all(shapes, distances, shell=False) -> list[Cylinder]:
        out: list[Cylinder] = [None] * len(shapes)  # type: ignore[list-item]
        for capped in (True, False):  # one batch each: an open tube's shell keeps its ends
            idx = [i for i, s in enumerate(shapes) if s.capped == capped]
            if not idx:
                continue
            dist = np.asarray(distances, dtype=np.float64)[idx]
            c1 = np.array([shapes[i].c1 for i in idx])
            c2 = np.array([shapes[i].c2 for i in idx])
            k = np.array([shapes[i].axis for i in idx])
            height = np.array([shapes[i].height for i in idx])
            radius = np.array([shapes[i].radius for i in idx])
            d = np.zeros(len(idx)) if shell and not capped else np.maximum(dist, -0.49 * height)
            r = np.maximum(radius + dist, 1e-6 * radius)
            c1, c2 = c1 - d[:, None] * k, c2 + d[:, None] * k
            for j, (i, made) in enumerate(
                zip(idx, Cylinder.many("", c1, c2, r, capped), strict=True)
            ):
                if made is None:  # refused: the constructor names why
                    made = Cylinder(shapes[i].name, c1[j], c2[j], r[j], capped)
                made.__dict__["name"] = shapes[i].name  # its own new object
                out[i] = made
        return out

    def curvature_radius(self) -> float:
        return self.radius


def _derived(c1: np.ndarray, c2: np.ndarray, radius: np.ndarray, height: np.ndarray) -> list:
    """What n cylinders (``c1``, ``c2`` (n, 3), ``radius``, ``height`` (n,)) derive from
    their parameters: axis, a basis across it, box corners and bounding sphere."""
    axis = (c2 - c1) / height[:, None]
    ref = np.where((np.abs(axis[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    a = cross_rows(axis, ref)
    e1 = a / np.array([length(row) for row in a.tolist()])[:, None]
    e2 = cross_rows(axis, e1)
    for b in (e1, e2):
        b.flags.writeable = False  # shared by every caller
    e1r = e1 * radius[:, None]
    # box_around's corners: each end plus -+e1 r -+ (axis x e1 r)
    spread = np.einsum("sk,nkj->nsj", SIGNS, np.stack((e1r, cross_rows(axis, e1r)), axis=1))
    corners = (np.stack((c1, c2), axis=1)[:, :, None, :] + spread[:, None]).reshape(-1, 8, 3)
    centre = (c1 + c2) / 2
    reach = np.hypot(height / 2, radius).tolist()
    # Rows by iteration (a view each), not by index: a scatter makes 10^5 of them.
    rows = zip(height.tolist(), axis, e1, e2, corners, centre, reach, strict=True)
    return [
        {"height": h, "axis": k, "across": (a, b), "corners": c, "sphere": (m, r)}
        for h, k, a, b, c, m, r in rows
    ]


@dataclass(frozen=True)
class EllipticCylinder(AxialKind):
    """The unit cylinder (x^2 + y^2 <= 1, 0 <= z <= 1) under origin + axes s: an elliptic
    section (axes' x and y columns) and an axis c2 - c1 (their z column) oblique to it."""

    capped: bool = True
    kind = "cylinder"
    top = 1.0  # the end at z = 1 is the unit disc too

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

    def image_outline(self, u, v, w, bounds):
        h = self.axes[:, 2]
        tilt = length(cross(unit_rows(h), w))
        if bounds != "tight" or tilt > PARALLEL_AXIS:
            return None
        mid = self.origin + h / 2
        return image_ellipse_of(mid, self.axes[:, :2].T, u, v, grow=length(h) / 2 * tilt)

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        """The unit cylinder's kernels on the frame seen in its canonical space (``pixels``)."""
        m = pixels.mapped(self.inv, self.origin, frame.axes, frame.pin)
        unit = _unit_cylinder(self.capped)
        if frame.axes is not None:
            if frame.ahead < self.bounding_sphere()[1]:
                return None
            kernel = ortho_cylinder(m.axes, unit)
            if kernel is None:
                return None
            return FrameKernel(lambda rs, cs: _scaled(kernel(rs, cs), 1.0 / m.stretch))
        f = m.origin
        margin = 1e-9
        if np.hypot(f[0], f[1]) <= 1 + margin and -margin <= f[2] <= 1 + margin:
            return None  # the camera inside (or on) it: generic kernel
        # The unit cylinder's terms in the canonical space, its L' a mapped pinhole's.
        f = m.origin - unit.c1
        fz = float(f @ unit.axis)
        along = np.array((*unit.basis(), unit.axis, fz * unit.axis - f, cross(f, unit.axis)))
        return FrameKernel(persp_cylinder(m, unit, fz, list(zip(*m.linear(along), strict=True))))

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
    """The first hit of rays ``o``, ``d`` (3, ...) with finite cylinders (``c1``, unit
    ``axis`` (3, ...), ``height``, ``radius``, ``capped`` (...)): its side, and its end
    discs where capped. t (...), inf for a miss, and the part (...) int8."""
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
    """Points ``p`` (3, ...) snapped onto the part hit (``part`` (...): the side or an end
    disc; into ``out`` (3, ...) if given) and the unit outward normals there (3, ...), of
    cylinders ``c1``, ``k`` (3, ...), ``height``, ``r`` (...). Worked in place:
    temporaries cost more than the arithmetic."""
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
    """A root t = q / a (rows, cols) of a cylinder's side where the ray meets it at
    0 < z < h, else inf."""
    t = q / a
    z = z0 + t * dz
    return np.where((disc > 0) & (z > 0) & (z < h) & (t > 0), t, np.inf)


def _arrays(shapes: list) -> tuple[np.ndarray, ...]:
    """c1, axis, e1, e2 (m, 3), radius, height (m,) and capped (m,) of m cylinders."""
    c1 = np.array([c.c1 for c in shapes]).reshape(-1, 3)
    axis = np.array([c.axis for c in shapes]).reshape(-1, 3)
    basis = np.array([c.basis() for c in shapes]).reshape(-1, 2, 3)
    radius = np.array([c.radius for c in shapes], dtype=np.float64)
    height = np.array([c.height for c in shapes], dtype=np.float64)
    capped = np.array([c.capped for c in shapes], bool)
    return c1, axis, basis[:, 0], basis[:, 1], radius, height, capped


def cylinder_terms(pin: Pinhole, c1, axis, e1, e2) -> tuple[np.ndarray, np.ndarray]:
    """For m cylinders (rows (m, 3)) seen from a pinhole: the camera's height fz (m,) over
    c1 along the axis, and persp_cylinder's five vectors e1, e2, k, fz k - f and f x k
    (f = S - c1) in the scaled camera axes, g (m, 5, 3) (g.L = g0 x + g2 z + g1 y);
    coordinate by coordinate, each a sum of products in one order: one cylinder's terms
    and a thousand cylinders' are the same bits."""
    f = pin.origin - c1
    fz = dot_rows(f, axis)
    vectors = np.stack((e1, e2, axis, fz[:, None] * axis - f, cross_rows(f, axis)), axis=1)
    return fz, pin.scaled(vectors)


def camera_inside(pin: Pinhole, c1, axis, radius, height, fz) -> np.ndarray:
    """Whether a pinhole's origin lies inside (or on) each of m cylinders (m,)."""
    f = pin.origin - c1
    rho = norm_rows(f - fz[:, None] * axis)
    margin = 1e-9 * (1 + height + radius)
    return (rho <= radius + margin) & (-margin <= fz) & (fz <= height + margin)


def ortho_cylinder(axes: Axes, cyl: Cylinder):
    """Near hit of parallel rays with a cylinder wholly in front of the camera's plane, as
    f(rs, cs) -> (t, part), t and part (rows, cols), or None when the rays run (nearly)
    along its axis.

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


def persp_cylinder(pin: Pinhole, cyl: Cylinder, fz: float, parts: list):
    """Near hit of rays from one origin outside a cylinder, as f(rs, cs) -> (t, part), t
    and part (rows, cols); ``fz`` and ``parts`` its ``cylinder_terms``, the five vectors'
    g.L as (column, row) parts (an elliptic cylinder's unit one: in its canonical space).

    The geometry of ortho_cylinder() with the origin shared and in units of |L|: the
    part of L across the axis (a = its squared length, from two perpendiculars: no
    cancellation), b = f.L - (f.k) dz, s sqrt(a) = L.(f x k) (a triple product) and dz
    are each a column part plus a row part; t = t_L |L|. Only the cap facing the origin
    can be entered (none when the origin lies between the caps' planes).
    """
    r, h = cyl.radius, cyl.height
    p1, p2, dz_p, nb_p, ss_p = parts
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
