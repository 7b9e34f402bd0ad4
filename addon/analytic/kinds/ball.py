"""A ball's hits over an orthographic frame block: the sphere's frame kernel, and the
ellipsoid's in its canonical frame, where it is the unit ball."""

from __future__ import annotations

import numpy as np

from ..pixels import Axes


def ortho_ball(axes: Axes, centre: np.ndarray, radius: float):
    """Near hit of parallel rays with a ball (``centre`` (3,), ``radius``) wholly in front
    of the camera's plane, as f(rs, cs) -> (t, part), t and part (rows, cols).

    o - c is the column part less the centre (the large coordinates cancel first) plus
    the row part, so its components along u, v and w are each a column part plus a row
    part; along w it is b = (o - c).w, the same for every pixel to the rounding of the
    origins (kept, as the origins are the rays'). Each part a sum of products in one
    order (``along``): a ball's own kernel and a batch of them give the same bits."""
    f_c = axes.cols - np.asarray(centre, dtype=np.float64).reshape(3, 1)
    (xc, yc, bc), (xr, yr, br) = along(axes.uvw, f_c), along(axes.uvw, axes.rows)
    r2 = radius * radius

    def kernel(rs: slice, cs: slice):
        return ball_hit(
            xc[None, cs] + xr[rs, None],
            yc[None, cs] + yr[rs, None],
            bc[None, cs] + br[rs, None],
            r2,
        ), np.int8(0)

    return kernel


def along(uvw: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The components of vectors ``f`` (3, ...) along the rows u, v, w of ``uvw`` (3, 3),
    each the sum f0 a0 + f1 a1 + f2 a2 in that order."""
    return tuple(f[0] * a[0] + f[1] * a[1] + f[2] * a[2] for a in uvw.tolist())


def ball_hit(dx, dy, b, r2):
    """The near root t of |o + t w - c| = r from the closest approach's components dx, dy
    across the rays and b = (o - c).w along them; inf where they miss."""
    disc = r2 - (dx * dx + dy * dy)  # r^2 - |l|^2, l the closest approach
    q = np.sqrt(disc) - b  # the far root; the near one is k/q (no cancellation)
    t = (b * b - disc) / q  # k = |o - c|^2 - r^2 = b^2 - disc
    return np.where(disc > 0, t, np.inf)
