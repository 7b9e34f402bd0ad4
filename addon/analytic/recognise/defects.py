"""Defects of a mesh recognised as a primitive, found without a ray: holes (faces missing)
and faces turned inward. Each fails a file in its own right, whether a ray meets the
defect or not: a cube with one face flipped on its far side passes every ray.

A hole is found where the mesh has boundary edges (edges of one face) and a primitive
fits it once each small boundary loop is closed again (``fill``): a UV sphere missing a
face is a sphere with a hole, not "not a closed surface". Faces turned inward are those
whose winding gives a normal against the fitted primitive's outward normal at their
centre (a mirroring transform turns every winding: it is taken out).
"""

from __future__ import annotations

import numpy as np

from ..kinds import Kind
from ..vec import cross_rows, dot_rows, norm_rows
from .mesh import weld

# A boundary loop of at most this many edges is a hole to close (a missing quad has 4, a
# few missing faces a dozen); a longer one is a rim (an open tube's 32) and stays.
HOLE_EDGES = 16


def boundary_loops(tris: np.ndarray) -> list[np.ndarray]:
    """The mesh's boundary loops: each the vertices (in order) of a closed cycle of edges
    only one triangle has, walked the way most of those triangles run (a face turned the
    other way at the boundary runs against it). (T, 3) welded triangles in; a boundary
    that is no simple cycle (two loops touching at a vertex) is left out."""
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    single = edges[counts[inverse.reshape(-1)] == 1]
    if not len(single):
        return []
    ahead = set(map(tuple, single.tolist()))  # the way the triangles run along them
    around: dict[int, list[int]] = {}
    for a, b in single.tolist():
        around.setdefault(a, []).append(b)
        around.setdefault(b, []).append(a)
    loops, seen = [], set()
    for start in around:
        if start in seen:
            continue
        loop, previous, v, simple = [start], None, start, True
        while True:
            seen.add(v)
            if len(around[v]) != 2:
                simple = False
                break
            a, b = around[v]
            nxt = a if a != previous else b
            if nxt == start:
                break
            if nxt in seen:
                simple = False
                break
            previous, v = v, nxt
            loop.append(v)
        if not simple or len(loop) < 3:
            continue
        pairs = zip(loop, loop[1:] + loop[:1], strict=True)
        forward = sum((a, b) in ahead for a, b in pairs)
        loops.append(np.array(loop if 2 * forward >= len(loop) else loop[::-1]))
    return loops


def reoriented(verts: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray, int] | None:
    """A flat mesh (welded vertices, triangles) with the triangles turned against the most
    of them turned back, and how many that was; None for a mesh that is not flat or has
    none so turned (a curved primitive's fit sees through a turned face; a flat one's does
    not)."""
    v, t = weld(verts, tris)
    if not len(t) or len(v) < 3:
        return None
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    n = cross_rows(b - a, c - a)
    spread = v - v.mean(axis=0)
    if np.linalg.svd(spread, compute_uv=False)[-1] > 1e-6 * np.abs(spread).max():
        return None
    axis = np.linalg.svd(n, full_matrices=False)[2][0]  # the normals' common direction
    side = n @ axis
    against = side < 0 if np.sum(side > 0) >= np.sum(side < 0) else side > 0
    if not against.any():
        return None
    fixed = t.copy()
    fixed[against] = fixed[against][:, ::-1]
    return v, fixed, int(against.sum())


def fill(
    verts: np.ndarray, tris: np.ndarray, keep_rim: bool = False
) -> tuple[np.ndarray, np.ndarray, int] | None:
    """The mesh with each boundary loop of at most HOLE_EDGES edges closed by a fan of
    triangles wound against the loop (as the missing faces were), and how many triangles
    that took; ``keep_rim``: the longest loop left open (a plane's, a disc's outline).
    None when there is no such loop to close."""
    v, t = weld(verts, tris)
    loops = sorted(boundary_loops(t), key=len)
    if keep_rim:
        loops = loops[:-1]
    holes = [loop for loop in loops if 3 <= len(loop) <= HOLE_EDGES]
    if not holes:
        return None
    fan = [
        np.stack([loop[0].repeat(len(loop) - 2), loop[2:], loop[1:-1]], axis=1) for loop in holes
    ]
    added = np.concatenate(fan)
    return v, np.concatenate([t, added]), len(added)


def holes(shape: Kind, verts: np.ndarray, tris: np.ndarray) -> int:
    """How many triangles would close the holes of a mesh recognised as ``shape``: every
    boundary loop of a closed solid's mesh, and of an open one's (a plane's, a tube's)
    the loops shorter than half its longest, which are not rims."""
    _, t = weld(verts, tris)
    loops = boundary_loops(t)
    if not loops:
        return 0
    if shape.closed and not shape.two_sided:
        extra = loops
    else:
        longest = max(len(loop) for loop in loops)
        extra = [loop for loop in loops if len(loop) < longest / 2]
    return sum(max(len(loop) - 2, 1) for loop in extra)


def inward_faces(shape: Kind, verts: np.ndarray, tris: np.ndarray, mirrored: bool) -> int:
    """How many of the triangles (world vertices (V, 3), (T, 3)) face into the primitive:
    their winding's normal against its outward normal at their centre (``mirrored``: the
    object's matrix turns every winding, so each is taken the other way). A flat sheet has
    no inside: there, the faces turned against the most of them."""
    if not len(tris):
        return 0
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    n = cross_rows(b - a, c - a)
    size = norm_rows(n)
    solid = size > 1e-12 * max(float(size.max()), 1e-300)  # degenerate slivers say nothing
    if not solid.any():
        return 0
    centre = (a + b + c)[solid] / 3
    distance, normals = shape.surface_parts(centre)
    outward = normals[np.arange(len(centre)), distance.argmin(axis=1)]
    facing = dot_rows(n[solid], outward)
    if shape.two_sided:
        return int(min(np.sum(facing > 0), np.sum(facing < 0)))
    return int(np.sum(facing > 0 if mirrored else facing < 0))


def describe(inward: int, faces: int, missing: int) -> list[str]:
    """The defects in words, one line each."""
    out = []
    if missing:
        out.append(
            f"a hole: its mesh lacks faces ({missing} triangle{'s' * (missing > 1)} would close it)"
        )
    if inward:
        which = "all of its" if inward == faces else f"{inward:,} of its"
        out.append(f"{which} {faces:,} faces point inward (their winding is reversed)")
    return out
