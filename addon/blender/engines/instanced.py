"""Blender's ray casting on instances without realizing them: the Raycast node on each
prototype's mesh alone, in its own space, fed every ray that may reach one of its
instances at once.

Realizing a scatter for the Raycast node copies every instance's triangles (10^4 UV
spheres: 9.8 million triangles, 16 s and 2.7 GB before a ray is cast). Scene.ray_cast
casts in each object's own space on its own tree; so does this: each (ray, instance)
pair whose ray meets the instance's bounding ball (the prototype mesh's own ball under
the instance's matrix: from the mesh, not from what the analysis fitted) is mapped into
the prototype's space, and all of them are cast there in one evaluation of the node
(``bvh.own_space_caster``: Blender's BVH on the mesh, built once), and a ray keeps its
nearest hit. The pairs are the pixels of each ball's block on a camera frame (elsewhere
every pair), each tested exactly; a pair that misses the mesh's own box (its bounds in
its own space), or enters it beyond the ray's best hit on the other objects, is not
cast. (A mathutils BVHTree.ray_cast call a pair, the route before, cost ten times as
much: 3 us a pair from Python against 0.3 us in the node, measured here.)
"""

from __future__ import annotations

import numpy as np

from ...analytic.blocks import block_pairs, sphere_blocks
from ...analytic.rays import Rays
from ...analytic.vec import norm_rows

# Measured here (2 cores, bpy 5.0.1, each route cold in a process of its own, as the
# command line runs it) on Full-HD Geometry Nodes scatters of 10^4 and 10^5 cubes,
# cylinders and spheres: a pair found, mapped and cast 0.7-1.1 us (the whole own-space
# route: 2.2 million pairs of 10^4 cylinders 2.0 s, 1.4 million of 10^4 spheres 1.6 s,
# 2.6 million of 10^5 cubes 2.2 s; the node's cast itself about 0.2 us of it); realizing
# the instances for the Raycast node 0.6 s for the frame's rays and 1.1 us a triangle
# (10^4 cubes' 0.12 million: 0.77 s, 10^5 cubes' 1.2 million: 2.1 s, 10^4 spheres' 9.8
# million: 11.6 s).
PAIR_SECONDS = 0.9e-6
TRIANGLE_SECONDS = 1.1e-6
REALIZE_SECONDS = 0.6
# Pairs cast an evaluation of the node (their arrays made at once): ~250 MB.
CAST_BATCH = 1 << 20
# The balls and boxes are grown by this much of the ball's radius: the tree's
# single-precision vertices.
BALL_MARGIN = 1e-5


def own_ball(verts: np.ndarray) -> tuple[np.ndarray, float]:
    """A ball (centre, radius) holding a mesh's vertices: about its box's middle."""
    c = (verts.min(axis=0) + verts.max(axis=0)) / 2
    return c, float(np.sqrt(((verts - c) ** 2).sum(axis=1).max(initial=0.0)))


def instance_balls(verts: np.ndarray, matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The own ball of a prototype's mesh under each of ``matrices`` (m, 4, 4): centres
    (m, 3) and radii (m,) (grown by a bound on each linear part's largest stretch)."""
    c, r = own_ball(verts)
    centres = matrices[:, :3, :3] @ c + matrices[:, :3, 3]
    return centres, largest_stretch(matrices[:, :3, :3]) * r * (1 + BALL_MARGIN) + 1e-30


def largest_stretch(lin: np.ndarray) -> np.ndarray:
    """An upper bound (m,) on the largest singular value of each of ``lin`` (m, 3, 3),
    equal to it for a similarity, without an SVD each (10 us a matrix): the eigenvalues
    of A = L^T L are q + e_i with q = tr(A) / 3, sum e_i = 0 and sum e_i^2 = |A - q I|^2,
    so the largest is at most q + sqrt(2/3) |A - q I| (Frobenius norms)."""
    a = np.einsum("nki,nkj->nij", lin, lin)
    q = np.trace(a, axis1=1, axis2=2) / 3
    dev = a - q[:, None, None] * np.eye(3)
    spread = np.sqrt(np.einsum("nij,nij->n", dev, dev) * (2 / 3))
    return np.sqrt(q + spread) * (1 + 1e-12)  # the rounding of the sums


def candidate_pairs(rays: Rays, centres: np.ndarray, radii: np.ndarray) -> tuple:
    """The (ray, instance) pairs whose ray meets an instance's ball, instance by instance:
    ray indices, instance indices, and where along the ray it enters the ball (0 from
    inside). On a perspective frame every ball's pixel block at once
    (``blocks.sphere_blocks``), else every pair (``_dense_pairs``), each tested exactly."""
    grid = rays.grid
    if grid is None or grid.ortho or grid.unit_axes is None:
        return _dense_pairs(rays, centres, radii)
    return _frame_pairs(rays, sphere_blocks(grid, centres, radii), centres, radii)


def prototype_pairs(rays: Rays, verts: np.ndarray, matrices: np.ndarray) -> tuple:
    """The (ray, instance) pairs to cast for a prototype's mesh ``verts`` at each of
    ``matrices`` (m, 4, 4): those whose ray meets the instance's ball (``candidate_pairs``
    on ``instance_balls``)."""
    matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    return candidate_pairs(rays, *instance_balls(verts, matrices))


def own_box(verts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A mesh's bounds (lo, hi (3,)) in its own space, grown by the tree's rounding."""
    grow = BALL_MARGIN * own_ball(verts)[1] + 1e-30
    return verts.min(axis=0) - grow, verts.max(axis=0) + grow


def box_entry(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, t_max) -> np.ndarray:
    """Where rays ``o`` + t ``d`` (k, 3) enter the box [``lo``, ``hi``] (0 from inside),
    inf for those that miss it before ``t_max``: by slabs, a slab along a ray being all
    of t or none; a coordinate at a time (a million pairs' (k, 3) temporaries are fresh
    memory pages, slower to touch than the arithmetic)."""
    near, far = np.full(len(o), -np.inf), np.full(len(o), np.inf)
    for a in range(3):
        oa, da = o[:, a], d[:, a]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo[a] - oa) / da, (hi[a] - oa) / da
        flat, inside = da == 0, (oa >= lo[a]) & (oa <= hi[a])
        enter = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        leave = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        np.maximum(near, enter, out=near)  # (numpy 2 deprecates a third positional out)
        np.minimum(far, leave, out=far)
    meets = (near <= far) & (far >= 0) & (near <= t_max)
    return np.where(meets, np.maximum(near, 0.0), np.inf)


def _own_rays(rays: Rays, r: np.ndarray, inv: np.ndarray, i: np.ndarray) -> tuple:
    """Rays ``r`` in their instances' ``i`` own spaces (``inv`` (m, 4, 4) the inverses of
    the instances' matrices): origins and directions (k, 3), t the world t."""
    o, d = rays.o_at(r), rays.d_at(r)  # (3, k), or (3, 1) shared
    return _mapped(inv, i, o, 1.0), _mapped(inv, i, d, 0.0)


def _mapped(m: np.ndarray, i: np.ndarray, v: np.ndarray, w: float) -> np.ndarray:
    """(M_i (v, w))[:3] of each (k, 3): matrices ``m`` (n, 4, 4) gathered an entry at a
    time (not as (k, 4, 4): 128 bytes a pair), vectors ``v`` (3, k) or (3, 1)."""
    out = np.empty((len(i), 3))
    for a in range(3):
        row = m[:, a]
        out[:, a] = row[i, 0] * v[0] + row[i, 1] * v[1] + row[i, 2] * v[2]
        if w:
            out[:, a] += row[i, 3]
    return out


# Pairs of rays and balls _dense_pairs tests at a time, and beyond which rays that form
# no perspective frame are cast on realized instances instead (``nodes_ray_cast``).
DENSE_BATCH = 1 << 21
DENSE_PAIRS = 50_000_000


def _dense_pairs(rays: Rays, centres: np.ndarray, radii: np.ndarray) -> tuple:
    """Every (ray, ball) pair tested, by batches of balls."""
    n = len(rays)
    step = max(1, DENSE_BATCH // max(n, 1))
    ray_all = np.arange(n)
    out = [], [], []
    for lo in range(0, len(radii), step):
        ball = np.repeat(np.arange(lo, min(lo + step, len(radii))), n)
        ray = np.tile(ray_all, len(ball) // max(n, 1))
        for part, got in zip(out, _meets(rays, ray, ball, centres, radii), strict=True):
            part.append(got)
    if not out[0]:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return tuple(np.concatenate(part) for part in out)


def _meets(rays: Rays, ray: np.ndarray, ball: np.ndarray, centres, radii) -> tuple:
    """Of the pairs (``ray``, ``ball``), those whose ray meets the ball before it ends:
    ray, ball and where it enters (0 from inside)."""
    o = rays.o_at(ray)
    f = (o.T if o.shape[1] > 1 else o[:, 0]) - centres[ball]
    d = np.broadcast_to(rays.d_at(ray), (3, len(ray))).T
    b = np.einsum("ki,ki->k", f, d)
    miss = f - b[:, None] * d  # the closest approach to the centre
    half2 = radii[ball] ** 2 - np.einsum("ki,ki->k", miss, miss)  # the half chord, squared
    half = np.sqrt(np.maximum(half2, 0.0))
    keep = (half2 >= 0) & (half - b > 0) & (-b - half < rays.t_max_at(ray))
    return ray[keep], ball[keep], np.maximum(-b[keep] - half[keep], 0.0)


def _frame_pairs(rays: Rays, blocks: np.ndarray, centres: np.ndarray, radii: np.ndarray):
    """The pixels of each ball's block (``blocks`` (m, 4)) whose rays meet the ball: ray,
    ball and entry distance, by batches of balls (``blocks.block_pairs``)."""
    cols = rays.grid.cols
    out = [], [], []
    for row, col, ball in block_pairs(blocks):
        for part, got in zip(
            out, _meets(rays, row * cols + col, ball, centres, radii), strict=True
        ):
            part.append(got)
    if not out[0]:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return tuple(np.concatenate(part) for part in out)


def cast_instances(
    rays: Rays,
    verts: np.ndarray,
    matrices: np.ndarray,
    best_t: np.ndarray,
    cast_all,
    pairs: tuple | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rays cast on a prototype's mesh (``verts``) at each of ``matrices``, by ``cast_all``
    (``bvh.own_space_caster``'s: rays in the mesh's own space, all at once): per ray that
    hits one nearer than ``best_t`` (updated in place), its ray index, the instance's
    index, the world point and the unit world normal (M^-T of the face's).

    Each pair's ray starts where it enters the mesh's own box (the mesh's bounds, not the
    fitted primitive's: what Blender is asked does not depend on the analysis; a pair
    that misses it, or enters it beyond its ray's best hit, is not cast: at 10^4 instances
    on a Full-HD frame that dropped 41 % of a cube scatter's pairs and 15 % of a
    cylinder's), so that its single-precision coordinates are the mesh's size, not the
    camera's distance. Of a ray's hits the nearest is kept, the nearest ball's on a tie."""
    matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    ray, inst, start = pairs if pairs is not None else prototype_pairs(rays, verts, matrices)
    # An instance scaled to nothing (a common way to hide one) has no surface to hit,
    # and no inverse: its pairs are not cast.
    inv, flat = inverses(matrices)
    if flat.any():
        live = ~flat[inst]
        ray, inst, start = ray[live], inst[live], start[live]
    none = np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))
    if not len(ray):
        return none
    box_lo, box_hi = own_box(verts)
    found = []  # (pair, t, own point, own normal) of each batch's hits
    for lo in range(0, len(ray), CAST_BATCH):
        at = slice(lo, lo + CAST_BATCH)
        r, i = ray[at], inst[at]
        o, d = _own_rays(rays, r, inv, i)
        t_max = np.broadcast_to(rays.t_max_at(r), len(r))
        begins = np.maximum(start[at], box_entry(o, d, box_lo, box_hi, t_max))
        live = np.flatnonzero(begins < best_t[r])
        o, d, t_max, b = o[live], d[live], t_max[live], begins[live]
        scale = norm_rows(d)  # own units per world unit along the ray
        hit, loc, nrm, dist = cast_all(o + b[:, None] * d, d, (t_max - b) * scale)
        t = b[hit] + dist[hit] / scale[hit]
        found.append((lo + live[hit], t, loc[hit], nrm[hit]))
    k, t, loc, nrm = (np.concatenate(part) for part in zip(*found, strict=True))
    # Per ray its nearest hit, of equal ones the nearest ball's, and of those the first
    # instance's ...
    order = np.lexsort((k, start[k], t, ray[k]))
    first = order[np.r_[True, ray[k[order]][1:] != ray[k[order]][:-1]]] if len(order) else order
    # ... where it is nearer than what the ray hit before.
    keep = first[t[first] < best_t[ray[k[first]]]]
    k, loc, nrm = k[keep], loc[keep], nrm[keep]
    best_t[ray[k]] = t[keep]
    i = inst[k]
    point = _mapped(matrices, i, loc.T, 1.0)
    world_n = _mapped(np.swapaxes(inv, 1, 2), i, nrm.T, 0.0)  # M^-T n
    world_n /= np.linalg.norm(world_n, axis=1)[:, None]
    return ray[k], i, point, world_n


def inverses(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverses of (m, 4, 4) matrices, and which are singular (their inverse left 0):
    np.linalg.inv refuses a whole stack for one singular matrix."""
    det = np.linalg.det(matrices)  # (the LU factors inv works from: 0 exactly where it fails)
    flat = ~np.isfinite(det) | (det == 0)
    inv = np.zeros_like(matrices)
    inv[~flat] = np.linalg.inv(matrices[~flat])
    return inv, flat


def realizing_costs_more(triangles: int, pairs: int) -> bool:
    """Whether realizing the instances for the Raycast node would take longer than casting
    their pairs in their prototypes' spaces (``REALIZE_SECONDS``, ``TRIANGLE_SECONDS``,
    ``PAIR_SECONDS``)."""
    return REALIZE_SECONDS + triangles * TRIANGLE_SECONDS > pairs * PAIR_SECONDS
