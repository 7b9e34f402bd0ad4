"""Culling: the seed's conservative tests that rule a (ray, object) pair out.

Parallel rays (orthographic, the seed's rays along +z) are tested against the
object's bounding rectangle in the image plane, exactly as the seed writes it:

    no intersection if x_pix <= x_min or x_max <= x_pix or y_pix <= y_min or y_max <= y_pix

so a pixel on the edge is culled. A cylinder whose axis is parallel to the rays
projects onto a disc: the seed's second test compares the pixel's distance to the
centre with r (on the circle = culled). In tight mode a sphere's disc is tested too.

Rays that are not parallel use the seed's Q4 bounding-sphere test: with unit d,
mu = (C - S).d is the closest approach; reject when |C - S|^2 - mu^2 >= r^2, and
reject a sphere wholly behind the origin.
"""

from __future__ import annotations

import numpy as np

from .rays import Rays
from .shapes import Bounds, Cylinder, Shape, Sphere, rect

CANDIDATE, RECT, DISC, SPHERE, BEHIND = 0, 1, 2, 3, 4
REASONS = {
    CANDIDATE: "candidate",
    RECT: "outside the bounding rectangle",
    DISC: "outside the projected disc",
    SPHERE: "misses the bounding sphere",
    BEHIND: "behind the ray origin",
}
# Below this |axis x w| a cylinder counts as parallel to the rays (seed's second test).
PARALLEL_AXIS = 1e-9


def outside_rect(pix: np.ndarray, r: tuple) -> np.ndarray:
    """The seed's rectangle test on (n, 2) pixel coordinates; True = culled."""
    x, y = pix[:, 0], pix[:, 1]
    x_min, x_max, y_min, y_max = r
    return (x <= x_min) | (x_max <= x) | (y <= y_min) | (y_max <= y)


def image_disc(shape: Shape, rays: Rays, bounds: Bounds) -> tuple[np.ndarray, float] | None:
    """Centre (2,) and radius of a disc that holds the shape's projection, when the seed has one."""
    u, v, w = rays.frame
    if isinstance(shape, Cylinder):
        tilt = float(np.linalg.norm(np.cross(shape.axis, w)))
        if tilt > PARALLEL_AXIS:
            return None
        mid = (shape.c1 + shape.c2) / 2
        # Exactly r when parallel; a hair larger keeps a barely tilted axis conservative.
        return np.array([mid @ u, mid @ v]), shape.radius + shape.height / 2 * tilt
    if isinstance(shape, Sphere) and bounds == "tight":
        return np.array([shape.center @ u, shape.center @ v]), shape.radius
    return None


def cull_codes(
    rays: Rays, shape: Shape, bounds: Bounds = "tight", pix: np.ndarray | None = None
) -> np.ndarray:
    """Per ray, why the pair (ray, shape) is culled (a code of REASONS); 0 = candidate."""
    n = len(rays)
    codes = np.zeros(n, dtype=np.int8)
    if rays.parallel:
        u, v, w = rays.frame
        pix = rays.pixels() if pix is None else pix
        codes[outside_rect(pix, rect(shape, u, v, bounds))] = RECT
        disc = image_disc(shape, rays, bounds)
        if disc is not None:
            centre, radius = disc
            off = pix - centre
            far = np.einsum("ij,ij->i", off, off) >= radius * radius
            codes[(codes == 0) & far] = DISC
        ahead = shape.extent(w, bounds)[1]
        codes[(codes == 0) & (ahead <= rays.origins @ w)] = BEHIND
        return codes
    centre, radius = shape.bounding_sphere()
    m = centre - rays.origins  # C - S
    mu = np.einsum("ij,ij->i", m, rays.directions)
    # |C - S - mu d|^2 rather than |C - S|^2 - mu^2: no cancellation far from the origin.
    perp = m - mu[:, None] * rays.directions
    r2 = radius * radius
    codes[np.einsum("ij,ij->i", perp, perp) >= r2] = SPHERE
    outside = np.einsum("ij,ij->i", m, m) >= r2
    codes[(codes == 0) & outside & (mu <= 0)] = BEHIND
    return codes


def candidates(
    rays: Rays, shapes: list[Shape], bounds: Bounds = "tight", keep_codes: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Ray and object indices of every pair that survives culling, by ray then object.

    With ``keep_codes`` also the (n_rays, n_objects) matrix of cull codes, for reports.
    """
    pix = rays.pixels() if rays.parallel else None
    codes = np.zeros((len(rays), len(shapes)), np.int8) if keep_codes else None
    ray_idx, obj_idx = [np.zeros(0, int)], [np.zeros(0, int)]
    for j, shape in enumerate(shapes):
        c = cull_codes(rays, shape, bounds, pix)
        if codes is not None:
            codes[:, j] = c
        keep = np.flatnonzero(c == CANDIDATE)
        ray_idx.append(keep)
        obj_idx.append(np.full(len(keep), j))
    ri, oi = np.concatenate(ray_idx), np.concatenate(obj_idx)
    order = np.lexsort((oi, ri))
    return ri[order], oi[order], codes
