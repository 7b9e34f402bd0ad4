"""What planes and discs share: a flat canonical shape in z = 0 under origin + axes s,
the axes' z column the unit normal (so canonical z is the world distance from the plane).

A ray meets the plane at t = -z / dz (a ray in the plane, dz = 0, misses); on the
shape's edge is no hit, the seed's rule. A flat shape has no inside: it is two-sided,
its normal at a hit faces the ray (the part says which side was hit), and the
comparison judges Blender's normal up to its sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import pixels
from ..pixels import Frame, FrameKernel, summed
from ..vec import cross, length
from .affine import AffineKind
from .base import spanning

FRONT, BACK = 0, 1  # parts: hit from the side the normal points to, or from behind


@dataclass(frozen=True)
class FlatKind(AffineKind):
    two_sided = True

    def __post_init__(self) -> None:
        super().__post_init__()
        spanning(self.axes[:, :2].T, "edges")

    @classmethod
    def spanned(cls, name, origin, a, b, *rest):
        """From an origin and two in-plane vectors (the normal made from them)."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = cross(a, b)  # np.cross's bits, and np.linalg.norm's below
        finite = np.isfinite(n).all()
        with np.errstate(all="ignore"):
            square = float(n @ n) if finite else math.inf
        # Edges of lengths in range span normals from 1e-200 long to 1e200: where the
        # square leaves the normal doubles, the length is worked without it.
        if 1e-300 < square < math.inf:
            size = math.sqrt(square)
        else:
            size = length(n) if finite else math.inf
        if not (size > 0 and math.isfinite(size)):
            spanning(np.array([a, b]), "edges")  # the reason they span no plane
            raise ValueError("edges must span a plane (they are degenerate)")
        return cls(name, origin, np.stack([a, b, n / size], axis=1), *rest)

    def moved(self, lin, t) -> FlatKind:
        """Its origin and edges mapped, the normal made from them (a unit vector)."""
        a, b = lin @ self.axes[:, 0], lin @ self.axes[:, 1]
        return type(self).spanned(self.name, lin @ self.origin + t, a, b)

    @property
    def normal(self) -> np.ndarray:
        return self.axes[:, 2]

    @staticmethod
    def inside(x, y):
        """Whether canonical in-plane points ``x``, ``y`` (...) lie strictly inside its
        outline (...)."""
        raise NotImplementedError

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        """Where the frame's rays cross the canonical plane z = 0 (``pixels.mapped``): its
        canonical z and the inside test's x, y are column parts plus row parts."""
        m = pixels.mapped(self.inv, self.origin, frame.axes, frame.pin)
        inside = self.inside
        if frame.axes is not None:
            if not frame.ahead > 0:
                return None
            (xc, yc, zc), (xr, yr, zr) = m.cols, m.rows
            dx, dy, dz = m.d.tolist()
            if dz == 0:
                return None
            part = np.int8(BACK if dz > 0 else FRONT)

            def kernel(rs, cs):
                t = (zc[None, cs] + zr[rs, None]) / -dz
                x = xc[None, cs] + xr[rs, None] + t * dx
                y = yc[None, cs] + yr[rs, None] + t * dy
                return np.where(inside(x, y) & (t > 0), t, np.inf), part

            return FrameKernel(kernel)
        f = m.origin
        comps = m.linear(np.eye(3))

        def kernel(rs, cs):
            lx, ly, lz = (summed((comps[0][i], comps[1][i]), rs, cs) for i in range(3))
            t = -f[2] / lz
            hit = inside(f[0] + t * lx, f[1] + t * ly) & (t > 0)
            return m.distance(np.where(hit, t, np.inf), rs, cs), (lz > 0).astype(np.int8)

        return FrameKernel(kernel)

    @classmethod
    def canonical_t(cls, p, o, d):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t = -o[2] / d[2]  # +-inf or NaN for a ray in the plane: no hit below
            x, y = o[0] + t * d[0], o[1] + t * d[1]
            hit = cls.inside(x, y) & (t > 0)
        return np.where(hit, t, np.inf), (d[2] > 0).astype(np.int8)

    LINEAR_PARTS = (False, False)  # the front (facing the normal), the back

    def normal_forms(self):
        zero = np.zeros((3, 3))
        return [(zero, np.array([0.0, 0, 1])), (zero, np.array([0.0, 0, -1]))]

    def in_plane_excess(self, s: np.ndarray) -> np.ndarray:
        """How far (world units, to first order) canonical points lie outside the shape's
        outline, in the plane."""
        raise NotImplementedError

    def surface_parts(self, points):
        s = self.canonical(points)
        dist = np.hypot(s[:, 2], self.in_plane_excess(s))
        return dist[:, None], np.broadcast_to(self.normal, (len(s), 1, 3))

    def contains(self, points):
        return np.zeros(len(np.asarray(points).reshape(-1, 3)), bool)

    def canonical_contains(self, s):
        return np.zeros(len(s), bool)

    def canonical_parts(self, s):
        raise NotImplementedError  # surface_parts is exact in world units here
