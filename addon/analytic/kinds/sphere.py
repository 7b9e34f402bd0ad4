"""Sphere: centre C and radius r (the seed's), and the mesh structures of Blender's spheres.

Intersection by the closest approach, never b^2 - 4ac: with f = o - C and unit d, the
closest approach l = f - (f.d) d has an accurate length even when |f| >> r, disc =
r^2 - |l|^2 = (r - |l|)(r + |l|), and the roots are q and k/q with q = -b - sign(b) sqrt(disc)
(Ray Tracing Gems ch. 7, pbrt-v4 ``Sphere``). On a camera frame the same arithmetic runs
on the frame's column and row parts (``frame_kernel``).

A UV sphere (two poles, rings of latitude of one regular polygon each, triangles
between neighbouring rings) and an ico sphere (a subdivided icosahedron) are what Blender
builds; vertices merely lying on one sphere are not enough (a bevelled cube's do).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..pixels import Axes, Conic, Pinhole
from ..recognise.mesh import (
    COARSEST,
    ON_SURFACE,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    levels,
    perpendicular,
    ring_angles,
    same_angles_rows,
)
from ..vec import (
    angle_deg,
    diff_of_squares,
    dot,
    first_positive,
    length,
    max_rows,
    min_rows,
    norm,
    norm_rows,
    roots,
    unit_rows,
)
from .base import Kind, MeshArrays, box_around, positive_length, transform, vec
from .resolution import Resolution

ICO_LEVELS = 8  # Blender's ico sphere goes up to 10 subdivisions; 4^8 faces is 1.3 M triangles
# Blender's UV sphere takes up to 100,000 segments; the ones suggested are even, with
# rings = segments / 2 as its default (32, 16) has them.
MAX_SEGMENTS = 100_000
ICO_MAX = 10  # Blender's most subdivisions
# A unit ico sphere's (gap, normal spread in degrees) at 1 ... 8 subdivisions, measured on
# Blender's own (bmesh create_icosphere, float32 vertices); each subdivision halves the
# edges, so beyond 8 the gap falls by 4 and the angle by 2 a level.
ICO_DEVIATION = (
    (0.2053563, 37.37809),
    (0.06582878, 20.90535),
    (0.01775338, 10.81243),
    (0.004528500, 5.454801),
    (0.001137941, 2.733669),
    (2.848766e-4, 1.367751),
    (7.126841e-5, 0.6842260),
    (1.788507e-5, 0.3430435),
)


@dataclass(frozen=True)
class Sphere(Kind):
    name: str
    center: np.ndarray
    radius: float
    key = "sphere"
    kind = "sphere"
    JSON = ({"center": "[x, y, z]", "radius": "r > 0"},)
    _corners: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", vec(self.center, "center"))
        r = positive_length(self.radius, "radius")
        object.__setattr__(self, "radius", r)
        c, (e1, e2, e3) = self.center, np.eye(3) * r
        object.__setattr__(self, "_corners", box_around(np.array((c - e3, c + e3)), e1, e2))

    # -- parameters
    def params(self) -> dict:
        return {"center": self.center.tolist(), "radius": self.radius}

    @classmethod
    def read(cls, name, fields) -> Sphere:
        return cls(name, fields.vector("center"), fields.number("radius"))

    # -- bounds
    def corners(self) -> np.ndarray:
        return self._corners

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        c = float(self.center @ axis)
        return c - self.radius, c + self.radius

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        return self.center, self.radius

    def image_disc(self, u, v, w, bounds):
        if bounds != "tight":
            return None
        return np.array([self.center @ u, self.center @ v]), self.radius

    # -- intersection
    @staticmethod
    def pack(shapes) -> dict:
        return {
            "center": np.array([s.center for s in shapes]).T.reshape(3, -1),
            "radius": np.array([s.radius for s in shapes]),
        }

    @staticmethod
    def hit(p, o, d):
        return sphere_t(o, d, p["center"], p["radius"])

    @staticmethod
    def surface(p, x, part, out=None):
        return sphere_surface(x, p["center"], p["radius"], out)

    def frame_kernel(self, axes, pin, how, block, reach, test):
        if axes is not None:
            if reach[0] - axes.z >= self.radius:  # wholly in front of the camera's plane
                return ortho_sphere(axes, self)
            return None
        if test is None or length(pin.origin - self.center) <= self.radius * (1 + 1e-9):
            return None  # the camera inside (or on) the sphere: the far root, generic kernel
        return persp_sphere(pin, self, test), True

    # -- comparison
    def surface_parts(self, points):
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.center
        dist = np.abs(np.linalg.norm(rel, axis=1) - self.radius)
        return dist[:, None], unit_rows(rel)[:, None, :]

    def contains(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.linalg.norm(p - self.center, axis=1) < self.radius

    def offset(self, distance, shell=False) -> Sphere:
        return Sphere(self.name, self.center, max(self.radius + distance, 1e-6 * self.radius))

    def curvature_radius(self) -> float:
        return self.radius

    def as_affine(self):
        from .ellipsoid import Ellipsoid

        return Ellipsoid(self.name, self.center, np.eye(3) * self.radius)

    # -- meshes
    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        if mesh.mapped is not None and len(mesh.v) >= 50:
            # A copy of a mesh on an ellipsoid whose image is not round: vertices in every
            # direction on it are 5e-4 of its size from any sphere, five times the fit's
            # tolerance below.
            axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.affine_axes
            spread = np.linalg.svd(axes, compute_uv=False)
            if spread[0] > spread[-1] * (1 + 1e-3):
                raise NotPrimitive("its vertices are not on one sphere")
        c, radius = sphere_fit(mesh.v)
        rho = norm_rows(mesh.v - c)
        if np.abs(rho - radius).max() > ON_SURFACE * radius:
            raise NotPrimitive("its vertices are not on one sphere")
        known = mesh.known(cls)  # a linked duplicate's: its structure is its own mesh's
        detail = dict(known.detail) if known is not None else sphere_structure(mesh, c)
        if known is not None and "axis" in detail:  # its own poles' axis, mapped
            to_world = mesh.mapped.matrix[:3, :3] @ np.asarray(detail["axis"])
            detail["axis"] = [float(x) for x in to_world / np.linalg.norm(to_world)]
        deviation = sphere_deviation(mesh, c, radius)
        return Recognition(Sphere("", c, radius), deviation=deviation, detail=detail)

    def mesh(self, segments=64, rings=None, fill=None) -> MeshArrays:
        verts, faces = uv_sphere(segments, rings or max(3, segments // 2))
        return MeshArrays(
            verts,
            faces,
            transform(np.eye(3) * self.radius, self.center),
            {"mesh": "uv_sphere", "segments": segments},
        )

    # -- mesh resolution
    def resolution_levels(self, detail):
        return sphere_levels(detail)

    def resolution_at(self, level, detail):
        if detail.get("mesh") == "ico_sphere":
            return ico_resolution(level, self.radius, 1.0)
        return uv_resolution(level, level // 2, self.radius)

    def resolution_now(self, detail):
        if detail.get("mesh") == "ico_sphere":
            return ico_resolution(detail["subdivisions"], self.radius, 1.0)
        if detail.get("mesh") == "uv_sphere":
            return uv_resolution(detail["segments"], detail["rings"], self.radius)
        return None


# -- kernels ------------------------------------------------------------------------


def sphere_t(o, d, center, radius):
    """Ray parameter of the first hit with a sphere (unit d)."""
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
    """Point re-projected onto the sphere (into ``out`` if given) and its unit outward normal.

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


def ortho_sphere(axes: Axes, s: Sphere):
    """Near hit of parallel rays with a sphere wholly in front of the camera's plane, as
    f(rs, cs) -> (t, part).

    o - c is the column part less the centre (the large coordinates cancel first) plus
    the row part, so its components along u, v and w are each a column part plus a row
    part; along w it is b = (o - c).w, the same for every pixel to the rounding of the
    origins (kept, as the origins are the rays')."""
    f_c = axes.cols - s.center[:, None]
    (xc, yc, bc), (xr, yr, br) = axes.uvw @ f_c, axes.uvw @ axes.rows
    r2 = s.radius * s.radius

    def kernel(rs: slice, cs: slice):
        dx, dy = xc[None, cs] + xr[rs, None], yc[None, cs] + yr[rs, None]
        b = bc[None, cs] + br[rs, None]
        disc = r2 - (dx * dx + dy * dy)  # r^2 - |l|^2, l the closest approach
        q = np.sqrt(disc) - b  # the far root; the near one is k/q (no cancellation)
        t = (b * b - disc) / q  # k = |o - c|^2 - r^2 = b^2 - disc
        return np.where(disc > 0, t, np.inf), np.int8(0)

    return kernel


def persp_sphere(pin: Pinhole, s: Sphere, test: Conic):
    """Near hit of rays from one origin outside a sphere, as f(rs, cs) -> (t, part, ok).

    A sphere is its own bounding sphere: the rays ``test`` passes hit it. The near root
    k / (m.d + sqrt(r^2 - l^2)) adds two positive numbers: no cancellation."""

    def kernel(rs: slice, cs: slice):
        ml, disc = test.parts(rs, cs)
        ok = test.test(ml, disc)
        t = pin.distance(test.k / (ml + np.sqrt(disc)), rs, cs)
        return np.where(ok, t, np.inf), np.int8(0), ok

    return kernel


# -- meshes -------------------------------------------------------------------------


def sphere_fit(v: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the least-squares sphere through points (algebraic)."""
    a = np.c_[2 * v, np.ones(len(v))]
    sol = np.linalg.lstsq(a, (v**2).sum(axis=1), rcond=None)[0]
    c = sol[:3]
    return c, float(np.sqrt(max(sol[3] + c @ c, 0.0)))


def uv_structure(mesh: Mesh, c: np.ndarray) -> tuple[np.ndarray, int, int] | None:
    """(axis, segments, rings) if the mesh, on a sphere about c, is a UV sphere: two poles,
    rings of latitude of one regular polygon each (aligned), triangles between
    neighbouring rings only."""
    v, tol = mesh.v, mesh.tol
    fans = mesh.topology.fans
    rel = v - c
    # A pole meets `segments` triangles, a ring's vertex six: the poles are among the most
    # fanned from 6 segments on, and among the least below (3 segments and 12 rings have
    # 33 ring vertices, more fanned than the poles).
    most = mesh.topology.most_fanned
    poles = most[:32].tolist()
    poles += [p for p in most[::-1][:32].tolist() if fans[p] < 6 and p not in set(poles)]
    for p in poles:
        far = norm_rows(v - (2 * c - v[p]))
        q = int(np.argmin(far))
        if q == p or far[q] > tol:
            continue
        k = unit_rows(v[p] - v[q])
        segments = int(fans[p])
        if fans[q] != segments or segments < 3:
            continue
        # Rings by latitude as arc length: heights crowd at the poles (the first ring of
        # 256 lies 7.5e-5 of the radius below its pole), arcs are evenly spaced.
        height = rel @ k
        across = norm_rows(rel - height[:, None] * k)
        values, level = levels(np.arctan2(across, height) * norm_rows(rel).mean(), tol)
        counts = np.bincount(level)
        if counts[0] != 1 or counts[-1] != 1 or np.any(counts[1:-1] != segments):
            continue
        u, w = perpendicular(k)
        ring = (level > 0) & (level < len(values) - 1)
        # Each ring's angles about its own centre: the axis through the poles is tilted by
        # their rounding (Blender's far pole sits 5e-6 off at 512 segments), which turns
        # the angles of the small rings next to the poles by as much as 1e-4.
        flat = np.stack([rel[ring] @ u, rel[ring] @ w], axis=1)
        which = level[ring] - 1
        per = np.maximum(np.bincount(which), 1)[:, None]
        mid = np.stack([np.bincount(which, flat[:, i]) for i in (0, 1)], axis=1) / per
        ang = ring_angles(flat - mid[which], which, len(values) - 2)
        if ang is None:
            continue
        regular = np.abs(np.diff(ang[0]) - 2 * np.pi / segments).max(initial=0) <= ON_SURFACE
        if not regular or not same_angles_rows(ang[0], ang[1:]).all():
            continue
        tri = level[mesh.t]
        if (max_rows(tri) - min_rows(tri)).max() > 1:  # triangles join neighbouring rings only
            continue
        rings = len(values) - 1
        if len(mesh.t) != 2 * segments * (rings - 1):
            continue
        return k, segments, rings
    return None


def ico_structure(mesh: Mesh, c: np.ndarray) -> int | None:
    """k if the mesh is an ico sphere of 20 * 4^k triangles about centre c."""
    nv, nt = len(mesh.v), len(mesh.t)
    for k in range(ICO_LEVELS + 1):
        if nv == 10 * 4**k + 2 and nt == 20 * 4**k:
            break
    else:
        return None
    valence = mesh.neighbours()
    five = np.flatnonzero(valence == 5)
    if len(five) != 12 or np.sum(valence == 6) != nv - 12:
        return None
    # The twelve are an icosahedron's vertices: any two are opposite or at cos = +-1/sqrt(5).
    d = unit_rows(mesh.v[five] - c)
    cos = np.abs(d @ d.T)
    off = np.minimum(np.abs(cos - 1 / np.sqrt(5)), np.abs(cos - 1))
    return k if off.max() <= 1e-3 else None


def sphere_structure(mesh: Mesh, c: np.ndarray) -> dict:
    """What Blender sphere a closed mesh on a sphere about c was built as (its detail), or
    NotPrimitive: a UV or an ico sphere, closed and convex."""
    mesh.check_closed()
    uv = uv_structure(mesh, c)
    ico = None if uv is not None else ico_structure(mesh, c)
    if uv is None and ico is None:
        raise NotPrimitive(
            "its vertices are on one sphere, but it is neither a UV sphere (two poles, "
            "rings of latitude) nor an ico sphere (a subdivided icosahedron)"
        )
    outward, depth = face_planes(mesh, c)
    if depth.min() <= 0:
        raise NotPrimitive("a face passes through the centre")
    # Local convexity across every edge (with a closed genus-0 surface: convex).
    f1, f2 = mesh.edge_face_pairs().T
    centroid2 = mesh.v[mesh.t[f2]].mean(axis=1)
    bulge = np.einsum("ij,ij->i", outward[f1], centroid2 - mesh.v[mesh.t[f1, 0]])
    if bulge.max() > ON_SURFACE * mesh.size:
        raise NotPrimitive("is not convex")
    if uv is not None:  # the axis through its poles, in the mesh's coordinates
        detail = {
            "mesh": "uv_sphere",
            "segments": uv[1],
            "rings": uv[2],
            "axis": [float(x) for x in uv[0]],
        }
    else:
        detail = {"mesh": "ico_sphere", "subdivisions": ico + 1}
    return detail | {"vertices": len(mesh.v), "faces": len(mesh.t)}


def face_planes(mesh: Mesh, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each face's normal turned away from c, and the distance from c to its plane."""
    plane = np.einsum("ij,ij->i", mesh.normal, mesh.v[mesh.t[:, 0]] - c)
    return np.where(plane < 0, -1.0, 1.0)[:, None] * mesh.normal, np.abs(plane)


def sphere_deviation(mesh: Mesh, c: np.ndarray, radius: float) -> Deviation:
    """The mesh's gap to the sphere (centre to face planes), vertex rounding, normal spread."""
    outward, depth = face_planes(mesh, c)
    sagitta = float(np.maximum(radius - depth, 0).max())
    if sagitta > COARSEST * radius:
        raise NotPrimitive("too coarse to stand for a sphere")
    ideal = unit_rows(mesh.v[mesh.t] - c)
    spread = float(angle_deg(outward[:, None, :], ideal).max())
    poke = float(np.maximum(norm_rows(mesh.v - c) - radius, 0).max())
    return Deviation(sagitta, poke, spread)


def sphere_levels(detail: dict) -> range:
    """An ico sphere's subdivisions, or a UV sphere's (even) segments."""
    if detail.get("mesh") == "ico_sphere":
        return range(1, ICO_MAX + 1)
    return range(6, MAX_SEGMENTS + 1, 2)


def uv_nearest_plane(segments: int, rings: int) -> float:
    """The least distance from a unit UV sphere's centre to its faces' planes.

    A face between the rings at polar angles theta +- delta / 2, spanning 2 pi / segments of
    longitude, is an isosceles trapezoid (a triangle at a pole) whose plane lies at
    cos(pi / n) cos(delta / 2) / sqrt(cos^2(pi / n) cos^2 theta + sin^2 theta) from the
    centre: nearest by the equator. Every vertex of the face is on the sphere and in that
    plane, so the face normal turns from the sphere's normal at its vertices by the
    arccos of the same distance."""
    c = np.cos(np.pi / segments)
    delta = np.pi / rings
    theta = (np.arange(rings) + 0.5) * delta
    d = c * np.cos(delta / 2) / np.sqrt((c * np.cos(theta)) ** 2 + np.sin(theta) ** 2)
    return float(d.min())


def uv_resolution(segments: int, rings: int, radius: float) -> Resolution:
    """A UV sphere of ``radius``: its gap r (1 - d) and normal spread arccos d (d the
    nearest face plane's distance, ``uv_nearest_plane``), 2 n (rings - 1) triangles."""
    d = uv_nearest_plane(segments, rings)
    angle = 2 * np.degrees(np.arcsin(np.sqrt(max(1 - d, 0.0) / 2)))  # arccos d, exact near 1
    return Resolution(
        "uv_sphere",
        {"segments": segments, "rings": rings},
        2 * segments * (rings - 1),
        radius * (1 - d),
        float(angle),
    )


def ico_deviation(subdivisions: int) -> tuple[float, float]:
    """A unit ico sphere's (gap, normal spread in degrees) at ``subdivisions``."""
    k = min(subdivisions, len(ICO_DEVIATION))
    gap, angle = ICO_DEVIATION[k - 1]
    beyond = subdivisions - k
    return gap / 4**beyond, angle / 2**beyond


def ico_resolution(subdivisions: int, gap_scale: float, angle_scale: float) -> Resolution:
    """An ico sphere at ``subdivisions``: the unit one's gap times ``gap_scale`` (the
    radius), its angle times ``angle_scale`` (1 on a sphere), 20 * 4^(k - 1) triangles."""
    gap, angle = ico_deviation(subdivisions)
    return Resolution(
        "ico_sphere",
        {"subdivisions": subdivisions},
        20 * 4 ** (subdivisions - 1),
        gap * gap_scale,
        min(angle * angle_scale, 180.0),
    )


def uv_sphere(segments: int, rings: int) -> tuple[np.ndarray, list]:
    """A unit UV sphere as Blender builds it: poles on z, ``rings`` bands of ``segments``."""
    phi = np.arange(segments) * 2 * np.pi / segments
    theta = np.arange(1, rings) * np.pi / rings
    ring = np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.repeat(np.cos(theta)[:, None], segments, 1),
        ],
        axis=-1,
    )
    verts = np.vstack([[0, 0, 1], ring.reshape(-1, 3), [0, 0, -1]])
    south = len(verts) - 1
    at = lambda i, j: 1 + i * segments + j % segments  # noqa: E731
    faces = [(0, at(0, j), at(0, j + 1)) for j in range(segments)]
    for i in range(rings - 2):
        faces += [(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)) for j in range(segments)]
    faces += [(at(rings - 2, j + 1), at(rings - 2, j), south) for j in range(segments)]
    return verts, faces
