"""Box: a parallelepiped, apex A and three edge vectors e1, e2, e3 of any orientation and
handedness (the seed's).

Intersection by slabs in the box's own frame: the local coordinates s = G (x - A) (G the
inverse of the edge matrix; the box is 0 < s < 1), 1/d allowed to be +-inf, min/max by
``fmin``/``fmax`` so that 0 * inf = NaN cannot leak (a ray in a face plane misses: on the
edge = no hit, the seed's rule). On a camera frame the slabs' crossing distances are a
column part plus a row part (``frame_kernel``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..pixels import Axes, Frame, FrameBatch, FrameKernel, Pinhole, ball_pairs, ball_terms, summed
from ..vec import dot, length, unit
from .base import LENGTHS, MAX_COORDINATE, UNIT_CORNERS, Kind, vec, vector_length

FACES = np.array([-3, -2, -1, 1, 2, 3], np.int8)  # part codes: -+(i + 1), s_i = 0 or 1
# A box slab this close to parallel to the rays (|grad.w| / |grad|) goes to the generic
# kernel: the column and row parts of its crossing distance would cancel.
STEEP = 1e-3


@dataclass(frozen=True)
class Box(Kind):
    name: str
    apex: np.ndarray
    edges: np.ndarray  # rows e1, e2, e3
    kind = "box"
    JSON = (
        {
            "apex": "[x, y, z]: a corner",
            "edges": "[e1, e2, e3]: the three edges from it (a parallelepiped: any three "
            "that span a volume)",
        },
    )
    _cache: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "apex", vec(self.apex, "apex"))
        e = np.asarray(self.edges, dtype=np.float64).reshape(3, 3)
        if not np.all(np.isfinite(e)):
            raise ValueError("edges must be finite")
        norms, spans = _spans(e[None])
        for i, edge in enumerate(norms[0].tolist()):
            if not LENGTHS[0] <= edge <= LENGTHS[1]:
                vector_length(e[i], f"edge {i + 1}'s length")
        if not spans[0]:
            raise ValueError("edges must span a volume (they are degenerate)")
        object.__setattr__(self, "edges", e)
        object.__setattr__(self, "_cache", _derived(self.apex[None], e[None])[0])

    @classmethod
    def many(cls, name: str, apex: np.ndarray, edges: np.ndarray) -> list[Box | None]:
        """n boxes ``apex`` (n, 3), ``edges`` (n, 3, 3) at once, each as the constructor
        makes it, and None for those it would refuse (out of range or degenerate): a
        scatter's placed instances and offsets, without a constructor call each."""
        apex = np.array(apex, dtype=np.float64).reshape(-1, 3)
        edges = np.array(edges, dtype=np.float64).reshape(-1, 3, 3)
        with np.errstate(all="ignore"):
            norms, spans = _spans(edges)
            ok = (
                np.isfinite(apex).all(axis=1)
                & (np.abs(apex).max(axis=1) <= MAX_COORDINATE)
                & np.isfinite(edges).all(axis=(1, 2))
                & ((norms >= LENGTHS[0]) & (norms <= LENGTHS[1])).all(axis=1)
                & spans
            )
        keep = np.flatnonzero(ok)
        caches = _derived(apex[keep], edges[keep])
        out: list[Box | None] = [None] * len(apex)
        for k, cache in zip(keep.tolist(), caches, strict=True):
            box = object.__new__(cls)
            box.__dict__.update(name=name, apex=apex[k], edges=edges[k], _cache=cache)
            out[k] = box
        return out

    @property
    def grad(self) -> np.ndarray:
        """The gradients (3, 3), as rows, of the local coordinates s (the box is 0 < s < 1)."""
        return self._cache["grad"]

    def vertices(self) -> np.ndarray:
        """The corners (8, 3), apex + any sum of edges (index 4 i + 2 j + k)."""
        return self._cache["vertices"]

    def is_axis_aligned(self) -> bool:
        return bool(np.all(np.count_nonzero(self.edges, axis=1) <= 1))

    # -- parameters
    def params(self) -> dict:
        return {"apex": self.apex.tolist(), "edges": self.edges.tolist()}

    @classmethod
    def read(cls, name, fields) -> Box:
        return cls(name, fields.vector("apex"), fields.vectors("edges", 3))

    # -- bounds
    def corners(self) -> np.ndarray:
        return self.vertices()

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        if bounds == "exercise":
            # The seed's definition: min/max over the vertices.
            p = self.vertices() @ axis
            return float(p.min()), float(p.max())
        # Exact and cheaper: a + sum of the negative / positive edge projections.
        # For axis-aligned edges this is the seed's a_x + min(x1, x2, x3).
        a = float(self.apex @ axis)
        x = (self.edges @ axis).tolist()
        return a + sum(e for e in x if e < 0), a + sum(e for e in x if e > 0)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        return self._cache["sphere"]

    # -- intersection
    @staticmethod
    def pack(shapes) -> dict:
        grad = np.stack([s.grad for s in shapes], axis=-1)  # (3, 3, m)
        m = len(shapes)
        faces = np.repeat(grad, len(FACES), axis=2)
        normals = box_normal(faces, np.tile(FACES, m)) + 0.0
        return {
            "apex": np.array([s.apex for s in shapes]).T.reshape(3, -1),
            "grad": grad,
            "face_normals": np.ascontiguousarray(
                normals.reshape(3, m, len(FACES)).transpose(0, 2, 1)
            ),
        }

    @staticmethod
    def hit(p, o, d):
        return box_t(o, d, p["apex"], p["grad"])

    @staticmethod
    def surface(p, x, part, out=None):
        """The hit points themselves (on their face by the slabs) and the face's normal,
        looked up in the packed table of face normals."""
        table = p["face_normals"]  # (3, 6, k): one object per hit, or (3, 6, 1) shared
        face = (part + 3 - (part > 0)).astype(np.intp)
        if table.shape[-1] == 1:
            normal = table[:, face, 0]
        else:
            normal = table[:, face, np.arange(table.shape[-1])]
        if out is not None:
            out[...] = x
            x = out
        return x, normal

    def frame_kernel(self, frame: Frame) -> FrameKernel | None:
        axes, pin = frame.axes, frame.pin
        if axes is not None:
            if not frame.ahead > 1e-9 * (1 + abs(axes.z)):
                return None
            slabs = box_slabs(axes, self)
            return None if slabs is None else FrameKernel(lambda rs, cs: ortho_box(slabs, rs, cs))
        s0, gc = slab_terms(pin, self.grad[None], self.apex[None])
        if _camera_inside(s0)[0]:
            return None  # the camera inside (or on) the box: exits too, generic kernel
        return FrameKernel(persp_box(pin, s0[0].tolist(), gc[0]))

    @staticmethod
    def frame_batch(pin, shapes, blocks, balls) -> FrameBatch:
        """persp_box's arithmetic pair by pair (the same products in the same order: its
        bits), for the boxes it would take: their bounding spheres wholly beyond the near
        plane, the camera outside them; ``ok`` their bounding spheres' test (``conic``'s)."""
        grad = np.array([b.grad for b in shapes])
        s0, gc = slab_terms(pin, grad, np.array([b.apex for b in shapes]))
        terms = ball_terms(pin, *balls)
        taken = pin.balls_beyond_near(terms) & (terms.k > 1e-9 * terms.r2) & ~_camera_inside(s0)
        # Each box's slabs in persp_box's order: those the camera is outside of first.
        order = np.argsort((s0 >= 0) & (s0 <= 1), axis=1, kind="stable")
        s_of = np.take_along_axis(s0, order, 1)
        g_of = np.take_along_axis(gc, order[..., None], 1)
        code = (order + 1).astype(np.int8)
        x_all, y_all, z, near = pin.x, pin.y, pin.z, pin.near
        n0, n1 = pin.n

        def run(p):
            ml, disc = ball_pairs(pin, terms, p)
            ok = (ml > 0) & (disc > 0)
            t, part = np.full(len(ok), np.inf), np.zeros(len(ok), np.int8)
            # The slabs only where the bounding sphere's test passes: no other pair enters.
            at = np.flatnonzero(ok)
            t[at], part[at] = slabs(p.rows[at], p.cols[at], p.j[at])
            return t, part, ok

        def slabs(rows, cols, j):
            x, y = x_all[cols], y_all[rows]
            for q in range(3):
                s, g, c = s_of[j, q], g_of[j, q], code[j, q]
                ds = (g[:, 0] * x + g[:, 2] * z) + g[:, 1] * y
                with np.errstate(divide="ignore", invalid="ignore"):
                    ta, tb = -s / ds, (1 - s) / ds
                below = s < 0
                lo_out, hi_out = np.where(below, ta, tb), np.where(below, tb, ta)
                entry = np.where(below, -c, c)
                if q == 0:  # outside: the first slab always is
                    t_near, t_far, part = lo_out, hi_out, entry
                    continue
                outside = below | (s > 1)
                lo = np.where(outside, lo_out, np.fmin(ta, tb))
                hi = np.where(outside, hi_out, np.fmax(ta, tb))
                part = np.where(outside & (lo > t_near), entry, part)
                t_near, t_far = np.maximum(t_near, lo), np.minimum(t_far, hi)
            hit = (t_near < t_far) & (t_near > 0)
            if near:
                t_near -= near
            t_near *= np.sqrt(n0[cols] + n1[rows])
            return np.where(hit, t_near, np.inf), part

        return FrameBatch(taken, run)

    # -- comparison
    def surface_parts(self, points):
        return Box.surface_parts_many([self], np.zeros(len(points), np.intp), points)

    @staticmethod
    def surface_parts_many(shapes, which, points):
        """Distances to the six faces' parallelograms and their outward normals, each
        point with its own box's local coordinates."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        used, at = np.unique(which, return_inverse=True)  # the boxes these points are of
        grads = np.array([shapes[j].grad for j in used.tolist()])  # row i: grad of s_i
        apexes = np.array([shapes[j].apex for j in used.tolist()])
        heights = 1.0 / np.linalg.norm(grads, axis=2)  # distance between opposite faces
        grad, height = grads[at], heights[at]  # (n, 3, 3), (n, 3)
        s = np.einsum("nij,nj->ni", grad, p - apexes[at])
        excess = np.maximum(np.maximum(-s, s - 1), 0) * height  # outside the slab, per axis
        dist = np.empty((len(p), 6))
        normals = np.empty((len(p), 6, 3))
        for i in range(3):
            others = [j for j in range(3) if j != i]
            aside = np.linalg.norm(excess[:, others], axis=1)  # off the face's parallelogram
            outward = grad[:, i] * height[:, i, None]
            for k, (val, sign) in enumerate(((0.0, -1.0), (1.0, 1.0))):
                dist[:, 2 * i + k] = np.hypot((s[:, i] - val) * height[:, i], aside)
                normals[:, 2 * i + k] = sign * outward
        return dist, normals

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        s = (p - self.apex) @ self.grad.T
        return np.all((s > 0) & (s < 1), axis=1)

    def moved(self, lin, t) -> Box:
        return Box(self.name, lin @ self.apex + t, self.edges @ lin.T)

    def moved_all(self, lin, t) -> list[Box | None]:
        apex = lin @ self.apex + t
        return Box.many(self.name, apex, self.edges @ np.swapaxes(lin, 1, 2))

    def offset(self, distance, shell=False) -> Box:
        """Every face moved outward (distance > 0) or inward by ``distance``."""
        return _offsets([self], np.array([distance]))[0]

    @staticmethod
    def offset_all(shapes, distances, shell=False) -> list[Box]:
        return _offsets(shapes, np.asarray(distances, dtype=np.float64))


def _offsets(boxes: list[Box], distance: np.ndarray) -> list[Box]:
    """The boxes with every face moved outward (distance (n,) > 0) or inward, at most
    0.49 of the distance between opposite faces inward."""
    grad = np.array([b.grad for b in boxes])  # (n, 3, 3)
    edges = np.array([b.edges for b in boxes])
    apex = np.array([b.apex for b in boxes])
    heights = 1.0 / np.sqrt(np.einsum("nij,nij->ni", grad, grad))  # between opposite faces
    frac = np.maximum(distance[:, None], -0.49 * heights) / heights
    moved_apex = apex - np.einsum("ni,nij->nj", frac, edges)
    made = Box.many("", moved_apex, edges * (1 + 2 * frac)[..., None])
    out = []
    for b, new, k in zip(boxes, made, range(len(boxes)), strict=True):
        if new is None:  # refused: the constructor names why
            new = Box(b.name, apex[k] - frac[k] @ edges[k], edges[k] * (1 + 2 * frac[k])[:, None])
        new.__dict__["name"] = b.name  # its own new object
        out.append(new)
    return out


def _spans(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edge lengths (n, 3) of n boxes' edges (n, 3, 3), and whether they span a volume
    (n,): |det| above 1e-12 of the lengths' product."""
    with np.errstate(all="ignore"):  # out of range or singular: named by the caller
        norms = np.linalg.norm(edges, axis=2)
        det = np.linalg.det(edges)
    scale = np.prod(norms, axis=1)
    return norms, (scale != 0) & (np.abs(det) > 1e-12 * scale)


def _derived(apex: np.ndarray, edges: np.ndarray) -> list[dict]:
    """What n boxes ``apex`` (n, 3), ``edges`` (n, 3, 3) derive from their parameters:
    their local coordinates' gradients, corners and bounding spheres."""
    grad = np.linalg.inv(np.swapaxes(edges, 1, 2))
    vertices = apex[:, None, :] + UNIT_CORNERS @ edges
    centre = apex + edges.sum(axis=1) / 2
    radius = np.sqrt(((vertices - centre[:, None]) ** 2).sum(axis=2)).max(axis=1)
    return [
        {"grad": g, "vertices": v, "sphere": (c, r)}
        for g, v, c, r in zip(grad, vertices, centre, radius.tolist(), strict=True)
    ]


def box_t(o, d, apex, grad):
    """The first hit of rays ``o``, ``d`` (3, ...) with parallelepipeds (``apex``
    (3, ...)) by slabs in their own frame: t (...), inf for a miss, and the face (...)
    int8.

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


def box_normal(grad, face):
    """Unit outward normals (3, k) of the hit faces ``face`` (k,): ``grad`` (3, 3, k) or
    (3, 3, 1) per object."""
    face = face.astype(int)
    axis = np.abs(face) - 1
    rows = np.take_along_axis(np.broadcast_to(grad, (3, 3, len(face))), axis[None, None], 0)[0]
    return np.sign(face) * unit(rows)


def box_slabs(axes: Axes, box: Box):
    """Per local axis: its slab's gradient along the rays, the column part (C,) and row
    part (R,) of the origins' local coordinate, and the entry face's part code; None if a
    slab is too close to parallel to the rays."""
    grad = box.grad
    along = (grad @ axes.w).tolist()
    for g, ds in zip(grad, along, strict=True):
        if abs(ds) < STEEP * length(g) and ds != 0:
            return None
    g_c = grad @ (axes.cols - box.apex[:, None])  # s of the origins: column part
    g_r = grad @ axes.rows  # and row part
    return [(ds, g_c[i], g_r[i], np.int8(-np.sign(ds) * (i + 1))) for i, ds in enumerate(along)]


def ortho_box(slabs, rs: slice, cs: slice):
    """Near hit of parallel rays with a box wholly in front of the camera's plane (its
    ``box_slabs``) over a block's slices: t and part (rows, cols)."""
    near = far = None
    inside = True
    parts = []
    for ds, g_c, g_r, entry in slabs:
        if ds == 0:  # parallel to the slab: inside it or a miss, for every t
            s0 = g_c[None, cs] + g_r[rs, None]
            inside = inside & (s0 > 0) & (s0 < 1)
            continue
        lo_c, hi_c = -g_c[cs] / ds, (1 - g_c[cs]) / ds
        if ds < 0:
            lo_c, hi_c = hi_c, lo_c
        row = -g_r[rs, None] / ds
        lo, hi = lo_c[None, :] + row, hi_c[None, :] + row
        parts.append((lo, entry))
        near = lo if near is None else np.maximum(near, lo)
        far = hi if far is None else np.minimum(far, hi)
    part = parts[0][1]
    if len(parts) > 1:  # argmax over the entries, the first on a tie
        (lo0, p0), (lo1, p1) = parts[:2]
        part = np.where(lo1 > lo0, p1, p0)
        if len(parts) == 3:
            part = np.where(parts[2][0] > np.maximum(lo0, lo1), parts[2][1], part)
    hit = (near < far) & inside
    return np.where(hit, near, np.inf), part


def slab_terms(pin: Pinhole, grad: np.ndarray, apex: np.ndarray) -> tuple:
    """For m boxes (``grad`` (m, 3, 3), ``apex`` (m, 3)) seen from a pinhole: the origin's
    local coordinates s0 (m, 3) and each slab's gradient in the scaled camera axes, gc
    (m, 3, 3) (g.L = gc0 x + gc2 z + gc1 y), coordinate by coordinate, each a sum of
    products in one order: one box's and a thousand boxes' are the same bits."""
    rel = pin.origin - apex
    s0 = grad[..., 0] * rel[:, None, 0] + grad[..., 1] * rel[:, None, 1]
    s0 = s0 + grad[..., 2] * rel[:, None, 2]
    return s0, pin.scaled(grad)


def _camera_inside(s0: np.ndarray) -> np.ndarray:
    """Whether the camera lies inside (or on) each box (m,), by its local coordinates."""
    return ((s0 > -1e-9) & (s0 < 1 + 1e-9)).all(axis=1)


def persp_box(pin: Pinhole, s0: list, gc: np.ndarray):
    """Near hit of rays from one origin outside a box, as f(rs, cs) -> (t, part), t and
    part (rows, cols); ``s0``, ``gc`` its ``slab_terms``.

    The slabs of the generic kernel in units of |L|, the origin's local coordinates s
    shared and each slab's L.grad a column part plus a row part. For a slab the origin
    lies outside (s < 0 or s > 1) the entry face is the one facing it: a ray going the
    other way has both crossings behind it and misses. A slab around the origin is
    crossed once ahead and once behind: its entry is never the nearest of a hit.
    """
    slabs = [(s0[i], pin.parts(*gc[i].tolist()), i + 1) for i in range(3)]
    slabs.sort(key=lambda slab: 0 <= slab[0] <= 1)  # stable: outside slabs first, in order

    def kernel(rs: slice, cs: slice):
        near = far = part = None
        for s, g, code in slabs:
            ds = summed(g, rs, cs)
            ta, tb = -s / ds, (1 - s) / ds  # +-inf where ds = 0; NaN on the face plane
            if s < 0 or s > 1:
                lo, hi, entry = (ta, tb, -code) if s < 0 else (tb, ta, code)
                if near is None:
                    near, far, part = lo, hi, np.int8(entry)
                    continue
                part = np.where(lo > near, np.int8(entry), part)  # first on a tie
            else:
                lo, hi = np.fmin(ta, tb), np.fmax(ta, tb)
            near, far = np.maximum(near, lo), np.minimum(far, hi)
        hit = (near < far) & (near > 0)
        return np.where(hit, pin.distance(near, rs, cs), np.inf), part

    return kernel
