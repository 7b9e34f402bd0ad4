"""Kernels for one object over a block of a camera frame, using the frame's structure.

The generic kernels of ``intersect`` treat every pixel as an arbitrary ray. On a
camera frame most of their work is shared by the whole block:

* orthographic frame: the direction w is common and the origins are affine in the
  pixel (a column part plus a row part), so everything a ray meets is affine or
  quadratic in the column and the row. A sphere's squared distance from the ray is
  dx(col)^2 + dy(row)^2 and its distance along w a constant; a box's slab entry and
  exit distances are a column part plus a row part. A few operations per pixel
  instead of tens. Rounding differs from the generic kernel by a few ulps (the issue
  allows 1e-12 relative; the tests hold them to that).
* perspective frame: the origin is common. For a sphere with the camera outside it,
  the generic quadratic's near root is min(q, k/q) with q = sqrt(disc) - b and the
  bounding-sphere cull is |l|^2 >= r^2 or b >= 0 on the same numbers: the generic
  kernel's arithmetic without its branches, hence its bits.

Each kernel returns (t, part, ok): t = inf where the ray misses, part the hit surface
(a scalar when it is the only one), ok the seed's cull survivors (None: all).
Conditions under which a kernel is exact are checked by ``choose``; otherwise the
generic kernel runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .blocks import camera_axes
from .intersect import dot, norm
from .rays import Rays
from .shapes import Box, Shape, Sphere

# A box slab this close to parallel to the rays (|grad.w| / |grad|) goes to the generic
# kernel: the column and row parts of its crossing distance would cancel.
STEEP = 1e-3


@dataclass
class Axes:
    """An orthographic frame's separable parts: world origins = cols[:, c] + rows[:, r].

    For an unsheared camera with an axis-aligned frame, a pixel's x_pix depends on its
    column only and y_pix on its row only (the frame's rows run along the camera's X):
    the seed's rectangle test becomes an interval of columns and one of rows, and the
    disc test one addition per pixel. The values are those of the pixel centres to the
    last bits of the camera's rounding.
    """

    cols: np.ndarray  # (3, C)
    rows: np.ndarray  # (3, R)
    x: np.ndarray  # image-plane x_pix per column
    y: np.ndarray  # y_pix per row
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray  # the common direction
    z: float  # o.w of the origins (the camera's plane)
    plane: float  # the largest o.w of any origin, with room for rounding


def axes_of(rays: Rays) -> Axes | None:
    """The separable parts of an orthographic camera frame, or None when it has none."""
    grid = rays.grid
    tr, _, bl, tl = grid.corners
    if not rays.parallel or not (tr[1] == tl[1] and bl[0] == tl[0]) or camera_axes(grid) is None:
        return None
    cols, rows = grid.axes()
    u, v, w = rays.frame
    x = rays.image_xy(cols + rows[:, :1])[0]
    y = rays.image_xy(cols[:, :1] + rows)[1]
    corners = cols[:, [0, -1, 0, -1]] + rows[:, [0, 0, -1, -1]]
    on_plane = w @ corners
    room = 1e-12 * (1.0 + float(np.abs(corners).max()))
    return Axes(cols, rows, x, y, u, v, w, float(on_plane[0]), float(on_plane.max()) + room)


def ortho_sphere(axes: Axes, s: Sphere, rs: slice, cs: slice):
    """Near hit of parallel rays with a sphere wholly in front of the camera's plane."""
    u_c, v_c = s.center @ axes.u, s.center @ axes.v
    dx, dy = axes.x[None, cs] - u_c, axes.y[rs, None] - v_c
    r2 = s.radius * s.radius
    disc = r2 - (dx * dx + dy * dy)  # r^2 - |l|^2, l the closest approach
    b = axes.z - s.center @ axes.w  # (o - c).w, the same for every pixel
    with np.errstate(invalid="ignore"):
        q = np.sqrt(disc) - b  # the far root; the near one is k/q (no cancellation)
    t = (b * b - disc) / q  # k = |o - c|^2 - r^2 = b^2 - disc
    return np.where(disc > 0, t, np.inf), np.int8(0)


def box_slabs(axes: Axes, box: Box):
    """Per local axis: (column part, row part) of the slab entry and exit distances, and
    the entry face's part code; None if a slab is too close to parallel to the rays."""
    grad = np.linalg.inv(box.edges.T)
    slabs = []
    for i in range(3):
        ds = grad[i] @ axes.w
        if abs(ds) < STEEP * np.linalg.norm(grad[i]):
            if ds != 0:
                return None
        g_c = grad[i] @ (axes.cols - box.apex[:, None])  # s_i of the origins: column part
        g_r = grad[i] @ axes.rows  # and row part
        slabs.append((ds, g_c, g_r, np.int8(-np.sign(ds) * (i + 1))))
    return slabs


def ortho_box(slabs, rs: slice, cs: slice):
    """Near hit of parallel rays with a box wholly in front of the camera's plane."""
    near = far = None
    inside = True
    parts = []
    for ds, g_c, g_r, entry in slabs:
        if ds == 0:  # parallel to the slab: inside it or a miss, for every t
            s0 = g_c[None, cs] + g_r[rs, None]
            inside = inside & (s0 > 0) & (s0 < 1)
            continue
        lo_c, hi_c = -g_c[cs] / ds, (1 - g_c[cs]) / ds
        if ds < 0:
            lo_c, hi_c = hi_c, lo_c
        row = -g_r[rs, None] / ds
        lo, hi = lo_c[None, :] + row, hi_c[None, :] + row
        parts.append((lo, entry))
        near = lo if near is None else np.maximum(near, lo)
        far = hi if far is None else np.minimum(far, hi)
    part = parts[0][1]
    if len(parts) > 1:  # argmax over the entries, the first on a tie
        (lo0, p0), (lo1, p1) = parts[:2]
        part = np.where(lo1 > lo0, p1, p0)
        if len(parts) == 3:
            part = np.where(parts[2][0] > np.maximum(lo0, lo1), parts[2][1], part)
    hit = (near < far) & inside
    return np.where(hit, near, np.inf), part


def persp_sphere(o, d, s: Sphere):
    """Near hit of rays from one origin outside a sphere: the generic kernel's bits."""
    f = o - s.center.reshape(3, 1, 1)
    b = dot(f, d)
    lc = f - b * d  # the closest approach
    l2 = dot(lc, lc)
    r = s.radius
    nl = np.sqrt(l2)
    disc = (r - nl) * (r + nl)
    nf = norm(f)
    k = (nf - r) * (nf + r)
    ok = ~(l2 >= r * r) & ~(b >= 0)  # the bounding-sphere test: a sphere bounds itself
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.sqrt(np.maximum(disc, 0)) - b
        t = np.minimum(q, k / q)
    return np.where(ok & (disc > 0), t, np.inf), np.int8(0), ok


def choose(rays: Rays, shape: Shape, bounds, axes: Axes | None, how):
    """The specialised kernel for this object on this frame, or None for the generic one.

    Returns (f, culls): f(rs, cs) -> (t, part) and, if ``culls``, (t, part, ok) with
    the seed's cull survivors of the block (the caller culls otherwise).
    """
    if axes is not None:
        if how == "codes":
            return None
        front = shape.extent(axes.w, bounds)[0] - axes.z  # how far beyond the camera plane
        if isinstance(shape, Sphere) and front >= shape.radius:
            return (lambda rs, cs: ortho_sphere(axes, shape, rs, cs)), False
        if isinstance(shape, Box) and front > 1e-9 * (1 + abs(axes.z)):
            slabs = box_slabs(axes, shape)
            if slabs is not None:
                return (lambda rs, cs: ortho_box(slabs, rs, cs)), False
        return None
    if rays.parallel or rays.grid is None or not isinstance(shape, Sphere):
        return None
    o = rays.o.reshape(3, 1, 1)
    if norm(o - shape.center.reshape(3, 1, 1)).item() <= shape.radius * (1 + 1e-9):
        return None  # the camera inside (or on) the sphere: the far root, generic kernel
    d = rays.d.reshape(3, *rays.shape)
    return (lambda rs, cs: persp_sphere(o, d[:, rs, cs], shape)), True
