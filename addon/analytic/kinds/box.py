"""Box: a parallelepiped, apex A and three edge vectors e1, e2, e3 of any orientation and
handedness (the seed's).

Intersection by slabs in the box's own frame: the local coordinates s = G (x - A) (G the
inverse of the edge matrix; the box is 0 < s < 1), 1/d allowed to be +-inf, min/max by
``fmin``/``fmax`` so that 0 * inf = NaN cannot leak (a ray in a face plane misses: on the
edge = no hit, the seed's rule). On a camera frame the slabs' crossing distances are a
column part plus a row part (``frame_kernel``).

Recognised from any closed mesh whose triangles tile the six faces of a parallelepiped:
Blender's cube under any transform (sheared too), a subdivided cube, a square prism
whatever its cap fill.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..pixels import Axes, Pinhole, summed
from ..recognise.mesh import (
    ON_SURFACE,
    PARALLEL,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    affine,
)
from ..vec import angle_deg, cross_rows, dot, length, norm_rows, unit
from .base import (
    LENGTHS,
    UNIT_CORNERS,
    Kind,
    MeshArrays,
    parallelepiped,
    transform,
    vec,
    vector_length,
)

FACES = np.array([-3, -2, -1, 1, 2, 3], np.int8)  # part codes: -+(i + 1), s_i = 0 or 1
# A box slab this close to parallel to the rays (|grad.w| / |grad|) goes to the generic
# kernel: the column and row parts of its crossing distance would cancel.
STEEP = 1e-3


@dataclass(frozen=True)
class Box(Kind):
    name: str
    apex: np.ndarray
    edges: np.ndarray  # rows e1, e2, e3
    key = "box"
    kind = "box"
    JSON = (
        {
            "apex": "[x, y, z]: a corner",
            "edges": "[e1, e2, e3]: the three edges from it (a parallelepiped: any three "
            "that span a volume)",
        },
    )
    NO_RESOLUTION = "a box's faces are flat: its mesh is its exact surface at any resolution"
    own_frame = True
    _cache: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "apex", vec(self.apex, "apex"))
        e = np.asarray(self.edges, dtype=np.float64).reshape(3, 3)
        if not np.all(np.isfinite(e)):
            raise ValueError("edges must be finite")
        with np.errstate(all="ignore"):  # out of range: named by vector_length
            norms = np.linalg.norm(e, axis=1)
        for i, edge in enumerate(norms.tolist()):
            if not LENGTHS[0] <= edge <= LENGTHS[1]:
                vector_length(e[i], f"edge {i + 1}'s length")
        scale = float(np.prod(norms))
        with np.errstate(divide="ignore", invalid="ignore"):  # singular: no warning, a reason
            det = np.linalg.det(e)
        if scale == 0 or not abs(det) > 1e-12 * scale:
            raise ValueError("edges must span a volume (they are degenerate)")
        object.__setattr__(self, "edges", e)
        vertices = parallelepiped(self.apex, e)
        centre = self.apex + e.sum(axis=0) / 2
        radius = float(np.linalg.norm(vertices - centre, axis=1).max())
        object.__setattr__(
            self,
            "_cache",
            {"grad": np.linalg.inv(e.T), "vertices": vertices, "sphere": (centre, radius)},
        )

    @property
    def grad(self) -> np.ndarray:
        """Rows: the gradients of the local coordinates s (the box is 0 < s < 1)."""
        return self._cache["grad"]

    def vertices(self) -> np.ndarray:
        """The 8 corners, apex + any sum of edges (index 4 i + 2 j + k)."""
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

    @staticmethod
    def surface_at(p, local, x, part, out=None):
        """surface() of hits on objects ``local`` of the whole pack: the face normal taken
        from the flat table (face f of object j at f m + j), without gathering the rest."""
        m = p["face_normals"].shape[2]
        table = p["face_normals"].reshape(3, -1)
        normal = np.empty(x.shape)
        index = (part + 3 - (part > 0)) * m + local
        np.take(table, index, axis=1, out=normal, mode="clip")
        if out is not None:
            out[...] = x
            x = out
        return x, normal

    def frame_kernel(self, axes, pin, how, block, reach, test):
        if axes is not None:
            if not reach[0] - axes.z > 1e-9 * (1 + abs(axes.z)):
                return None
            slabs = box_slabs(axes, self)
            return None if slabs is None else (lambda rs, cs: ortho_box(slabs, rs, cs))
        local = (self.grad @ (pin.origin - self.apex)).tolist()
        if all(-1e-9 < s < 1 + 1e-9 for s in local):
            return None  # the camera inside (or on) the box: exits too, generic kernel
        return persp_box(pin, self), False

    # -- comparison
    def surface_parts(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        grad = self.grad  # row i: gradient of the local coordinate s_i
        height = 1.0 / np.linalg.norm(grad, axis=1)  # distance between opposite faces
        s = (p - self.apex) @ grad.T
        excess = np.maximum(np.maximum(-s, s - 1), 0) * height  # outside the slab, per axis
        dist, normals = [], []
        for i in range(3):
            others = [j for j in range(3) if j != i]
            aside = np.linalg.norm(excess[:, others], axis=1)  # off the face's parallelogram
            for val, sign in ((0.0, -1.0), (1.0, 1.0)):
                dist.append(np.hypot((s[:, i] - val) * height[i], aside))
                normals.append(np.broadcast_to(sign * grad[i] * height[i], p.shape))
        return np.stack(dist, axis=1), np.stack(normals, axis=1)

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        s = (p - self.apex) @ self.grad.T
        return np.all((s > 0) & (s < 1), axis=1)

    def offset(self, distance, shell=False) -> Box:
        """Every face moved outward (distance > 0) or inward by ``distance``."""
        heights = 1.0 / np.linalg.norm(self.grad, axis=1)  # distance between opposite faces
        d = np.maximum(distance, -0.49 * heights)
        frac = d / heights
        return Box(self.name, self.apex - frac @ self.edges, self.edges * (1 + 2 * frac)[:, None])

    # -- meshes
    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return box_from(mesh, local)

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        """A cube (vertices +-1) mapped by [e1/2 e2/2 e3/2]: its own (-1, -1, -1) corner is
        the apex, so the recogniser gives back apex and edges."""
        verts = UNIT_CORNERS * 2 - 1
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        centre = self.apex + self.edges.sum(axis=0) / 2
        m = self.edges.T / 2
        return MeshArrays(verts, quads, transform(m, centre), {"mesh": "cube"})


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


def box_normal(grad, face):
    """Unit outward normal of the hit face: ``grad`` (3, 3, k) or (3, 3, 1) per object."""
    face = face.astype(int)
    axis = np.abs(face) - 1
    rows = np.take_along_axis(np.broadcast_to(grad, (3, 3, len(face))), axis[None, None], 0)[0]
    return np.sign(face) * unit(rows)


def box_slabs(axes: Axes, box: Box):
    """Per local axis: (column part, row part) of the slab entry and exit distances, and
    the entry face's part code; None if a slab is too close to parallel to the rays."""
    grad = box.grad
    along = (grad @ axes.w).tolist()
    for g, ds in zip(grad, along, strict=True):
        if abs(ds) < STEEP * length(g) and ds != 0:
            return None
    g_c = grad @ (axes.cols - box.apex[:, None])  # s of the origins: column part
    g_r = grad @ axes.rows  # and row part
    return [(ds, g_c[i], g_r[i], np.int8(-np.sign(ds) * (i + 1))) for i, ds in enumerate(along)]


def ortho_box(slabs, rs: slice, cs: slice):
    """Near hit of parallel rays with a box wholly in front of the camera's plane."""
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


def persp_box(pin: Pinhole, box: Box):
    """Near hit of rays from one origin outside a box, as f(rs, cs) -> (t, part).

    The slabs of the generic kernel in units of |L|, the origin's local coordinates s
    shared and each slab's L.grad a column part plus a row part. For a slab the origin
    lies outside (s < 0 or s > 1) the entry face is the one facing it: a ray going the
    other way has both crossings behind it and misses. A slab around the origin is
    crossed once ahead and once behind: its entry is never the nearest of a hit.
    """
    s0 = box.grad @ (pin.origin - box.apex)
    slabs = [
        (float(s0[i]), part, i + 1)
        for i, part in enumerate(zip(*pin.linear(box.grad), strict=True))
    ]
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


# -- meshes -------------------------------------------------------------------------


def box_from(mesh: Mesh, local: np.ndarray) -> Recognition:
    """A parallelepiped whose six faces the triangles tile. ``local`` maps world points to
    the mesh's own coordinates, where the apex and the order of the edges are chosen (so a
    cube's apex is its own (-1, -1, -1) corner, as it was built)."""
    mesh.check_closed()
    axes, left = [], np.ones(len(mesh.t), bool)
    while left.any():  # group the faces by normal direction, largest first
        if len(axes) == 3:
            raise NotPrimitive("has faces in more than three directions")
        ref = mesh.normal[np.argmax(np.where(left, mesh.area2, -1.0))]  # the first largest
        left &= 1 - np.abs(mesh.normal @ ref) > PARALLEL
        axes.append(ref)
    if len(axes) != 3:
        raise NotPrimitive("has faces in fewer than three directions")
    n = np.array(axes)
    if abs(np.linalg.det(n)) < 1e-6:
        raise NotPrimitive("its face directions do not span a volume")
    h = mesh.v @ n.T  # (V, 3) heights along each face normal
    lo, hi = h.min(axis=0), h.max(axis=0)
    tol = mesh.tol
    tri_h = np.take(h, mesh.t, axis=0)  # (T, 3 vertices, 3 axes)
    # (T, 6): the triangle lies in that face (its three vertices do), at lo then at hi.
    on = np.concatenate(
        [(np.abs(tri_h - lo) <= tol).all(axis=1), (np.abs(tri_h - hi) <= tol).all(axis=1)], axis=1
    )
    if not np.all(on.sum(axis=1) == 1):
        raise NotPrimitive("has faces across the inside of a parallelepiped")
    # The corners: where three face planes meet; each face's triangles must tile it.
    inv = np.linalg.inv(n)
    corners = (np.where(UNIT_CORNERS.astype(bool), hi, lo)) @ inv.T  # (8, 3)
    edges_w = corners[[4, 2, 1]] - corners[0]
    face = norm_rows(cross_rows(edges_w[[1, 0, 0]], edges_w[[2, 2, 1]]))  # face a: the other two
    face = np.r_[face, face]
    area = mesh.area2 @ on / 2
    if np.any(np.abs(area - face) > ON_SURFACE * face):
        raise NotPrimitive("its faces do not cover a parallelepiped")
    if norm_rows(mesh.v[None] - corners[:, None]).min(axis=1).max() > tol:
        raise NotPrimitive("a parallelepiped's corner is not a vertex")
    # Apex and edges as the mesh was built: its own lowest corner, edges along its axes.
    own = affine(local, corners)
    apex_i = int(np.lexsort((own[:, 2], own[:, 1], own[:, 0], own.sum(axis=1)))[0])
    ends = [apex_i ^ 4, apex_i ^ 2, apex_i ^ 1]  # the corners one edge away (4 i + 2 j + k)
    edges = corners[ends] - corners[apex_i]
    order = np.argsort(np.argmax(np.abs(own[ends] - own[apex_i]), axis=1), kind="stable")
    try:
        shape = Box("", corners[apex_i], edges[order])
    except ValueError as err:
        raise NotPrimitive(f"is a box under a degenerate transform ({err})") from None
    detail = {"mesh": "cube"} if len(mesh.v) == 8 else {"mesh": "box", "vertices": len(mesh.v)}
    return Recognition(shape, deviation=box_deviation(mesh, n, lo, hi, tri_h, on), detail=detail)


def box_deviation(mesh: Mesh, n: np.ndarray, lo, hi, tri_h: np.ndarray, on) -> Deviation:
    """The mesh's deviation from its box: how far a face's vertices lie inside its plane
    (the planes pass through the outermost vertices: none lies outside), and the angle of
    each triangle's normal to its face's. Flat triangles are farthest at a vertex. Zero
    for a box built exactly; a vertex moved by 1e-4 moves its faces' triangles so far."""
    which = on.argmax(axis=1)  # per triangle its face: axis which % 3, at lo (< 3) or hi
    axis = which % 3
    plane = np.where(which < 3, lo[axis], hi[axis])
    heights = np.take_along_axis(tri_h, axis[:, None, None], axis=2)[..., 0]  # (T, 3)
    gap = float(np.abs(heights - plane[:, None]).max(initial=0))
    if gap <= 16 * np.finfo(float).eps * float(np.abs(mesh.v).max(initial=0)):
        gap = 0.0  # the rounding of the heights themselves: a box built exactly
    turn = angle_deg(mesh.normal, n[axis])  # to the face's normal, or its opposite
    return Deviation(gap, 0.0, float(np.minimum(turn, 180 - turn).max(initial=0)))
