"""Reading a mesh as a cylinder, right circular or elliptic and oblique.

Recognised from Blender's cylinder (NGON, TRIFAN or no caps) and the Geometry Nodes
one (rings along the side, rings in the caps): every vertex on a rim or in a cap plane,
the side's triangles between rim vertices tiling the inscribed prism, every candidate
axis tried (the first that fits may be wrong: a square tube fits along its sides too).
An elliptic or oblique cylinder is a mesh that the affine map its rims give takes to a
right circular one.
"""

from __future__ import annotations

import math

import numpy as np

from ..kinds import Cylinder, EllipticCylinder
from ..kinds.base import perpendicular
from ..vec import (
    angle_deg,
    cross,
    cross_rows,
    dot_rows,
    norm_rows,
    unit_rows,
)
from .base import MeshArrays, Recogniser, transform
from .deviation import affine_deviation, axial_symmetry, face_deviation, radial_bounds
from .mesh import (
    COARSEST,
    ON_SURFACE,
    Deviation,
    Mesh,
    NotPrimitive,
    Recognition,
    Unlikely,
    circle_fit,
    conic_fit,
    level_counts,
    level_sizes,
    levels,
    plane_normal,
    principal_axes,
    regular_polygon,
    ring_angles,
    same_angles_rows,
)
from .resolution import Resolution, polygon_triangles, sagitta

Z = np.array([0.0, 0.0, 1.0])


class CylinderRecogniser(Recogniser):
    kind = Cylinder
    LEVEL = "segments"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        quick_topology(mesh)
        linked = linked_prism(mesh)
        if linked is not None and linked[1] > 1e-2:
            raise NotPrimitive("is an elliptic or oblique cylinder")
        reason = "its vertices are not on a cylinder's rims and ends"
        cands = axis_candidates(mesh)
        plausible = few_levels(mesh.v, mesh.tol, cands) if mesh.quick else [True] * len(cands)
        for k, ok in zip(cands, plausible, strict=True):  # every candidate: the first may fail
            if linked is not None and abs(k @ linked[0]) < 1 - 1e-6:
                ok = False  # not its axis: that fails
            if not ok:
                reason = None
                continue
            try:
                return fit_cylinder(mesh, k)
            except NotPrimitive as err:
                reason = str(err)
        raise NotPrimitive(reason) if reason else Unlikely("its vertices lie on too many levels")

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if shape.capped else "NOTHING")
        verts, faces = cylinder_mesh(segments, fill, 1.0)
        m = np.eye(3)
        # Along a world axis the mesh is turned by permuting its coordinates, which is exact
        # (a rotation of 90 degrees is not: cos(pi/2) is -4.4e-8 in float32).
        along = np.flatnonzero(shape.axis)
        if len(along) == 1:
            i, sign = int(along[0]), float(np.sign(shape.axis[along[0]]))
            others = [a for a in range(3) if a != i]
            m = np.zeros((3, 3))
            m[i, 2], m[others[0], 0], m[others[1], 1] = sign, 1, sign  # a proper turn
        else:
            e1, e2 = shape.basis()
            m = np.stack([e1, e2, shape.axis], axis=1)
        scale = np.diag([shape.radius, shape.radius, shape.height / 2])
        mid = (shape.c1 + shape.c2) / 2
        return MeshArrays(
            verts,
            faces,
            transform(m @ scale, mid),
            {"mesh": "cylinder", "segments": segments, "fill": fill},
        )

    @staticmethod
    def as_affine(shape) -> EllipticCylinder:
        e1, e2 = shape.basis()
        return EllipticCylinder(
            shape.name,
            shape.c1,
            np.stack([e1 * shape.radius, e2 * shape.radius, shape.c2 - shape.c1], axis=1),
            shape.capped,
        )

    # -- mesh resolution
    @staticmethod
    def resolution_at(shape, level, detail):
        """The sagitta r (1 - cos(pi / n)) of the rims' polygon, the side's face normals
        pi / n off the exact ones at the rims (the caps are flat: exact)."""
        return Resolution(
            "cylinder",
            {"segments": level},
            tube_triangles(level, detail),
            sagitta(shape.radius, level),
            180.0 / level,
        )

    @staticmethod
    def triangles_now(shape, detail):
        return tube_triangles_now(detail)


class EllipticCylinderRecogniser(Recogniser):
    kind = EllipticCylinder
    LEVEL = "segments"

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        return fit_affine_cylinder(mesh)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        fill = fill or ("NGON" if shape.capped else "NOTHING")
        verts, faces = cylinder_mesh(segments, fill, 1.0)
        verts = verts * [1, 1, 0.5] + [0, 0, 0.5]  # z from 0 to 1, as the canonical shape
        return MeshArrays(
            verts,
            faces,
            transform(shape.axes, shape.origin),
            {"mesh": "cylinder", "segments": segments, "fill": fill},
        )

    @staticmethod
    def symmetry(n):
        return axial_symmetry(n, flip=True)

    @staticmethod
    def gap_bounds(shape, tri, part):
        caps = ((0.0, 1.0, (0.0, 0, -1)), (1.0, 1.0, (0.0, 0, 1))) if shape.capped else ()
        return radial_bounds(tri, part, shape.inv, 0.0, ("side", *caps))

    # -- mesh resolution
    @staticmethod
    def resolution_at(shape, level, detail):
        """The unit cylinder's side faces under the map: each face's sagitta 1 - cos(pi / n)
        stretched, its normal against the exact ones at its rims (``face_deviation``)."""
        phi = 2 * np.pi * np.arange(level + 1) / level
        rim = np.c_[np.cos(phi), np.sin(phi), np.zeros(level + 1)]
        face_n = unit_rows((rim[:-1] + rim[1:]) / 2)
        gap = np.full(level, 1 - np.cos(np.pi / level))
        worst, spread = face_deviation(shape.inv, gap, face_n, np.stack([rim[:-1], rim[1:]], 1))
        return Resolution(
            "cylinder", {"segments": level}, tube_triangles(level, detail), worst, spread
        )

    @staticmethod
    def triangles_now(shape, detail):
        return tube_triangles_now(detail)


def tube_triangles_now(detail: dict) -> int | None:
    """The triangles of the mesh a cylinder (right or elliptic) was read from."""
    return tube_triangles(detail["segments"], detail) if "segments" in detail else None


def tube_triangles(segments: int, detail: dict) -> int:
    """Blender's cylinder of ``segments``: the side's quads and the caps as ``detail`` has
    them filled (NGON when it does not say)."""
    fill = detail.get("fill", "NGON")
    return 2 * segments + (2 * polygon_triangles(segments, fill) if fill != "NOTHING" else 0)


def cylinder_mesh(segments: int, fill: str, radius: float) -> tuple[np.ndarray, list]:
    """Blender's cylinder: rings of ``segments`` at z = -1 and 1, caps NGON, TRIFAN or none."""
    phi = np.arange(segments) * 2 * np.pi / segments
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
    verts = [np.c_[ring, np.full(segments, -1.0)], np.c_[ring, np.ones(segments)]]
    faces = [
        (j, (j + 1) % segments, segments + (j + 1) % segments, segments + j)
        for j in range(segments)
    ]
    if fill == "NGON":
        faces += [tuple(range(segments))[::-1], tuple(range(segments, 2 * segments))]
    elif fill == "TRIFAN":
        hubs = 2 * segments
        verts.append(np.array([[0.0, 0, -1], [0.0, 0, 1]]))
        faces += [((j + 1) % segments, j, hubs) for j in range(segments)]
        faces += [(segments + j, segments + (j + 1) % segments, hubs + 1) for j in range(segments)]
    return np.vstack(verts), faces


def axis_candidates(mesh: Mesh) -> list[np.ndarray]:
    """Directions one of which is a cylinder's axis: a cap's normal, or the cross product
    of two side normals."""
    n0 = mesh.normal[0]
    dots = np.abs(mesh.normal @ n0)
    cands = [n0]
    for j in (int(np.argmin(dots)), int(np.argmax(dots < 0.99))):
        cands.append(mesh.normal[j])
        c = cross(n0, mesh.normal[j])  # np.cross's bits
        if math.sqrt(float(c @ c)) > 1e-6:  # np.linalg.norm's
            cands.append(unit_rows(c))
    return cands


def fit_cylinder(
    mesh: Mesh, k: np.ndarray, deviation: bool = True, known: Recognition | None = None
) -> Recognition:
    """The cylinder with axis k the mesh is, or NotPrimitive; with its deviation unless
    not asked (of a canonical mesh: only whether it is too coarse matters). ``known``: the
    same fit of the same mesh under another affine map (a linked duplicate's own mesh in
    its canonical frame): only the parameters are worked, its checks and detail hold."""
    tol = mesh.tol
    u, w = perpendicular(k)
    v = mesh.v
    z = v @ k
    xy = np.stack([v @ u, v @ w], axis=1)
    lo, hi = z.min(), z.max()
    if hi - lo <= tol:
        raise NotPrimitive("is flat along the axis")
    centre = circle_fit(xy)
    rel = xy - centre
    rho = np.sqrt(rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1])
    rim = rho >= rho.max() * (1 - ON_SURFACE)
    r = float(rho[rim].mean())  # the rims' radius, with their rounding averaged out
    if known is not None:
        tri_z = np.take(z, mesh.t)
        capped = bool(((np.abs(tri_z - lo) <= tol).all(axis=1)).any())
        axis_point = centre[0] * u + centre[1] * w
        if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the axis's main direction
            k, lo, hi = -k, -hi, -lo
        return Recognition(
            Cylinder("", axis_point + lo * k, axis_point + hi * k, r, capped), detail=known.detail
        )
    at_end = (np.abs(z - lo) <= tol) | (np.abs(z - hi) <= tol)
    if not np.all(rim | at_end):
        raise NotPrimitive("has vertices off its side and off its ends")
    values, level = levels(z[rim], tol)
    if abs(values[0] - lo) > tol or abs(values[-1] - hi) > tol:
        raise NotPrimitive("its side does not reach both ends")
    ang = ring_angles(rel[rim], level, len(values))  # (rings, segments), each sorted
    if ang is None or ang.shape[1] < 3 or not same_angles_rows(ang[0], ang[1:]).all():
        raise NotPrimitive("its rings are not one polygon, aligned")
    if not regular_polygon(ang[0]):  # five points are on some ellipse: a bevelled box's
        raise NotPrimitive("its rims are not regular polygons")
    rings, segments = ang.shape
    tri_z = z[mesh.t]
    off_lo, off_hi = np.abs(tri_z - lo) > tol, np.abs(tri_z - hi) > tol
    cap_lo = ~(off_lo[:, 0] | off_lo[:, 1] | off_lo[:, 2])
    cap_hi = ~(off_hi[:, 0] | off_hi[:, 1] | off_hi[:, 2])
    side = ~(cap_lo | cap_hi)
    if not rim[mesh.t[side]].all():
        raise NotPrimitive("has side faces off the rims (a cone, or another solid)")
    gaps = np.diff(np.concatenate([ang[0], ang[0][:1] + 2 * np.pi]))
    polygon = 0.5 * r * r * np.sin(gaps).sum()  # the inscribed rim polygon
    perimeter = 2 * r * np.sin(gaps / 2).sum()
    side_area = mesh.area2[side].sum() / 2
    if abs(side_area - perimeter * (hi - lo)) > ON_SURFACE * side_area:
        raise NotPrimitive("its side is not the prism between the rims")
    caps = [bool(c.any()) for c in (cap_lo, cap_hi)]
    if all(caps):
        for cap in (cap_lo, cap_hi):
            if abs(mesh.area2[cap].sum() / 2 - polygon) > ON_SURFACE * polygon:
                raise NotPrimitive("a cap does not cover its rim")
        mesh.check_closed()
    elif not any(caps):
        if not np.all(rim) or rings < 2:
            raise NotPrimitive("has end vertices but no caps")
        if mesh.topology.boundary_edges != 2 * segments or mesh.euler != 0:
            raise NotPrimitive("is not an open tube")
    else:
        raise NotPrimitive("is capped at one end only")
    # Deviation from the ideal surface, from the side faces (the caps are flat, exact).
    axis_point = centre[0] * u + centre[1] * w
    side_n = mesh.normal[side]
    corners = np.take(v, mesh.t[side], axis=0) - axis_point  # (s, 3, 3)
    depth = np.abs(np.einsum("ij,ij->i", side_n, corners[:, 0]))  # axis to face plane
    sagitta = float(np.maximum(r - depth, 0).max())
    if sagitta > COARSEST * r * (1 + 1e-6):
        raise NotPrimitive("too coarse to stand for a cylinder")
    dev = None
    if deviation:
        radial = unit_rows(corners - (corners @ k)[..., None] * k)
        outward = np.where(dot_rows(side_n, radial[:, 0]) < 0, -1.0, 1.0)[:, None] * side_n
        spread = float(angle_deg(outward[:, None, :], radial).max())
        poke = float(np.maximum(rho[rim] - r, 0).max())
        dev = Deviation(sagitta, poke, spread)
    if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the axis's main direction
        k, lo, hi = -k, -hi, -lo
    c1, c2 = axis_point + lo * k, axis_point + hi * k
    if all(caps):
        fans = int(np.sum(~rim & (rho <= tol)))
        fill = "TRIFAN" if fans == 2 and len(v) == 2 * segments + 2 else "NGON"
    else:
        fill = "NOTHING"
    detail = {"mesh": "cylinder", "segments": segments, "fill": fill}
    if rings > 2 or (all(caps) and fill == "NGON" and len(v) > 2 * segments):
        detail["vertices"] = len(v)  # rings along the side or inside the caps
    return Recognition(Cylinder("", c1, c2, r, all(caps)), deviation=dev, detail=detail)


def generator_candidates(mesh: Mesh) -> tuple[list[np.ndarray], np.ndarray]:
    """Directions that most faces are parallel to (a cylinder's or a prism's generator),
    best first: cross products of pairs of face normals, ranked by how many faces hold them;
    and (T, candidates) which faces hold each."""
    n = mesh.normal
    picks = n[np.unique(np.linspace(0, len(n) - 1, min(len(n), 12)).astype(int))]
    # Pairs a < b only: (b, a) gives -(a x b), a near duplicate that comes later.
    a, b = np.triu_indices(len(picks), 1)
    pairs = cross_rows(picks[a], picks[b])
    size = norm_rows(pairs)
    big = size > 1e-3
    cands = np.concatenate([pairs[big] / size[big, None], axis_candidates(mesh)])
    # Of directions within 1e-9 (in |cos|) of one kept before, only the first is kept.
    cands = cands[first_of_each(np.abs(cands @ cands.T) > 1 - 1e-9)]
    holds = np.abs(n @ np.ascontiguousarray(cands.T)) < 1e-6
    counts = np.count_nonzero(holds, axis=0)
    order = [i for i in np.argsort(-counts, kind="stable").tolist() if counts[i] >= 6]
    return [cands[i] for i in order], holds[:, order]


def first_of_each(near: np.ndarray) -> list[int]:
    """Indices kept going through them in order, each kept unless near[i, j] for a j kept
    before it: when no index is near only to dropped ones (nearness transitive, as for
    directions apart by rounding), those near no earlier one at all."""
    earlier = np.tril(near, -1)
    plain = ~earlier.any(axis=1)
    if earlier[:, plain].any(axis=1)[~plain].all():
        return np.flatnonzero(plain).tolist()
    kept: list[int] = []
    for i in range(len(near)):
        if not near[i, kept].any():
            kept.append(i)
    return kept


def linked_prism(mesh: Mesh) -> tuple[np.ndarray, float] | None:
    """For a linked duplicate whose own mesh is a cylinder (or an elliptic one) of 5 sides
    or more: the unit direction of its own axis under the object's map, and how far that
    image is from a right circular cylinder (the largest of its section's relative
    difference of lengths and its |cosines| between section and axis). A regular prism of
    5 sides or more fits fit_cylinder along its axis only, and only when its image is
    round within ON_SURFACE (its rim then holds every rim vertex): its own mesh's verdict
    decides the rest. None for any other mesh."""
    if mesh.mapped is None:
        return None
    own = mesh.linked.own
    if not isinstance(own.shape, (Cylinder, EllipticCylinder)) or own.detail["segments"] < 5:
        return None
    axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.affine_axes
    lengths = np.sqrt(np.einsum("ij,ij->j", axes, axes))
    u = axes / lengths
    skew = np.abs(u.T @ u - np.eye(3))[[0, 0, 1], [1, 2, 2]].max()
    return u[:, 2], float(max(abs(lengths[0] / lengths[1] - 1), skew))


def quick_topology(mesh: Mesh) -> None:
    """Unlikely unless the topology is a capped cylinder's (closed, genus 0) or an open
    tube's (Euler characteristic 0, with a boundary), as fit_cylinder requires."""
    top = mesh.topology
    if mesh.quick and not (top.closed or (top.euler == 0 and top.boundary_edges)):
        raise Unlikely("its topology is neither a capped cylinder's nor an open tube's")


def few_levels(v: np.ndarray, tol: float, axes: list[np.ndarray]) -> np.ndarray:
    """Per candidate axis, whether the points v lie on few enough levels along it for
    fit_cylinder to accept it: every vertex on a rim ring or at an end, each ring of
    ``segments`` >= 3 vertices, so at most V / 3 levels (a few more for rounding), each
    of 3 vertices or more."""
    count, smallest = level_sizes(v @ np.array(axes).T, tol)
    return (count <= len(v) // 3 + 4) & (smallest >= 3)


def fit_affine_cylinder(mesh: Mesh) -> Recognition:
    """An elliptic or oblique cylinder: the mesh mapped to a right circular one by the
    affine map its rims give (an ellipse in each end plane, joined along the side)."""
    reason = "its vertices are on no affine image of a cylinder"
    try:
        quick_topology(mesh)
    except Unlikely:
        raise NotPrimitive(reason) from None
    linked = linked_prism(mesh)
    if linked is not None:  # a copy's: its own mesh's generator, mapped, first
        found = _fit_along_generator(mesh, linked[0], np.abs(mesh.normal @ linked[0]) < 1e-6)
        if found is not None:
            return found
    cands, holds = generator_candidates(mesh)
    for k, side in zip(cands[:12], holds.T, strict=False):  # the side's faces hold k
        found = _fit_along_generator(mesh, k, side)
        if found is not None:
            return found
    raise NotPrimitive(reason)


def _fit_along_generator(mesh: Mesh, k: np.ndarray, side: np.ndarray) -> Recognition | None:
    """fit_affine_cylinder with the side's generator k (unit), held by the faces ``side``;
    None if the mesh is no such cylinder.

    A candidate from two faces' normals is off by their single-precision rounding (a
    small sheared cylinder's thin side faces: 1e-5), so that some side faces do not hold
    it to 1e-6: it is refined to the direction all the faces that hold it to 1e-3 are
    closest to parallel to (least squares), and the side is the faces that hold that to
    1e-4 (an end face is held to no better than 1e-3: checked below)."""
    loose = np.abs(mesh.normal @ k) < 1e-3
    if side.sum() < loose.sum() and loose.sum() >= 6:
        refined = np.linalg.svd(mesh.normal[loose], full_matrices=False)[2][-1]
        k = refined * np.sign(refined @ k)
        side = np.abs(mesh.normal @ k) < 1e-4
    if k[np.argmax(np.abs(k))] < 0:  # c1 -> c2 along the generator's main direction
        k = -k
    if side.all():  # an open tube: the rims' plane gives the ends
        loops = mesh.boundary_loops()
        if len(loops) != 2:
            return None
        n_end = plane_normal(mesh.v[loops[0]])
    else:
        n_end = mesh.normal[np.argmin(side)]  # the first face off the side
    if abs(n_end @ k) < 1e-3:
        return None
    n_end = n_end * np.sign(n_end @ k)
    h = mesh.v @ n_end
    lo, hi = h.min(), h.max()
    # In the canonical frame the vertices lie on few levels of z = (h - lo) / (hi - lo)
    # (fit_cylinder's test, its tolerance at most 2e-4 there: the unit rims span 2).
    if mesh.quick and level_counts(h, 2.1e-4 * (hi - lo)) > len(h) // 3 + 4:
        return None
    rim = np.unique(mesh.t[side])
    base = rim[np.abs(h[rim] - lo) <= mesh.tol]
    if len(base) < 3:
        return None
    u, w = perpendicular(n_end)
    ellipse = conic_fit(np.stack([mesh.v[base] @ u, mesh.v[base] @ w], axis=1))
    if ellipse is None:
        return None
    centre, q = ellipse
    (a0, a1), (b0, b1) = principal_axes(q)
    c1 = centre[0] * u + centre[1] * w + lo * n_end
    along = k * (hi - lo) / (k @ n_end)  # from the base plane to the top one along k
    axes = np.stack([a0 * u + a1 * w, b0 * u + b1 * w, along], axis=1)
    inv = np.linalg.inv(axes)
    canon = (mesh.v - c1) @ inv.T
    known = None  # a linked duplicate's, when this is its own mesh's fit mapped
    if mesh.mapped is not None:
        rec = EllipticCylinderRecogniser
        own = mesh.known(rec)
        if own is not None and mesh.mapped.apart(own.shape, rec, c1, inv) <= 1e-5:
            known = own
    try:
        found = fit_cylinder(mesh.moved(canon), Z, deviation=False, known=known)
    except NotPrimitive:
        return None
    canon = found.shape  # close to the unit cylinder: fold its own ends and radius in
    fold = axes * [canon.radius, canon.radius, canon.height]
    shape = EllipticCylinder("", c1 + axes @ canon.c1, fold, canon.capped)
    return Recognition(
        shape,
        deviation=affine_deviation(mesh, shape, EllipticCylinderRecogniser),
        detail=found.detail,
    )
