"""Reading a mesh as a cone: rings in parallel end planes (the wider one the base), the
side's faces between neighbouring rings, all on one affine image of the canonical
frustum (``kinds.cone``), pointed or truncated, capped or open.
"""

from __future__ import annotations

import numpy as np

from ..kinds import Cone
from ..kinds.base import perpendicular
from ..vec import max_rows, min_rows, unit_rows
from .base import MeshArrays, Recogniser, transform
from .deviation import affine_deviation, axial_symmetry, face_deviation, radial_bounds
from .mesh import (
    ON_SURFACE,
    Mesh,
    NotPrimitive,
    Recognition,
    Unlikely,
    conic_fit,
    levels,
    plane_normal,
    principal_axes,
    regular_polygon,
    ring_angles,
    rounded_section,
    same_angles_rows,
)
from .resolution import Resolution, polygon_triangles


class ConeRecogniser(Recogniser):
    kind = Cone
    LEVEL = "segments"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return fit_cone(mesh)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if shape.capped else "NOTHING")
        verts, faces = cone_mesh(segments, shape.ratio, fill)
        return MeshArrays(
            verts,
            faces,
            transform(shape.axes, shape.origin),
            {"mesh": "cone", "segments": segments, "fill": fill},
        )

    # -- mesh resolution
    @staticmethod
    def resolution_at(shape, level, detail):
        """The canonical frustum's side faces under the map (``face_deviation``). A side face
        between the rims at phi -+ pi / n has the normal (cos phi, sin phi, g c) (g = 1 - the
        ratio, c = cos(pi / n)) and lies deepest at its base edge's middle, (1 - c) /
        sqrt(1 + g^2) inside the side, whose normal at angle a is (cos a, sin a, g) /
        sqrt(1 + g^2); at a pointed cone's apex the face's own angle counts. For a right
        circular cone: the gap r1 (1 - c) h / L (L the slant length). The caps are flat."""
        g, c = 1 - shape.ratio, np.cos(np.pi / level)
        phi = 2 * np.pi * np.arange(level + 1) / level
        mid = phi[:-1] + np.pi / level
        face_n = unit_rows(np.c_[np.cos(mid), np.sin(mid), np.full(level, g * c)])
        side = lambda a: np.c_[np.cos(a), np.sin(a), np.full(len(a), g)]  # noqa: E731
        vertex_n = unit_rows(np.stack([side(phi[:-1]), side(phi[1:]), side(mid)], axis=1))
        gap = np.full(level, (1 - c) / np.hypot(1.0, g))
        worst, spread = face_deviation(shape.inv, gap, face_n, vertex_n)
        return Resolution(
            "cone", {"segments": level}, cone_triangles(level, shape.ratio, detail), worst, spread
        )

    @staticmethod
    def triangles_now(shape, detail):
        if "segments" not in detail:
            return None
        return cone_triangles(detail["segments"], shape.ratio, detail)

    @staticmethod
    def singular_normals(shape) -> bool:
        return shape.ratio == 0  # the apex

    @staticmethod
    def symmetry(n):
        return axial_symmetry(n, flip=False)

    @staticmethod
    def gap_bounds(shape, tri, part):
        parts = ["side"]
        if shape.capped:  # canonical_parts' columns: the side, the base, the top
            parts.append((0.0, 1.0, (0.0, 0, -1)))
            if shape.ratio > 0:
                parts.append((1.0, shape.ratio, (0.0, 0, 1)))
        return radial_bounds(tri, part, shape.inv, 1 - shape.ratio, tuple(parts))


def cone_triangles(segments: int, ratio: float, detail: dict) -> int:
    """Blender's cone of ``segments``: the side (triangles to the apex, or quads) and its
    ends as ``detail`` has them filled (NGON when it does not say)."""
    fill = detail.get("fill", "NGON")
    ends = 0 if fill == "NOTHING" else polygon_triangles(segments, fill) * (1 + (ratio > 0))
    return segments * (1 + (ratio > 0)) + ends


def cone_mesh(segments: int, ratio: float, fill: str) -> tuple[np.ndarray, list]:
    """Blender's cone in canonical coordinates: base ring at z = 0 (radius 1), the top ring
    (radius ``ratio``) or the apex at z = 1, caps NGON, TRIFAN or none."""
    phi = np.arange(segments) * 2 * np.pi / segments
    ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    verts = [np.c_[ring, np.zeros(segments)]]
    n = segments
    if ratio == 0:
        verts.append([[0.0, 0, 1]])
        faces = [(j, (j + 1) % n, n) for j in range(n)]
    else:
        verts.append(np.c_[ring * ratio, np.ones(n)])
        faces = [(j, (j + 1) % n, n + (j + 1) % n, n + j) for j in range(n)]
    top = ratio > 0
    if fill == "NGON":
        faces.append(tuple(range(n))[::-1])
        if top:
            faces.append(tuple(range(n, 2 * n)))
    elif fill == "TRIFAN":
        hub = len(np.vstack(verts))
        verts.append([[0.0, 0, 0]])
        faces += [((j + 1) % n, j, hub) for j in range(n)]
        if top:
            verts.append([[0.0, 0, 1]])
            faces += [(n + j, n + (j + 1) % n, hub + 1) for j in range(n)]
    return np.vstack(verts), faces


def _main_positive(n: np.ndarray) -> np.ndarray:
    """Rows n each turned so that its largest component (the first of equals) is positive."""
    a = np.abs(n)
    main = np.where(
        a[:, 0] >= a[:, 1], np.where(a[:, 0] >= a[:, 2], 0, 2), np.where(a[:, 1] >= a[:, 2], 1, 2)
    )
    return n * np.where(n[np.arange(len(n)), main] < 0, -1, 1)[:, None]


def copied_end(mesh: Mesh) -> np.ndarray | None:
    """For an affine copy of a mesh that is a cone in its own space: the normal of its own
    end planes (canonical z = const) under the map, the inverse transpose of its axes'
    third row, turned as _end_normals turns them. Its first candidate: the faces' own
    normals often lead to it only by way of a failed try (an open cone's).

    Not a linked duplicate's: its vertices are its own mesh's mapped, so that the fit
    alone is reproduced to the bit from the same candidates; a copy's vertices are
    rounded apart from the mapped ones (``MappedDeviation.residual``), and so is any fit
    of them from the fit alone."""
    if mesh.mapped is None or not mesh.mapped.residual:
        return None
    if not isinstance(mesh.linked.own.shape, Cone):
        return None
    axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.own.shape.axes
    return _main_positive(unit_rows(np.linalg.inv(axes)[2])[None])[0]


def _end_normals(mesh: Mesh) -> list[np.ndarray]:
    """Candidate normals of a cone's end planes: the most common face normal (a cap's),
    and the planes of the boundary loops (an open end's rim)."""
    n = _main_positive(mesh.normal)
    common = _most_common(n, 6)
    out = [_plane_of_faces(mesh, n, common), common]
    for loop in mesh.boundary_loops():
        if len(loop) >= 3:
            out.append(plane_normal(mesh.v[loop]))
    # To 4 decimals too, last: a small sheared cone's cap faces round their normals apart
    # by 1e-5 (single-precision vertices), so that to 6 the most common is a side quad's.
    coarse = _most_common(n, 4)
    for m in (_plane_of_faces(mesh, n, coarse), coarse):
        if not any(np.array_equal(m, known) for known in out):
            out.append(m)
    return out


# Faces whose normals are this near (radians) one are taken to lie in its plane.
IN_PLANE = 1e-3


def _plane_of_faces(mesh: Mesh, n: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The least-squares plane's normal through the vertices of the faces whose normals
    ``n`` lie within IN_PLANE of ``normal`` (turned its way): a cap's, from all its
    vertices, where one fan triangle's single-precision normal may be 0.01 deg off."""
    near = np.flatnonzero(n @ normal >= np.cos(IN_PLANE) * np.linalg.norm(normal))
    verts = np.unique(mesh.t[near])
    if len(verts) < 3:
        return normal
    out = plane_normal(mesh.v[verts])
    return out if out @ normal >= 0 else -out


def _most_common(n: np.ndarray, decimals: int) -> np.ndarray:
    """The most common of the rows n (to ``decimals``), the first in lexicographic order of
    equals, its first row: as np.unique(axis=0) gives them, by one stable sort."""
    keys = np.round(n, decimals)
    order = np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))
    ks = keys[order]
    differ = ks[1:] != ks[:-1]
    starts = np.flatnonzero(np.r_[True, differ[:, 0] | differ[:, 1] | differ[:, 2]])
    counts = np.diff(np.r_[starts, len(n)])
    return n[order[starts[np.argmax(counts)]]]


def fit_cone(mesh: Mesh) -> Recognition:
    """The cone the mesh is: rings in parallel end planes (the wider one the base), the
    side's faces between neighbouring rings, all on one affine image of a frustum."""
    top = mesh.topology
    if mesh.quick and not (top.closed or len(top.boundary_loops) in (1, 2)):
        raise Unlikely("its topology is not a cone's")  # _check_canonical's own checks
    last = NotPrimitive("its vertices are not on a cone's rings")
    mapped = copied_end(mesh)
    if mapped is not None:
        try:
            return _fit_along(mesh, mapped)
        except NotPrimitive:
            pass  # its own end planes are not the mapped ones: its faces tell
    for n_end in _end_normals(mesh):
        try:
            return _fit_along(mesh, unit_rows(n_end))
        except NotPrimitive as err:
            last = err  # the reason is the last end plane's (Unlikely: a quick test's)
    try:
        raise last
    finally:  # its traceback holds this frame: kept in it, the two would be a cycle
        del last


def _fit_along(mesh: Mesh, n_end: np.ndarray) -> Recognition:
    tol = mesh.tol
    h = mesh.v @ n_end
    values, level = levels(h, tol)
    if len(values) < 2:
        raise NotPrimitive("is flat")
    # Every level but the ends' and the apex's holds a ring of >= 3 side vertices.
    if mesh.quick and len(values) > len(mesh.v) // 3 + 5:
        raise Unlikely("its vertices lie on too many levels")
    tl = level[mesh.t]
    cap = (tl[:, 0] == tl[:, 1]) & (tl[:, 0] == tl[:, 2])
    side_v = vertices_of(mesh, ~cap)
    u, w = perpendicular(n_end)
    ends = [side_v[level[side_v] == lv] for lv in (0, len(values) - 1)]
    sizes = [
        np.ptp(mesh.v[r] @ np.stack([u, w], 1), axis=0).max() if len(r) > 1 else 0.0 for r in ends
    ]
    base_i = int(np.argmax(sizes))
    base, top = ends[base_i], ends[1 - base_i]
    if len(base) < 3:
        raise NotPrimitive("has no base ring")
    ellipse = conic_fit(np.stack([mesh.v[base] @ u, mesh.v[base] @ w], axis=1))
    if ellipse is None:
        raise NotPrimitive("its base ring is no ellipse")
    centre, q = ellipse
    (a0, a1), (b0, b1) = principal_axes(q)
    c1 = centre[0] * u + centre[1] * w + values[[0, -1][base_i]] * n_end
    # The section's semi-axes, each turned its main way: the same whichever way n_end was
    # (a rim's plane comes from an SVD, of either sign).
    a, b = _main_positive(np.stack([a0 * u + a1 * w, b0 * u + b1 * w]))
    if len(top) == 1:  # pointed: the apex
        apex = mesh.v[top[0]]
        ratio = 0.0
    else:
        ellipse_t = conic_fit(np.stack([mesh.v[top] @ u, mesh.v[top] @ w], axis=1))
        if ellipse_t is None:
            raise NotPrimitive("its top ring is no ellipse")
        ct, qt = ellipse_t
        ratio = float(np.sqrt(np.sqrt(np.linalg.det(q) / np.linalg.det(qt))))
        apex = ct[0] * u + ct[1] * w + values[[-1, 0][base_i]] * n_end
        if not 0 < ratio < 1 - 1e-4:
            raise NotPrimitive("its rings are of one size: a cylinder, not a cone")
    a, b = rounded_section(a, b, apex - c1)  # a right circular cone's, if nearly
    axes = np.stack([a, b, apex - c1], axis=1)
    if abs(np.linalg.det(axes)) < 1e-12 * np.abs(axes).max() ** 3:
        raise NotPrimitive("is degenerate")
    capped = bool(cap.any())
    shape = Cone("", c1, axes, ratio, capped)
    # A linked duplicate's canonical mesh is its own's, when the fits agree.
    known = mesh.mapped.same_fit(mesh, shape, ConeRecogniser) if mesh.mapped is not None else None
    if known is not None:
        detail = known.detail
    else:
        s = (mesh.v - c1) @ np.linalg.inv(axes).T  # canonical coordinates
        _check_canonical(mesh, s, ratio, cap, level, side_v)
        fans = int(np.sum(np.hypot(s[:, 0], s[:, 1]) < ON_SURFACE))
        fill = "NOTHING" if not capped else ("TRIFAN" if fans > (ratio == 0) else "NGON")
        detail = {
            "mesh": "cone",
            "segments": len(base),
            "fill": fill,
            "pointed": ratio == 0,
            "vertices": len(mesh.v),
        }
    deviation = affine_deviation(mesh, shape, ConeRecogniser)
    return Recognition(shape, deviation=deviation, detail=detail)


def vertices_of(mesh: Mesh, faces: np.ndarray) -> np.ndarray:
    """The vertices of the faces selected (sorted, as np.unique gives them)."""
    used = np.zeros(len(mesh.v), bool)
    used[mesh.t[faces]] = True
    return np.flatnonzero(used)


def _check_canonical(mesh: Mesh, s: np.ndarray, ratio: float, cap, level, side_v) -> None:
    """A frustum's mesh in canonical coordinates s: NotPrimitive if it is not one."""
    g = 1 - ratio
    rho = np.hypot(s[:, 0], s[:, 1])
    z = s[:, 2]
    if z.min() < -ON_SURFACE or z.max() > 1 + ON_SURFACE:
        raise NotPrimitive("has vertices beyond its ends")
    apex = (rho < ON_SURFACE) & (np.abs(z - 1) < ON_SURFACE) & (ratio == 0)
    on_side = np.abs(rho - (1 - g * z)) <= ON_SURFACE * 2
    if not np.all(on_side[side_v] | apex[side_v]):
        raise NotPrimitive("its side is not a cone's")
    cap_v = vertices_of(mesh, cap)
    flat = (np.abs(z[cap_v]) <= ON_SURFACE) | (np.abs(z[cap_v] - 1) <= ON_SURFACE)
    if not flat.all():
        raise NotPrimitive("has faces off its side and off its ends")
    tri = level[mesh.t[~cap]]
    if (max_rows(tri) - min_rows(tri)).max(initial=0) > 1:
        raise NotPrimitive("has side faces across its rings")
    ring_v = side_v[~apex[side_v]]  # the rings, level by level (the apex is none)
    _, ring = np.unique(level[ring_v], return_inverse=True)
    ang = ring_angles(s[ring_v, :2], ring, ring.max(initial=-1) + 1)
    if ang is None or not same_angles_rows(ang[0], ang[1:]).all():
        raise NotPrimitive("its rings are not one polygon, aligned")
    if not regular_polygon(ang[0]):
        raise NotPrimitive("its rings are not regular polygons")
    if cap.any():
        mesh.check_closed()
    else:
        loops = 1 if ratio == 0 else 2
        if len(mesh.boundary_loops()) != loops:
            raise NotPrimitive("is open where a cone is not")
