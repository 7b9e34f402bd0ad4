"""Culling: the seed's conservative tests that rule a (ray, object) pair out.

Parallel rays (orthographic, the seed's rays along +z) are tested against the
object's bounding rectangle in the image plane, exactly as the seed writes it:

    no intersection if x_pix <= x_min or x_max <= x_pix or y_pix <= y_min or y_max <= y_pix

so a pixel on the edge is culled. A cylinder whose axis is parallel to the rays
projects onto a disc: the seed's second test compares the pixel's distance to the
centre with r (on the circle = culled). In tight mode a sphere's disc is tested too,
and the exact projected ellipse of the kinds whose projection is one (an ellipsoid, a
disc, an elliptic cylinder or a cone along the rays); each kind says which
(``image_outline``: an ``ImageDisc`` or an ``ImageEllipse``).

Rays that are not parallel use the seed's Q4 bounding-sphere test: with unit d,
mu = (C - S).d is the closest approach; reject when |C - S|^2 - mu^2 >= r^2, and
reject a sphere wholly behind the origin.

On a camera grid the tests run only on the pixels of each object's image-space
block (``blocks``): every other pixel is outside it by construction.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .blocks import block_pairs, block_pieces, bounding_balls, perspective_blocks, wholly_behind
from .kinds import Bounds, ImageDisc, ImageEllipse, Kind, rect
from .pixels import inside_runs, outside_disc
from .rays import Rays, chunks
from .vec import dot

CANDIDATE, RECT, DISC, BOUNDING_SPHERE, BEHIND, ELLIPSE = 0, 1, 2, 3, 4, 5
REASONS = {
    CANDIDATE: "candidate",
    RECT: "outside the bounding rectangle",
    DISC: "outside the projected disc",
    BOUNDING_SPHERE: "misses the bounding sphere",
    BEHIND: "behind the ray origin",
    ELLIPSE: "outside the projected ellipse",
}


def outside(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """One axis of the seed's rectangle test: culled if x <= lo or hi <= x."""
    return (x <= lo) | (hi <= x)


def inside_run(x: np.ndarray, lo: float, hi: float) -> tuple[int, int]:
    """[first, stop) of the entries of a strictly monotonic x that pass outside() (a run):
    by bisection, not a test of every entry."""
    first, stop = inside_runs(x, np.array([lo]), np.array([hi]))
    return int(first[0]), int(stop[0])


def outside_rect(pix: np.ndarray, r: tuple) -> np.ndarray:
    """The seed's rectangle test on pixel coordinates ``pix`` (2, ...); True = culled."""
    x, y = pix
    x_min, x_max, y_min, y_max = r
    return outside(x, x_min, x_max) | outside(y, y_min, y_max)


def outside_ellipse(px: np.ndarray, py: np.ndarray, ellipse: ImageEllipse) -> np.ndarray:
    """An ellipse's test on image-plane coordinates ``px``, ``py`` (...): culled where
    (p - c)^T Q (p - c) >= 1."""
    (cx, cy), q = ellipse.centre, ellipse.q
    dx, dy = px - cx, py - cy
    return q[0, 0] * dx * dx + 2 * q[0, 1] * dx * dy + q[1, 1] * dy * dy >= 1


def cull_codes(
    rays: Rays, shape: Kind, bounds: Bounds = "tight", idx: np.ndarray | None = None
) -> np.ndarray:
    """Why each ray (of ``idx``, or all) cannot hit ``shape`` (a REASONS code); 0 = candidate."""
    o = rays.o if idx is None else rays.o_at(idx)
    d = rays.d if idx is None else rays.d_at(idx)
    return codes_at(rays, shape, bounds, o, d, (len(rays) if idx is None else len(idx),))


def codes_at(rays: Rays, shape: Kind, bounds: Bounds, o, d, size: tuple) -> np.ndarray:
    """cull_codes() for rays given as component-major arrays (3, *size), or shared (3, 1...)
    (a camera frame's block of pixels is (3, rows, cols))."""
    col = (3,) + (1,) * len(size)  # a vector broadcast over the rays
    if rays.parallel:
        codes = np.zeros(size, dtype=np.int8)
        u, v, w = rays.basis
        pix = np.broadcast_to(rays.image_xy(o), (2, *size))
        codes[outside_rect(pix, rect(shape, u, v, bounds))] = RECT
        outline = shape.image_outline(u, v, w, bounds)
        if isinstance(outline, ImageDisc):
            centre, radius = outline.centre, outline.radius
            out = outside_disc(pix[0] - centre[0], pix[1] - centre[1], radius)
            codes[(codes == 0) & out] = DISC
        elif isinstance(outline, ImageEllipse):
            codes[(codes == 0) & outside_ellipse(pix[0], pix[1], outline)] = ELLIPSE
        ahead = shape.extent(w, bounds)[1]
        codes[(codes == 0) & (ahead <= dot(o, w.reshape(col)))] = BEHIND
        return codes
    centre, radius = shape.bounding_sphere()
    return sphere_test(centre.reshape(col) - o, d, radius * radius, size)


def closest_approach(m: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The seed's Q4: for m = C - S and unit d (component-major), mu = (C - S).d, where the
    ray S + mu d comes closest to C, and the perpendicular C - S - mu d there (not
    |C - S|^2 - mu^2: no cancellation far from the origin)."""
    mu = dot(m, d)
    return mu, m - mu * d


def sphere_test(m: np.ndarray, d: np.ndarray, r2, size: tuple) -> np.ndarray:
    """The seed's Q4 test, codes of ``size``: m = C - S and unit d component-major (any
    shapes broadcasting to (3, *size)), r2 the squared radius (or radii)."""
    codes = np.zeros(size, dtype=np.int8)
    mu, perp = closest_approach(m, d)
    codes[np.broadcast_to(dot(perp, perp) >= r2, size)] = BOUNDING_SPHERE
    outside = np.broadcast_to(dot(m, m) >= r2, size)
    codes[(codes == 0) & outside & np.broadcast_to(mu <= 0, size)] = BEHIND
    return codes


def pieces(
    rays: Rays, shapes: list[Kind], bounds: Bounds = "tight"
) -> Iterator[tuple[int, np.ndarray]]:
    """(object, ray indices) to test, at most about CHUNK rays at a time: on a camera grid
    the pixels of the object's block, else every ray."""
    for j, shape in enumerate(shapes):
        if rays.grid is not None:
            yield from ((j, idx) for idx in block_pieces(rays, shape, bounds))
        else:
            yield from ((j, np.arange(s.start, s.stop)) for s in chunks(len(rays)))


def survivors(rays: Rays, shape: Kind, bounds: Bounds, idx: np.ndarray) -> np.ndarray:
    """The rays of ``idx`` that the seed's tests do not rule out for ``shape``."""
    return idx[cull_codes(rays, shape, bounds, idx) == CANDIDATE]


def candidate_rays(
    rays: Rays, shapes: list[Kind], bounds: Bounds = "tight"
) -> Iterator[tuple[int, np.ndarray]]:
    """For each object in turn, the indices of the rays that survive culling, in pieces
    (an object may yield several, in increasing ray order)."""
    for j, idx in pieces(rays, shapes, bounds):
        keep = survivors(rays, shapes[j], bounds, idx)
        if len(keep):
            yield j, keep


def code_matrix(rays: Rays, shapes: list[Kind], bounds: Bounds = "tight") -> np.ndarray:
    """(n_rays, n_objects) cull codes of every pair (for reports on few rays)."""
    codes = np.zeros((len(rays), len(shapes)), np.int8)
    if not rays.parallel:  # one test, the bounding sphere's: all objects at once
        spheres = [s.bounding_sphere() for s in shapes]
        centres = np.array([c for c, _ in spheres], dtype=np.float64).reshape(-1, 3)
        radii = np.array([r for _, r in spheres], dtype=np.float64)
        step = max(1, MATRIX_PAIRS // max(len(rays), 1))
        for lo in range(0, len(shapes), step):
            hi = min(lo + step, len(shapes))
            codes[:, lo:hi] = sphere_codes(rays.o, rays.d, centres[lo:hi], radii[lo:hi])
        return codes
    for j, shape in enumerate(shapes):
        codes[:, j] = cull_codes(rays, shape, bounds)
    return codes


@dataclass
class PairCodes:
    """A code_matrix of few rays over many objects held as the pairs tested (sorted ray by
    ray, objects increasing); every other pair's code is ``rest``. A stride-64 frame's 510
    rays on 10^6 objects test a few thousand pairs: their table would be 510 MB."""

    shape: tuple[int, int]  # (rays, objects), as the code_matrix's
    ray: np.ndarray  # (k,) the pairs tested
    obj: np.ndarray
    code: np.ndarray  # (k,) int8
    rest: int = BOUNDING_SPHERE

    def row(self, q: int) -> tuple[np.ndarray, np.ndarray]:
        """The objects tested on ray ``q`` (increasing) and their codes."""
        lo, hi = np.searchsorted(self.ray, [q, q + 1])
        return self.obj[lo:hi], self.code[lo:hi]

    def dense(self) -> np.ndarray:
        """The whole code_matrix."""
        codes = np.full(self.shape, self.rest, np.int8)
        codes[self.ray, self.obj] = self.code
        return codes


def ray_codes(codes: np.ndarray | PairCodes, q: int) -> tuple[np.ndarray, np.ndarray]:
    """Row ``q`` of a code_matrix (dense or PairCodes): how many objects each reason
    culled (``REASONS`` order; candidates at 0) and the candidates, in object order."""
    if isinstance(codes, PairCodes):
        obj, code = codes.row(q)
        counts = np.bincount(code, minlength=len(REASONS))
        counts[codes.rest] += codes.shape[1] - len(obj)
        return counts, obj[code == CANDIDATE]
    row = codes[q]
    counts = np.bincount(row, minlength=len(REASONS))  # one pass over the objects' codes
    return counts, np.flatnonzero(row == CANDIDATE)


def dense_row(codes: np.ndarray | PairCodes, q: int) -> np.ndarray:
    """Row ``q`` of a code_matrix, dense or PairCodes, as codes per object."""
    if isinstance(codes, PairCodes):
        obj, code = codes.row(q)
        row = np.full(codes.shape[1], codes.rest, np.int8)
        row[obj] = code
        return row
    return codes[q]


def frame_codes(rays: Rays, listed: np.ndarray, shapes: list[Kind]) -> tuple[PairCodes, list]:
    """code_matrix of the rays ``listed`` of a perspective frame (indices into ``rays``)
    as the pairs tested (``PairCodes``), and its ``candidates_of``, bit for bit, its
    bounding-sphere test worked only where it can pass or say BEHIND:
    a ray whose pixel lies outside an object's block (``perspective_blocks``: every pixel
    whose ray's line passes within the bounding radius, and a pixel more) misses the
    sphere, unless the sphere lies wholly behind the camera (no block), whose pairs are
    all tested. The cost grows with the blocks' pixels, not with rays x objects (a report's
    510 rays of a stride-64 frame on 10^6 objects are 5 10^8 pairs)."""
    listed = np.asarray(listed, dtype=np.int64)
    m = len(shapes)
    centres, radii = balls = bounding_balls(shapes)
    outer, _ = perspective_blocks(rays, shapes, np.zeros(m, bool), balls)
    place = np.full(rays.n, -1, np.int64)  # a frame pixel's place among the listed rays
    place[listed] = np.arange(len(listed))
    found_q, found_j = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    for row, col, j in block_pairs(outer):
        q = place[row * rays.shape[1] + col]
        listed_here = q >= 0
        found_q.append(q[listed_here])
        found_j.append(j[listed_here])
    if rays.grid.unit_axes is not None:
        behind = np.flatnonzero(wholly_behind(rays.grid, centres, radii))
        found_q.append(np.repeat(np.arange(len(listed)), len(behind)))
        found_j.append(np.tile(behind, len(listed)))
    # Each pair once, ray-major (objects increasing): PairCodes' order.
    width = max(m, 1)
    q, j = np.divmod(np.unique(np.concatenate(found_q) * width + np.concatenate(found_j)), width)
    code = np.zeros(0, np.int8)
    if len(q):  # sphere_codes' arithmetic pair by pair: its bits
        o, d = rays.o_at(listed[q]), rays.d_at(listed[q])
        code = sphere_test(centres[j].T - o, d, radii[j] * radii[j], (len(q),))
    codes = PairCodes((len(listed), m), q, j, code.astype(np.int8, copy=False))
    # Only a pair tested can be a candidate: those, object-major.
    kept = code == CANDIDATE
    order = np.lexsort((q[kept], j[kept]))
    return codes, _by_object(j[kept][order], q[kept][order])


# Pairs a slab of code_matrix works on at once (each a few vectors of doubles).
MATRIX_PAIRS = 1 << 18


def sphere_codes(o: np.ndarray, d: np.ndarray, centres: np.ndarray, radii: np.ndarray):
    """codes_at()'s bounding-sphere test of rays ``o``, ``d`` (3, n) or shared (3, 1)
    against spheres ``centres`` (k, 3), ``radii`` (k,): codes (n, k), the same arithmetic
    pair by pair."""
    size = (max(o.shape[1], d.shape[1]), len(radii))
    return sphere_test(centres.T[:, None, :] - o[:, :, None], d[:, :, None], radii * radii, size)


def candidates_of(codes: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """candidate_rays() read off a code matrix: (object, its candidate rays) in object order."""
    ray, obj = np.nonzero(codes == CANDIDATE)  # row-major: read in memory order, then
    order = np.lexsort((ray, obj))  # object-major, rays increasing (a transposed scan of
    return _by_object(obj[order], ray[order])  # 510 x 10^6 codes costs seconds)


def _by_object(obj: np.ndarray, ray: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """Candidate pairs sorted object-major (rays increasing) as candidates_of gives them."""
    cuts = np.flatnonzero(np.diff(obj)) + 1
    objs, idx = np.split(obj, cuts), np.split(ray, cuts)
    return [(int(o[0]), r) for o, r in zip(objs, idx, strict=True) if len(o)]
