"""Blender's two sphere meshes, UV and ico: their structure, as the sphere's and the
ellipsoid's recognisers read it (an ellipsoid's mesh is a sphere's under its map), how
Blender builds them, and an ico sphere's deviation at a resolution.

A UV sphere (two poles, rings of latitude of one regular polygon each, triangles
between neighbouring rings) and an ico sphere (a subdivided icosahedron) are what Blender
builds; vertices merely lying on one sphere are not enough (a bevelled cube's do).
"""

from __future__ import annotations

import numpy as np

from ..kinds.base import perpendicular
from ..vec import max_rows, min_rows, norm_rows, unit_rows
from .mesh import ON_SURFACE, Mesh, NotPrimitive, levels, ring_angles, same_angles_rows
from .resolution import MAX_SEGMENTS, Resolution

ICO_LEVELS = 8  # Blender's ico sphere goes up to 10 subdivisions; 4^8 faces is 1.3 M triangles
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


def sphere_levels(detail: dict) -> range:
    """An ico sphere's subdivisions, or a UV sphere's segments: the ones suggested are even,
    with rings = segments / 2 as its default (32, 16) has them, up to MAX_SEGMENTS."""
    if detail.get("mesh") == "ico_sphere":
        return range(1, ICO_MAX + 1)
    return range(6, MAX_SEGMENTS + 1, 2)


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


def sphere_triangles(detail: dict) -> int | None:
    """The triangles of the UV or ico sphere ``detail`` describes (None for another mesh)."""
    if detail.get("mesh") == "ico_sphere":
        return 20 * 4 ** (detail["subdivisions"] - 1)
    if detail.get("mesh") == "uv_sphere":
        return 2 * detail["segments"] * (detail["rings"] - 1)
    return None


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
