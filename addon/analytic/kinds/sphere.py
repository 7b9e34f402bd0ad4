"""Sphere: centre C and radius r (the seed's).

Intersection by the closest approach, never b^2 - 4ac: with f = o - C and unit d, the
closest approach l = f - (f.d) d has an accurate length even when |f| >> r, disc =
r^2 - |l|^2 = (r - |l|)(r + |l|), and the roots are q and k/q with q = -b - sign(b) sqrt(disc)
(Ray Tracing Gems ch. 7, pbrt-v4 ``Sphere``). On a camera frame the same arithmetic runs
on the frame's column and row parts (``frame_kernel``).

Its own kernels in world space, not the unit sphere's under a map (``Ellipsoid``'s): those
cost 40-55 % more on a frame of spheres and twice as much per ray by the generic kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..pixels import (
    Axes,
    Conic,
    Frame,
    FrameBatch,
    FrameKernel,
    Pinhole,
    ball_pairs,
    ball_terms,
    inside_runs,
)
from ..vec import diff_of_squares, dot, first_positive, length, norm, roots, unit_rows
from .ball import along, ball_hit, ortho_ball
from .base import LENGTHS, MAX_COORDINATE, ImageDisc, Kind, box_around, positive_length, vec

# The camera is on or inside a sphere when |m|^2 - r^2 <= INSIDE r^2 (|m| <= r (1 + 1e-9)).
INSIDE = (1 + 1e-9) ** 2 - 1


@dataclass(frozen=True)
class Sphere(Kind):
    name: str
    center: np.ndarray
    radius: float
    kind = "sphere"
    JSON = ({"center": "[x, y, z]", "radius": "r > 0"},)
    _corners: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", vec(self.center, "center"))
        r = positive_length(self.radius, "radius")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "_corners", None)  # worked when first asked: seldom

    # -- parameters
    def params(self) -> dict:
        return {"center": self.center.tolist(), "radius": self.radius}

    @classmethod
    def read(cls, name, fields) -> Sphere:
        return cls(name, fields.vector("center"), fields.number("radius"))

    # -- bounds
    def corners(self) -> np.ndarray:
        if self._corners is None:
            c, (e1, e2, e3) = self.center, np.eye(3) * self.radius
            object.__setattr__(self, "_corners", box_around(np.array((c - e3, c + e3)), e1, e2))
        return self._corners

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        c = float(along(np.reshape(axis, (1, 3)), self.center)[0])
        return c - self.radius, c + self.radius

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        return self.center, self.radius

    def image_outline(self, u, v, w, bounds):
        if bounds != "tight":
            return None
        return ImageDisc(np.array(along(np.array([u, v]), self.center)), self.radius)

    # -- intersection
    @staticmethod
    def pack(shapes) -> dict:
        return {
            "center": np.array([s.center for s in shapes]).T.reshape(3, -1),
            "radius": np.array([s.radius for s in shapes]),
        }

    @staticmethod
    def packed_balls(p):
        return p["center"], p["radius"]

    @staticmethod
    def hit(p, o, d):
        return sphere_t(o, d, p["center"], p["radius"])

    @staticmethod
    def surface(p, x, part, out=None):
        return sphere_surface(x, p["center"], p["radius"], out)

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        if frame.axes is not None:
            if frame.ahead >= self.radius:  # wholly in front of the camera's plane
                return FrameKernel(ortho_ball(frame.axes, self.center, self.radius))
            return None
        pin, test = frame.pin, frame.test
        if test is None or test.k <= INSIDE * (self.radius * self.radius):
            return None  # the camera inside (or on) the sphere: the far root, generic kernel
        return FrameKernel(persp_sphere(pin, test), culls=True)

    @staticmethod
    def frame_batch(pin, shapes, blocks, balls) -> FrameBatch:
        """persp_sphere's arithmetic pair by pair, for the spheres it would take: wholly
        beyond the near plane, the camera outside (``conic``'s terms, the same bits)."""
        terms = ball_terms(pin, *balls)  # a sphere's own
        k, r2 = terms.k, terms.r2
        taken = pin.balls_beyond_near(terms) & (k > 1e-9 * r2) & (k > INSIDE * r2)
        n0, n1, near = pin.n[0], pin.n[1], pin.near

        def run(p):
            ml, disc = ball_pairs(pin, terms, p)
            ok = (ml > 0) & (disc > 0)
            t = k[p.j] / (ml + np.sqrt(disc))  # persp_sphere's near root, then pin.distance
            if near:
                t -= near
            t *= np.sqrt(n0[p.cols] + n1[p.rows])
            return np.where(ok, t, np.inf), np.int8(0), ok

        return FrameBatch(taken, run)

    @staticmethod
    def ortho_batch(axes: Axes, shapes) -> tuple[np.ndarray, FrameBatch]:
        """The blocks (m, 4) of spheres on an orthographic frame, and ortho_ball's
        arithmetic pair by pair for the spheres it would take (wholly in front of the
        camera's plane), ``ok`` the seed's disc test: the bits of each one's own plan."""
        c = np.array([s.center for s in shapes]).reshape(-1, 3)
        r = np.array([s.radius for s in shapes])
        cu, cv, cw = along(axes.uvw, c.T)
        cols = inside_runs(axes.x, cu - r, cu + r)
        rows = inside_runs(axes.y, cv - r, cv + r)
        blocks = np.stack([rows[0], rows[1], cols[0], cols[1]], axis=1)
        taken = (cw + r > axes.plane) & ((cw - r) - axes.z >= r)
        f0, f1, f2 = axes.cols  # the columns' part of o - c, as ortho_ball makes it
        xr, yr, br = along(axes.uvw, axes.rows)
        x_all, y_all, r2 = axes.x, axes.y, r * r

        def run(p):
            # outside_disc's and ortho_ball's terms, the column's on the blocks' columns
            jc, jr, cols, rows = p.col_j, p.row_j, p.col_cols, p.row_rows
            dx, dy = x_all[cols] - cu[jc], y_all[rows] - cv[jr]
            ok = ~(p.summed(dx * dx, dy * dy) >= r2[p.j])
            g = (f0[cols] - c[jc, 0], f1[cols] - c[jc, 1], f2[cols] - c[jc, 2])
            xc, yc, bc = along(axes.uvw, g)
            pr = p.rows
            xc, yc, bc = xc[p.at_col], yc[p.at_col], bc[p.at_col]
            return ball_hit(xc + xr[pr], yc + yr[pr], bc + br[pr], r2[p.j]), np.int8(0), ok

        return blocks, FrameBatch(taken, run)

    # -- comparison
    def surface_parts(self, points):
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.center
        dist = np.abs(np.linalg.norm(rel, axis=1) - self.radius)
        return dist[:, None], unit_rows(rel)[:, None, :]

    @staticmethod
    def surface_parts_many(shapes, which, points):
        """``surface_parts``' arithmetic with each point's sphere gathered: its bits."""
        used, at = np.unique(which, return_inverse=True)  # the spheres these points are of
        centre = np.array([shapes[j].center for j in used.tolist()]).reshape(-1, 3)[at]
        radius = np.array([shapes[j].radius for j in used.tolist()])[at]
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - centre
        dist = np.abs(np.linalg.norm(rel, axis=1) - radius)
        return dist[:, None], unit_rows(rel)[:, None, :]

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.linalg.norm(p - self.center, axis=1) < self.radius

    def moved(self, lin, t) -> Sphere:
        return Sphere(self.name, lin @ self.center + t, length(lin[:, 0]) * self.radius)

    def moved_all(self, lin, t) -> list[Sphere | None]:
        scale = np.array([length(col) for col in lin[:, :, 0].tolist()])
        return Sphere.many(self.name, lin @ self.center + t, scale * self.radius)

    def offset(self, distance, shell=False) -> Sphere:
        return Sphere(self.name, self.center, max(self.radius + distance, 1e-6 * self.radius))

    @staticmethod
    def offset_all(shapes, distances, shell=False) -> list[Sphere]:
        radius = np.array([s.radius for s in shapes])
        grown = np.maximum(radius + distances, 1e-6 * radius)
        made = Sphere.many("", np.array([s.center for s in shapes]).reshape(-1, 3), grown)
        out = []
        for s, new, r in zip(shapes, made, grown.tolist(), strict=True):
            new = new or Sphere(s.name, s.center, r)  # refused: the constructor names why
            new.__dict__["name"] = s.name  # its own new object
            out.append(new)
        return out

    @classmethod
    def many(cls, name: str, center, radius) -> list[Sphere | None]:
        """n spheres ``center`` (n, 3), ``radius`` (n,) at once, each as the constructor
        makes it, and None for those it would refuse (out of range)."""
        center = np.array(center, dtype=np.float64).reshape(-1, 3)
        radius = np.array(radius, dtype=np.float64).reshape(-1)
        with np.errstate(invalid="ignore"):
            ok = (
                np.isfinite(center).all(axis=1)
                & (np.abs(center).max(axis=1, initial=0.0) <= MAX_COORDINATE)
                & (radius >= LENGTHS[0])
                & (radius <= LENGTHS[1])
            )
        out: list[Sphere | None] = [None] * len(center)
        for k, r in zip(np.flatnonzero(ok).tolist(), radius[ok].tolist(), strict=True):
            made = object.__new__(cls)
            made.__dict__.update(name=name, center=center[k], radius=r, _corners=None)
            out[k] = made
        return out

    def curvature_radius(self) -> float:
        return self.radius


# -- kernels ------------------------------------------------------------------------


def sphere_t(o, d, center, radius):
    """The first hit of rays ``o``, ``d`` (3, ...) (d unit) with spheres ``center``
    (3, ...) and ``radius`` (...): t (...), inf for a miss, and the part (...) int8, 0."""
    f = o - center
    b = dot(f, d)
    # Closest approach l = f - (f.d) d: its length is accurate even when |f| >> r.
    disc = diff_of_squares(radius, norm(f - b * d))  # r^2 - |l|^2
    k = diff_of_squares(norm(f), radius)  # |f|^2 - r^2
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0, t1 = roots(b, 1.0, disc, k)
        t, _ = first_positive(t0, t1)
    t = np.where(disc > 0, t, np.inf)
    return t, np.zeros(t.shape, dtype=np.int8)


def sphere_surface(p, c, r, out=None):
    """Points ``p`` (3, ...) re-projected onto spheres ``c`` (3, ...), ``r`` (...) (into
    ``out`` (3, ...) if given) and the unit outward normals there (3, ...).

    (p - c) / r has length about 1 at a hit: normalised without under- or overflow.
    Worked in place: temporaries cost more than the arithmetic here.
    """
    n = np.subtract(p, c)
    n /= r
    length2 = n[0] * n[0]
    length2 += n[1] * n[1]
    length2 += n[2] * n[2]
    np.sqrt(length2, out=length2)
    if not length2.all():  # rounded onto the centre (a ray from 2^53 radii away): any point
        n[:, length2 == 0] = np.array([[1.0], [0.0], [0.0]])
        length2[length2 == 0] = 1.0
    n /= length2
    point = np.multiply(n, r, out=out)
    point += c
    return point, n


def persp_sphere(pin: Pinhole, test: Conic):
    """Near hit of rays from one origin outside a sphere, as f(rs, cs) -> (t, part, ok),
    t and ok (rows, cols).

    A sphere is its own bounding sphere: the rays ``test`` passes hit it. The near root
    k / (m.d + sqrt(r^2 - l^2)) adds two positive numbers: no cancellation."""

    def kernel(rs: slice, cs: slice):
        ml, disc = test.parts(rs, cs)
        ok = test.test(ml, disc)
        t = pin.distance(test.k / (ml + np.sqrt(disc)), rs, cs)
        return np.where(ok, t, np.inf), np.int8(0), ok

    return kernel
