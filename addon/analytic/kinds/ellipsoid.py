"""Ellipsoid: the unit sphere under centre + A s (A's columns the three semi-axis vectors).

A UV or ico sphere under any transform (a non-uniform scale, or a rotated child of an
unevenly scaled parent, which shears) is one. It intersects as the unit sphere in its
own frame (``affine``), with the closest-approach form of the quadratic for a direction
of any length there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import pixels
from ..pixels import Frame, FrameKernel, summed
from ..vec import diff_of_squares, dot, first_positive, norm, roots, unit_rows
from .affine import AffineKind, image_ellipse_of
from .ball import ortho_ball
from .base import UNIT_CORNERS, spanning, vector_length

CENTRE = np.zeros(3)  # the unit ball's, in the canonical frame


@dataclass(frozen=True)
class Ellipsoid(AffineKind):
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
        """The lengths (3,) of the principal semi-axes, largest first."""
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

    def image_outline(self, u, v, w, bounds):
        if bounds != "tight":
            return None
        return image_ellipse_of(self.center, self.axes.T, u, v)

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        """The unit sphere's kernels on the frame seen in its canonical space (``pixels``)."""
        m = pixels.mapped(self.inv, self.origin, frame.axes, frame.pin)
        if frame.axes is not None:
            if not frame.ahead > 0:  # wholly in front of the camera's plane
                return None
            kernel = ortho_ball(m.axes, CENTRE, 1.0)
            return FrameKernel(lambda rs, cs: (kernel(rs, cs)[0] / m.stretch, np.int8(0)))
        if not float(m.origin @ m.origin) > 1 + 1e-9:
            return None  # the camera inside (or on) it: the far root, generic kernel
        return FrameKernel(persp_ellipsoid(m))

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

    def offset(self, distance, shell=False) -> Ellipsoid:
        """Scaled about its centre so that every surface point moves at least |distance|:
        the support function changes by (factor - 1) times at least the smallest semi-axis."""
        low = self.semi_axes()[-1]
        factor = max(1 + distance / low, 1e-6)
        return Ellipsoid(self.name, self.center, self.axes * factor)

    def curvature_radius(self) -> float:
        s = self.semi_axes()
        return float(s[-1] ** 2 / s[0])


def persp_ellipsoid(m: pixels.Mapped):
    """Near hit of rays from one origin f outside the unit sphere, in its canonical space,
    along L' = inv L, as f(rs, cs) -> (t, part), t (rows, cols): a = |L'|^2, b = f.L', and
    b^2 - a k = a - |f x L'|^2 (k = |f|^2 - 1), each part of L' and of f x L' a column
    part plus a row part; the near root k / (sqrt(disc) - b) adds two positive numbers."""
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
