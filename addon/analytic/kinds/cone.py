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

import numpy as np

from .. import pixels
from ..pixels import Frame, FrameKernel, summed
from ..vec import first_positive
from .affine import image_ellipse_of
from .axial import PARALLEL_AXIS, AxialKind
from .base import perpendicular, positive_length, spanning, vec, vector_length

SIDE, BASE, TOP, APEX = 0, 1, 2, 3


@dataclass(frozen=True)
class Cone(AxialKind):
    """The canonical frustum of ``ratio`` s under origin (c1, the base's centre) + axes s:
    axes' x and y columns the base's semi-axis vectors, z column c2 - c1."""

    ratio: float = 0.0
    capped: bool = True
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
    def top(self) -> float:
        return self.ratio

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

    def corners(self) -> np.ndarray:
        """A box-like hull around the frustum: the base's ellipse's box and the top's."""
        s = self.ratio
        canon = np.array(
            [[x * r, y * r, z] for z, r in ((0.0, 1.0), (1.0, s)) for x in (-1, 1) for y in (-1, 1)]
        )
        return self.origin + canon @ self.axes.T

    def image_outline(self, u, v, w, bounds):
        h = self.axes[:, 2]
        tilt = float(np.linalg.norm(np.cross(h / np.linalg.norm(h), w)))
        if bounds != "tight" or tilt > PARALLEL_AXIS:
            return None  # along its axis a cone projects onto its base
        grow = np.linalg.norm(h) * tilt
        return image_ellipse_of(self.origin, self.axes[:, :2].T, u, v, grow=grow)

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        """The canonical frustum on the frame seen in its canonical space (``pixels``):
        relative to the apex V and along E, the side's B, the cofactor W = V x E and, per
        ray, V or E are column parts plus row parts (``canonical_t``'s arithmetic)."""
        m = pixels.mapped(self.inv, self.origin, frame.axes, frame.pin)
        if frame.axes is not None:
            if not frame.ahead > 0:
                return None
            return FrameKernel(ortho_cone(m, self.ratio, self.capped))
        f = m.origin
        g = 1 - self.ratio
        rho = np.hypot(f[0], f[1])
        margin = 1e-9
        if rho <= 1 - g * f[2] + margin and -margin <= f[2] <= 1 + margin:
            return None  # the camera inside (or on) it: generic kernel
        return FrameKernel(persp_cone(m, self.ratio, self.capped))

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

    def canonical_contains(self, s):
        if not self.capped:
            return np.zeros(len(s), bool)
        rho = np.hypot(s[:, 0], s[:, 1])
        return (s[:, 2] > 0) & (s[:, 2] < 1) & (rho < 1 - (1 - self.ratio) * s[:, 2])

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


def _cone_roots(a, b, c, wx, wy, wz, g, vz, ez, za):
    """The side's two roots (t along E (...), inf where none) from the quadratic's terms
    and the cofactor W (...), as canonical_t forms them (in place: temporaries cost more
    than the arithmetic); z = vz + za + t ez in (0, 1) on the frustum."""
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
    """The caps' crossings t (...): the base (z = 0, radius 1) and the top (z = 1, radius
    s), of canonical origins ``oz``, ``oxy`` and directions ``exy``, ``ez`` (...)."""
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
    """Near hit of parallel rays with the canonical frustum (``m``, the frame mapped), as
    f(rs, cs) -> (t, part), t and part (rows, cols): the canonical origins relative to the
    apex, V = column part + row part; the direction E common, so A is one number and B and
    W are column plus row parts."""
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
    """Near hit of rays from one origin f outside the canonical frustum (``m``, the frame
    mapped), as f(rs, cs) -> (t, part), t and part (rows, cols): V = f - apex common,
    E = L' a column part plus a row part per component, so A is quadratic in them and B
    and W = V x E are linear."""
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
