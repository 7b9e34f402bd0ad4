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
    origins (kept, as the origins are the rays')."""
    f_c = axes.cols - centre[:, None]
    (xc, yc, bc), (xr, yr, br) = axes.uvw @ f_c, axes.uvw @ axes.rows
    r2 = radius * radius

    def kernel(rs: slice, cs: slice):
        dx, dy = xc[None, cs] + xr[rs, None], yc[None, cs] + yr[rs, None]
        b = bc[None, cs] + br[rs, None]
        disc = r2 - (dx * dx + dy * dy)  # r^2 - |l|^2, l the closest approach
        q = np.sqrt(disc) - b  # the far root; the near one is k/q (no cancellation)
        t = (b * b - disc) / q  # k = |o - c|^2 - r^2 = b^2 - disc
        return np.where(disc > 0, t, np.inf), np.int8(0)

    return kernel
