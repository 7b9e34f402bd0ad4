"""Exact ray-primitive intersection, vectorised over (ray, object) pairs.

Every routine takes per-pair arrays (origins o, unit directions d and the object's
parameters gathered per pair) and returns the first ray parameter t > 0 of a hit
(``inf`` for a miss) and a ``part`` code telling which surface was hit. Normals and
points are computed afterwards, only for the hits that are wanted.

Boundary rule (the seed's "on the edge = no intersection"): a tangent ray does not
hit a sphere or a tube, a ray through a cap's rim or along a box face misses it.
"""

from __future__ import annotations

import numpy as np

from .rays import unit_rows
from .shapes import Box, Cylinder, Shape, Sphere

# part codes: the sphere's surface; a cylinder's side, its disc at c1, its disc at c2;
# a box face is +-(i + 1) for the face s_i = 1 (+) or s_i = 0 (-) of local axis i.
SURFACE, SIDE, CAP1, CAP2 = 0, 0, 1, 2


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _diff_of_squares(a: np.ndarray, b) -> np.ndarray:
    """a^2 - b^2 as (a - b)(a + b): exact near a = b where the plain form cancels."""
    return (a - b) * (a + b)


def _roots(b: np.ndarray, a: np.ndarray, disc: np.ndarray, k: np.ndarray):
    """Both roots of a t^2 + 2 b t + k = 0 given disc = (b^2 - a k)/a, stably.

    q = -b - sign(b) sqrt(a disc); the roots are q/a and k/q (Ray Tracing Gems ch. 7,
    pbrt-v4): never subtracts two nearly equal numbers.
    """
    q = -b - np.copysign(np.sqrt(a * np.maximum(disc, 0)), b)
    return q / a, k / q


def _first_positive(*ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest t > 0 over the candidate arrays (inf if none) and which one it was."""
    stack = np.stack(ts)
    stack = np.where(stack > 0, stack, np.inf)  # NaN compares False: becomes inf
    which = np.argmin(stack, axis=0)
    return np.take_along_axis(stack, which[None], 0)[0], which


def sphere_t(o, d, center, radius) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter of the first hit with a sphere (unit d)."""
    f = o - center
    b = _dot(f, d)
    # Closest approach l = f - (f.d) d: its length is accurate even when |f| >> r.
    l_len = np.linalg.norm(f - b[:, None] * d, axis=1)
    disc = _diff_of_squares(radius, l_len)  # r^2 - |l|^2
    k = _diff_of_squares(np.linalg.norm(f, axis=1), radius)  # |f|^2 - r^2
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = _roots(b, np.ones_like(b), disc, k)
        t, _ = _first_positive(t0, t1)
    t[~(disc > 0)] = np.inf
    return t, np.zeros(len(t), dtype=np.int8)


def cylinder_t(o, d, c1, axis, height, radius, capped) -> tuple[np.ndarray, np.ndarray]:
    """First hit with a finite cylinder: its side, and its end discs where capped."""
    f = o - c1
    fz, dz = _dot(f, axis), _dot(d, axis)
    fp = f - fz[:, None] * axis  # components perpendicular to the axis
    dp = d - dz[:, None] * axis
    a = _dot(dp, dp)  # 0 for a ray parallel to the axis: it never meets the side
    b = _dot(fp, dp)
    with np.errstate(divide="ignore", invalid="ignore"):
        l_len = np.linalg.norm(fp - (b / a)[:, None] * dp, axis=1)
        disc = _diff_of_squares(radius, l_len)
        k = _diff_of_squares(np.linalg.norm(fp, axis=1), radius)
        side = []
        for t in _roots(b, a, disc, k):
            z = fz + t * dz
            side.append(np.where((a > 0) & (disc > 0) & (z > 0) & (z < height), t, np.inf))
        caps = []
        for z_cap in (0.0, height):
            t = (z_cap - fz) / dz  # +-inf or NaN when dz = 0: never a hit below
            rho = fp + t[:, None] * dp
            inside = _dot(rho, rho) < radius * radius
            caps.append(np.where(capped & inside, t, np.inf))
        t, which = _first_positive(side[0], side[1], caps[0], caps[1])
    part = np.array([SIDE, SIDE, CAP1, CAP2], dtype=np.int8)[which]
    return t, part


def box_t(o, d, apex, grad) -> tuple[np.ndarray, np.ndarray]:
    """First hit with a parallelepiped by slabs in its own frame.

    ``grad`` (k, 3, 3) holds per pair the inverse of the edge matrix: row i is the
    gradient of the local coordinate s_i, the box being 0 < s < 1.
    """
    s0 = np.einsum("kij,kj->ki", grad, o - apex)
    ds = np.einsum("kij,kj->ki", grad, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = -s0 / ds, (1 - s0) / ds  # +-inf where ds = 0; NaN for 0/0 (ray in a face)
    # fmin/fmax drop the NaN of a ray lying in a face plane; that slab then is
    # (+inf, +inf) or (-inf, -inf), which makes the ray miss: on the face = no hit.
    lo, hi = np.fmin(ta, tb), np.fmax(ta, tb)
    t_near, t_far = lo.max(axis=1), hi.min(axis=1)
    hit = (t_near < t_far) & (t_far > 0)
    entering = t_near > 0
    t = np.where(hit, np.where(entering, t_near, t_far), np.inf)
    axis_i = np.where(entering, lo.argmax(axis=1), hi.argmin(axis=1))
    ds_i = np.take_along_axis(ds, axis_i[:, None], 1)[:, 0]
    # Entering through s_i = 0 when moving up that axis; leaving through s_i = 1.
    side = np.where(entering, -np.sign(ds_i), np.sign(ds_i))
    return t, (side * (axis_i + 1)).astype(np.int8)


class Packed:
    """All objects' parameters as arrays indexed by object, one gather per pair."""

    def __init__(self, shapes: list[Shape]):
        m = len(shapes)
        self.kind = np.array([s.kind for s in shapes], dtype=object)
        self.center = np.zeros((m, 3))
        self.radius = np.ones(m)
        self.axis = np.zeros((m, 3))
        self.height = np.ones(m)
        self.capped = np.zeros(m, bool)
        self.grad = np.zeros((m, 3, 3))
        for j, s in enumerate(shapes):
            if isinstance(s, Sphere):
                self.center[j], self.radius[j] = s.center, s.radius
            elif isinstance(s, Cylinder):
                self.center[j], self.radius[j] = s.c1, s.radius
                self.axis[j], self.height[j], self.capped[j] = s.axis, s.height, s.capped
            elif isinstance(s, Box):
                self.center[j] = s.apex
                self.grad[j] = np.linalg.inv(s.edges.T)
            else:
                raise TypeError(f"not a primitive: {s!r}")


def intersect(packed: Packed, o, d, obj) -> tuple[np.ndarray, np.ndarray]:
    """t (inf = miss) and part for pairs of rays (o, d) and objects ``obj``."""
    t = np.full(len(obj), np.inf)
    part = np.zeros(len(obj), np.int8)
    kinds = packed.kind[obj]
    for kind in ("sphere", "cylinder", "box"):
        sel = np.flatnonzero(kinds == kind)
        if not len(sel):
            continue
        j = obj[sel]
        if kind == "sphere":
            t[sel], part[sel] = sphere_t(o[sel], d[sel], packed.center[j], packed.radius[j])
        elif kind == "cylinder":
            t[sel], part[sel] = cylinder_t(
                o[sel],
                d[sel],
                packed.center[j],
                packed.axis[j],
                packed.height[j],
                packed.radius[j],
                packed.capped[j],
            )
        else:
            t[sel], part[sel] = box_t(o[sel], d[sel], packed.center[j], packed.grad[j])
    return t, part


def surface(packed: Packed, o, d, t, obj, part) -> tuple[np.ndarray, np.ndarray]:
    """Hit points, re-projected onto the exact surface, and unit outward normals."""
    p = o + t[:, None] * d
    n = np.zeros_like(p)
    kinds = packed.kind[obj]
    sel = np.flatnonzero(kinds == "sphere")
    if len(sel):
        j = obj[sel]
        c = packed.center[j]
        n[sel] = unit_rows(p[sel] - c)
        p[sel] = c + packed.radius[j][:, None] * n[sel]
    sel = np.flatnonzero(kinds == "cylinder")
    if len(sel):
        j = obj[sel]
        c1, k = packed.center[j], packed.axis[j]
        rel = p[sel] - c1
        z = _dot(rel, k)
        radial = rel - z[:, None] * k
        pt = part[sel]
        on_side = pt == SIDE
        z_snap = np.where(on_side, z, np.where(pt == CAP1, 0.0, packed.height[j]))
        side_n = unit_rows(np.where(on_side[:, None], radial, 1.0))
        cap_n = np.where((pt == CAP1)[:, None], -k, k)
        n[sel] = np.where(on_side[:, None], side_n, cap_n)
        radial = np.where(on_side[:, None], packed.radius[j][:, None] * side_n, radial)
        p[sel] = c1 + z_snap[:, None] * k + radial
    sel = np.flatnonzero(kinds == "box")
    if len(sel):
        j = obj[sel]
        face = part[sel].astype(int)
        rows = packed.grad[j, np.abs(face) - 1]  # gradient of the hit face's coordinate
        n[sel] = np.sign(face)[:, None] * unit_rows(rows)
    return p, n + 0.0  # + 0.0 turns -0.0 into 0.0
