"""Exact ray-primitive intersection, vectorised over (ray, object) pairs.

Arrays are component-major: a vector field over k pairs is a (3, k) array, and a
vector shared by all of them is (3, 1), so that one formula serves per-pair
parameters (explicit rays) and one object's parameters broadcast over an image block
(the fast path) — with the same arithmetic, hence the same bits. Every routine
returns the first ray parameter t > 0 of a hit (``inf`` for a miss) and a ``part``
code telling which surface was hit; unit directions make t a distance. Points and
normals are computed afterwards, only for the hits that are wanted.

Boundary rule (the seed's "on the edge = no intersection"): a tangent ray does not
hit a sphere or a tube, a ray through a cap's rim or along a box face misses it.
"""

from __future__ import annotations

import numpy as np

from .shapes import Box, Cylinder, Shape, Sphere

SPHERE, CYLINDER, BOX = 0, 1, 2  # kind codes
KIND_CODE = {"sphere": SPHERE, "cylinder": CYLINDER, "box": BOX}
# part codes: a cylinder's side, its disc at c1, its disc at c2 (a sphere has one part, 0);
# a box face is +-(i + 1) for the face s_i = 1 (+) or s_i = 0 (-) of local axis i.
SIDE, CAP1, CAP2 = 0, 1, 2


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component-major dot product, term by term (the same bits for any k)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(dot(a, a))


def unit(a: np.ndarray) -> np.ndarray:
    """(3, k) vectors scaled to unit length, without under/overflow."""
    m = np.maximum(np.maximum(np.abs(a[0]), np.abs(a[1])), np.abs(a[2]))
    s = a / m
    return s / norm(s)


def _diff_of_squares(a, b):
    """a^2 - b^2 as (a - b)(a + b): exact near a = b where the plain form cancels."""
    return (a - b) * (a + b)


def _roots(b, a, disc, k):
    """Both roots of a t^2 + 2 b t + k = 0 given disc = (b^2 - a k)/a, stably.

    q = -b - sign(b) sqrt(a disc); the roots are q/a and k/q (Ray Tracing Gems ch. 7,
    pbrt-v4): never subtracts two nearly equal numbers.
    """
    q = -b - np.copysign(np.sqrt(a * np.maximum(disc, 0)), b)
    return q / a, k / q


def _first_positive(*ts):
    """Smallest t > 0 over the candidate arrays (inf if none) and which one it was.

    On a tie the first candidate wins (as argmin would have it).
    """
    best = np.where(ts[0] > 0, ts[0], np.inf)  # NaN compares False: becomes inf
    which = np.zeros(best.shape, np.int8)
    for i, t in enumerate(ts[1:], start=1):
        better = (t > 0) & (t < best)
        best = np.where(better, t, best)
        which[better] = i
    return best, which


def sphere_t(o, d, center, radius):
    """Ray parameter of the first hit with a sphere (unit d)."""
    f = o - center
    b = dot(f, d)
    # Closest approach l = f - (f.d) d: its length is accurate even when |f| >> r.
    disc = _diff_of_squares(radius, norm(f - b * d))  # r^2 - |l|^2
    k = _diff_of_squares(norm(f), radius)  # |f|^2 - r^2
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0, t1 = _roots(b, 1.0, disc, k)
        t, _ = _first_positive(t0, t1)
    t = np.where(disc > 0, t, np.inf)
    return t, np.zeros(t.shape, dtype=np.int8)


def cylinder_t(o, d, c1, axis, height, radius, capped):
    """First hit with a finite cylinder: its side, and its end discs where capped."""
    f = o - c1
    fz, dz = dot(f, axis), dot(d, axis)
    fp = f - fz * axis  # components perpendicular to the axis
    dp = d - dz * axis
    a = dot(dp, dp)  # 0 for a ray parallel to the axis: it never meets the side
    b = dot(fp, dp)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = _diff_of_squares(radius, norm(fp - (b / a) * dp))
        k = _diff_of_squares(norm(fp), radius)
        side = []
        for t in _roots(b, a, disc, k):
            z = fz + t * dz
            side.append(np.where((a > 0) & (disc > 0) & (z > 0) & (z < height), t, np.inf))
        caps = []
        for z_cap in (0.0, height):
            t = (z_cap - fz) / dz  # +-inf or NaN when dz = 0: never a hit below
            rho = fp + t * dp
            inside = dot(rho, rho) < radius * radius
            caps.append(np.where(capped & inside, t, np.inf))
        t, which = _first_positive(side[0], side[1], caps[0], caps[1])
    part = np.array([SIDE, SIDE, CAP1, CAP2], dtype=np.int8)[which]
    return t, part


def box_t(o, d, apex, grad):
    """First hit with a parallelepiped by slabs in its own frame.

    ``grad`` (3, 3, k) holds the inverse of the edge matrix: grad[i] is the gradient of
    the local coordinate s_i, the box being 0 < s < 1.
    """
    rel = o - apex
    s0 = np.stack([dot(grad[i], rel) for i in range(3)])
    ds = np.stack([dot(grad[i], d) for i in range(3)])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ta, tb = -s0 / ds, (1 - s0) / ds  # +-inf where ds = 0; NaN for 0/0 (ray in a face)
    # fmin/fmax drop the NaN of a ray lying in a face plane; that slab then is
    # (+inf, +inf) or (-inf, -inf), which makes the ray miss: on the face = no hit.
    lo, hi = np.fmin(ta, tb), np.fmax(ta, tb)
    t_near, t_far = lo.max(axis=0), hi.min(axis=0)
    hit = (t_near < t_far) & (t_far > 0)
    entering = t_near > 0
    t = np.where(hit, np.where(entering, t_near, t_far), np.inf)
    axis_i = np.where(entering, lo.argmax(axis=0), hi.argmin(axis=0))
    ds_i = np.take_along_axis(np.broadcast_to(ds, lo.shape), axis_i[None], 0)[0]
    # Entering through s_i = 0 when moving up that axis; leaving through s_i = 1.
    side = np.where(entering, -np.sign(ds_i), np.sign(ds_i))
    return t, (side * (axis_i + 1)).astype(np.int8)


class Packed:
    """All objects' parameters as component-major arrays indexed by object."""

    def __init__(self, shapes: list[Shape], dtype=np.float64):
        m = len(shapes)
        self.shapes = list(shapes)
        self.kind = np.array([KIND_CODE[s.kind] for s in shapes], dtype=np.int8)
        self.center = np.zeros((3, m))  # sphere centre, cylinder c1, box apex
        self.radius = np.ones(m)
        self.axis = np.zeros((3, m))
        self.height = np.ones(m)
        self.capped = np.zeros(m, bool)
        self.grad = np.zeros((3, 3, m))
        for j, s in enumerate(shapes):
            if isinstance(s, Sphere):
                self.center[:, j], self.radius[j] = s.center, s.radius
            elif isinstance(s, Cylinder):
                self.center[:, j], self.radius[j] = s.c1, s.radius
                self.axis[:, j], self.height[j], self.capped[j] = s.axis, s.height, s.capped
            elif isinstance(s, Box):
                self.center[:, j] = s.apex
                self.grad[:, :, j] = s.grad
            else:
                raise TypeError(f"not a primitive: {s!r}")
        for name in ("center", "radius", "axis", "height", "grad"):
            setattr(self, name, getattr(self, name).astype(dtype))
        self.exact = dtype == np.float64
        # Every box face's unit normal, (3, 6 m): column 6 j + face_index(part).
        self.face_normals = np.zeros((3, len(FACES) * m))
        boxes = np.flatnonzero(self.kind == BOX)
        if len(boxes):
            grads = np.repeat(self.grad[:, :, boxes], len(FACES), axis=2)
            cols = (len(FACES) * boxes[:, None] + np.arange(len(FACES))).ravel()
            self.face_normals[:, cols] = box_normal(grads, np.tile(FACES, len(boxes))) + 0.0

    def gathered(self, kind, obj):
        """params() of one kind's objects per hit, only what that kind's surface needs."""
        take = lambda a: a.take(obj, axis=-1)  # noqa: E731
        if kind == SPHERE:
            return kind, take(self.center), take(self.radius), None, None, None, None
        if kind == CYLINDER:
            return (kind, take(self.center), take(self.radius), take(self.axis),
                    take(self.height), None, None)  # fmt: skip
        return kind, None, None, None, None, None, None

    def params(self, j, ndim: int = 2):
        """The parameters of objects ``j``: an index array (one object per pair), or one
        index broadcast over ray arrays of ``ndim`` dimensions ((3, k), or (3, h, w) blocks)."""
        if np.ndim(j) == 0:
            ones = (1,) * (ndim - 1)  # one object broadcast over many rays
            vec = lambda a: a[..., j].reshape(a.shape[:-1] + ones)  # noqa: E731
            scalar = lambda a: a[j]  # noqa: E731
            kind = self.kind[j]
        else:
            vec = lambda a: a[..., j]  # noqa: E731
            scalar = vec
            kind = None
        return (kind, vec(self.center), scalar(self.radius), vec(self.axis),
                scalar(self.height), scalar(self.capped), vec(self.grad))  # fmt: skip


def intersect_one(packed: Packed, j: int, o, d):
    """t and part of one object against rays (o, d) given as (3, ...) arrays or shared (3, 1...)."""
    kind, c, r, axis, height, capped, grad = packed.params(j, max(np.ndim(o), np.ndim(d)))
    if kind == SPHERE:
        return sphere_t(o, d, c, r)
    if kind == CYLINDER:
        return cylinder_t(o, d, c, axis, height, r, capped)
    return box_t(o, d, c, grad)


def intersect(packed: Packed, o, d, obj) -> tuple[np.ndarray, np.ndarray]:
    """t (inf = miss) and part for pairs of rays (o, d: (3, k)) and objects ``obj`` (k,)."""
    t = np.full(len(obj), np.inf)
    part = np.zeros(len(obj), np.int8)
    kinds = packed.kind[obj]
    for kind in (SPHERE, CYLINDER, BOX):
        sel = np.flatnonzero(kinds == kind)
        if not len(sel):
            continue
        j = obj[sel]
        os, ds = o[:, sel], d[:, sel]
        if kind == SPHERE:
            t[sel], part[sel] = sphere_t(os, ds, packed.center[:, j], packed.radius[j])
        elif kind == CYLINDER:
            t[sel], part[sel] = cylinder_t(
                os, ds, packed.center[:, j], packed.axis[:, j], packed.height[j],
                packed.radius[j], packed.capped[j],
            )  # fmt: skip
        else:
            t[sel], part[sel] = box_t(os, ds, packed.center[:, j], packed.grad[:, :, j])
    return t, part


def sphere_surface(p, c, r, out=None):
    """Point re-projected onto the sphere (into ``out`` if given) and its unit outward normal.

    (p - c) / r has length about 1 at a hit: normalised without under- or overflow.
    Worked in place: temporaries cost more than the arithmetic here.
    """
    n = np.subtract(p, c)
    n /= r
    length = n[0] * n[0]
    length += n[1] * n[1]
    length += n[2] * n[2]
    np.sqrt(length, out=length)
    n /= length
    point = np.multiply(n, r, out=out)
    point += c
    return point, n


def cylinder_surface(p, c1, k, height, r, part, out=None):
    """Point snapped onto the part that was hit (side or end disc; into ``out`` if given)
    and its outward normal. Worked in place, like sphere_surface()."""
    radial = np.subtract(p, c1)
    z = dot(radial, k)
    radial -= z * k
    on_side = part == SIDE
    on_cap1 = part == CAP1
    n = radial / r  # length about 1 on the side
    with np.errstate(invalid="ignore", divide="ignore"):  # a cap's centre: replaced below
        length = n[0] * n[0]
        length += n[1] * n[1]
        length += n[2] * n[2]
        np.sqrt(length, out=length)
        n /= length
    np.copyto(radial, n * r, where=on_side)  # on the side: snapped to the radius
    np.copyto(n, np.where(on_cap1, -1.0, 1.0) * k, where=~on_side)  # on a cap: its normal
    z_snap = np.where(on_side, z, np.where(on_cap1, 0.0, height))
    point = np.multiply(k, z_snap, out=out)
    point += c1
    point += radial
    return point, n


def box_normal(grad, face):
    """Unit outward normal of the hit face: ``grad`` (3, 3, k) or (3, 3, 1) per object."""
    face = face.astype(int)
    axis = np.abs(face) - 1
    rows = np.take_along_axis(np.broadcast_to(grad, (3, 3, len(face))), axis[None, None], 0)[0]
    return np.sign(face) * unit(rows)


FACES = np.array([-3, -2, -1, 1, 2, 3], np.int8)  # box part codes; index = code + 3 - (code > 0)


def face_index(part: np.ndarray) -> np.ndarray:
    """Index of box part codes in FACES."""
    return part + 3 - (part > 0)


def surface_of(kind, params, p, part, out=None) -> tuple[np.ndarray, np.ndarray]:
    """Points (into ``out`` if given; a box's are p itself) and normals of hits p (3, k)
    on objects of one kind with these parameters."""
    _, c, r, axis, height, _, grad = params
    if kind == SPHERE:
        return sphere_surface(p, c, r, out)
    if kind == CYLINDER:
        return cylinder_surface(p, c, axis, height, r, part, out)
    return p, box_normal(grad, part)


def surface(packed: Packed, o, d, t, obj, part) -> tuple[np.ndarray, np.ndarray]:
    """Hit points, re-projected onto the exact surface, and unit outward normals: (3, k) each."""
    p = np.array(np.broadcast_to(o + t * d, (3, len(obj))))
    n = np.zeros(p.shape)
    kinds = packed.kind[obj]
    for kind in (SPHERE, CYLINDER, BOX):
        sel = np.flatnonzero(kinds == kind)
        if len(sel):
            p[:, sel], n[:, sel] = surface_of(kind, packed.params(obj[sel]), p[:, sel], part[sel])
    return p, n + 0.0  # + 0.0 turns -0.0 into 0.0


def surface_kind(packed: Packed, kind, obj, o, d, t, part, point, normal) -> None:
    """surface() for hits on objects of one kind, written into ``point`` and ``normal``."""
    p = np.multiply(d, t, out=point if kind == BOX else None)
    p += o  # o + t d
    if kind == BOX:
        np.take(packed.face_normals, 6 * obj + face_index(part), axis=1, out=normal, mode="clip")
        return
    _, n = surface_of(kind, packed.gathered(kind, obj), p, part, point)
    np.add(n, 0.0, out=normal)  # + 0.0 turns -0.0 into 0.0
