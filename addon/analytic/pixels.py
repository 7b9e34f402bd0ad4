"""A camera frame's structure, for kernels over a block of its pixels.

The generic kernels of the kinds treat every pixel as an arbitrary ray. On a camera
frame much of their work is shared by the whole block:

* orthographic frame (``Axes``): the direction w is common and the origins are affine in
  the pixel (a column part plus a row part), so what a ray meets is affine or quadratic
  in the column and the row, and the seed's rectangle test is a range of columns and of
  rows;
* perspective frame (``Pinhole``): the origin is common (each ray starts where its line
  crosses the near plane) and a pixel's unnormalised direction L = M (x(col), y(row), z)
  is a column part plus a row part, and so is any linear function of it and |L|^2; the
  seed's bounding-sphere test is a column part plus a row part less one square
  (``Conic``).

A kind's ``frame_kernel`` builds on these: ``choose`` checks what every such kernel relies
on and asks the kind, with the object's block of the frame (a ``Frame``), for a
``FrameKernel``. A kernel returns (t, part), or (t, part, ok) when it culls its own
pixels; misses come out as inf or NaN (the depth pass silences numpy's warnings once).

Arrays' shapes follow ``kinds.base``: (3, C) and (3, R) a frame's column and row parts
along its C columns and R rows, (rows, cols) a block's image.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .rays import Rays


def inside_runs(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``inside_run`` of many intervals (``lo``, ``hi`` (m,)) at once: first, stop (m,),
    (0, 0) for an empty run."""
    n = len(x)
    if n > 1 and x[0] > x[-1]:  # decreasing: the run of the reversed, increasing x
        first, stop = inside_runs(x[::-1], lo, hi)
        return np.where(first < stop, n - stop, 0), np.where(first < stop, n - first, 0)
    first = x.searchsorted(lo, side="right")  # the first x > lo
    stop = x.searchsorted(hi, side="left")  # the first x >= hi
    empty = first >= stop
    return np.where(empty, 0, first), np.where(empty, 0, stop)


def outside_disc(dx: np.ndarray, dy: np.ndarray, radius: float) -> np.ndarray:
    """The seed's disc test on offsets from the disc's centre (on the circle = culled)."""
    return dx * dx + dy * dy >= radius * radius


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
    uvw: np.ndarray  # (3, 3) rows u, v, w

    def within(self, block: tuple) -> Axes:
        """The parts of a block's rows and columns only (kernels index them from 0)."""
        r0, r1, c0, c1 = block
        return Axes(
            self.cols[:, c0:c1],
            self.rows[:, r0:r1],
            self.x[c0:c1],
            self.y[r0:r1],
            self.u,
            self.v,
            self.w,
            self.z,
            self.plane,
            self.uvw,
        )


def shifted(f, block: tuple):
    """f over a block's own indices as a function of frame slices."""
    r0, c0 = block[0], block[2]
    return lambda rs, cs: f(slice(rs.start - r0, rs.stop - r0), slice(cs.start - c0, cs.stop - c0))


def axes_of(rays: Rays) -> Axes | None:
    """The separable parts of an orthographic camera frame, or None when it has none."""
    grid = rays.grid
    if not rays.parallel or not grid.separable:
        return None
    cols, rows = grid.parts()
    u, v, w = rays.basis
    x = rays.image_xy(cols + rows[:, :1])[0]
    y = rays.image_xy(cols[:, :1] + rows)[1]
    if not all(len(a) < 2 or np.all(np.diff(a) > 0) or np.all(np.diff(a) < 0) for a in (x, y)):
        return None  # pixels closer than the rounding: no runs of columns and rows
    corners = cols[:, [0, -1, 0, -1]] + rows[:, [0, 0, -1, -1]]
    on_plane = w @ corners
    room = 1e-12 * (1.0 + float(np.abs(corners).max()))
    return Axes(
        cols,
        rows,
        x,
        y,
        u,
        v,
        w,
        float(on_plane[0]),
        float(on_plane.max()) + room,
        np.array((u, v, w)),
    )


@dataclass
class Pinhole:
    """A perspective frame's separable parts: the ray of pixel (r, c) runs along
    L = M (x[c], y[r], z) from the camera's origin, M the camera's (unsheared) axes.

    Each ray starts where its line crosses the near plane, at ``near`` L from the
    origin: a kernel finds the hit at t_L L along the line and gives t = (t_L - near) |L|,
    which is the ray's own distance for an object wholly beyond the near plane (no part of
    it lies between the origin and the ray's start)."""

    x: np.ndarray  # (cols,) camera-space frame x per column
    y: np.ndarray  # (rows,)
    z: float  # the frame plane
    axes: np.ndarray  # (3, 3) unit camera axes (columns)
    scale: np.ndarray  # their lengths
    origin: np.ndarray
    n: tuple  # |L|^2 as (column, row) parts: M's columns are orthogonal
    near: float = 0.0  # where the rays start, in units of L
    clip_start: float = 0.0  # the near plane's distance along the view

    def within(self, block: tuple) -> Pinhole:
        """The parts of a block's rows and columns only (kernels index them from 0)."""
        r0, r1, c0, c1 = block
        n = (self.n[0][c0:c1], self.n[1][r0:r1])
        return Pinhole(
            self.x[c0:c1],
            self.y[r0:r1],
            self.z,
            self.axes,
            self.scale,
            self.origin,
            n,
            self.near,
            self.clip_start,
        )

    def beyond_near(self, centre: np.ndarray, radius: float) -> bool:
        """Whether a ball lies wholly beyond the near plane (and the rays start before it)."""
        return bool(self.balls_beyond_near(ball_terms(self, centre, radius))[0])

    def balls_beyond_near(self, terms: BallTerms) -> np.ndarray:
        """beyond_near of many balls at once (their ``ball_terms``)."""
        depth = terms.depth
        return depth - terms.r > self.clip_start * (1 + 1e-9) + 1e-12 * np.abs(depth)

    def distance(self, t_l: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
        """t = (t_L - near) |L|: the rays' own distance of hits at t_L L (in place)."""
        if self.near:
            t_l -= self.near
        t_l *= np.sqrt(summed(self.n, rs, cs))
        return t_l

    def linear(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """g.L as (column, row) parts; for k vectors g (k, 3) at once, (k, cols) and (k, rows)."""
        gc = (g @ self.axes) * self.scale
        return self.parts(gc[..., 0:1], gc[..., 1:2], gc[..., 2:3])

    def scaled(self, g: np.ndarray) -> np.ndarray:
        """Vectors ``g`` (..., 3) in the scaled camera axes ((g @ axes) * scale), coordinate
        by coordinate, each a sum of products in one order: one vector's and a thousand's
        are the same bits (a batch's and each object's own kernel's)."""
        ax, out = self.axes, np.empty(np.shape(g))
        for a in range(3):
            along = g[..., 0] * ax[0, a] + g[..., 1] * ax[1, a] + g[..., 2] * ax[2, a]
            out[..., a] = along * self.scale[a]
        return out

    def parts(self, g0, g1, g2) -> tuple[np.ndarray, np.ndarray]:
        """(column, row) parts of g.L from g's coordinates in the scaled camera axes
        (g0, g1, g2 = (g @ axes) * scale): floats, or (k, 1) arrays for k vectors."""
        return g0 * self.x + g2 * self.z, g1 * self.y


def summed(parts: tuple[np.ndarray, np.ndarray], rs: slice, cs: slice) -> np.ndarray:
    """A (column part, row part) pair over a block's slices: (rows, cols)."""
    c, r = parts
    return c[None, cs] + r[rs, None]


def pinhole_of(rays: Rays) -> Pinhole | None:
    """The separable parts of a perspective camera frame, or None when it has none."""
    grid = rays.grid
    if rays.parallel or grid is None:
        return None
    if not grid.separable:
        return None
    tr, _, bl, tl = grid.corners
    axes = grid.unit_axes
    fx, fy = grid.fractions()
    x, y, z = tl[0] + fx * (tr[0] - tl[0]), tl[1] + fy * (bl[1] - tl[1]), float(tl[2])
    s2 = axes[1] * axes[1]
    n = (s2[0] * x * x + s2[2] * z * z, s2[1] * y * y)
    near = grid.near / grid.depth
    return Pinhole(x, y, z, axes[0], axes[1], grid.matrix[:3, 3].copy(), n, near, grid.near)


@dataclass
class Conic:
    """The seed's bounding-sphere test over a perspective block, f(rs, cs) -> survivors.

    With m = C - S and d = L / |L|, a ray survives when m.d > 0 and its closest approach
    l = |m x d| < r: m.L > 0 and disc = r^2 |L|^2 - |m x L|^2 > 0 (= |L|^2 (r^2 - l^2)).
    In the camera's basis L = (sx x, sy y, sz z) and m x L has a component of the row
    alone, one of the column alone and one column part plus row part, so disc is a
    column part plus a row part less one square: the closest approach without the
    cancellation of |m|^2 |L|^2 - (m.L)^2."""

    k: float  # |m|^2 - r^2 > 0: the camera outside the sphere
    ml: tuple  # parts of m.L
    disc: tuple  # parts of r^2 |L|^2 less the squares of the row-only and column-only terms
    mixed: tuple  # parts of the third component of m x L

    def parts(self, rs: slice, cs: slice) -> tuple[np.ndarray, np.ndarray]:
        """m.L and disc over block slices."""
        c3 = summed(self.mixed, rs, cs)
        disc = summed(self.disc, rs, cs)
        disc -= c3 * c3
        return summed(self.ml, rs, cs), disc

    @staticmethod
    def test(ml: np.ndarray, disc: np.ndarray) -> np.ndarray:
        return (ml > 0) & (disc > 0)

    def __call__(self, rs: slice, cs: slice) -> np.ndarray:
        return self.test(*self.parts(rs, cs))


@dataclass(frozen=True)
class BallTerms:
    """What the bounding-sphere test needs of balls (centre C, radius r) seen from a
    pinhole's origin S, for m balls at once (arrays (m,)): m = C - S in the camera's unit
    basis (a0, a1, a2), k = |m|^2 - r^2, the depth of C along the view, r and r^2. Worked
    coordinate by coordinate, each a sum of products in one order, so that one ball's
    terms and a thousand balls' are the same bits (``conic`` and ``Kind.frame_batch``)."""

    a0: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    k: np.ndarray
    depth: np.ndarray
    r: np.ndarray
    r2: np.ndarray


def ball_terms(pin: Pinhole, centres, radii) -> BallTerms:
    """BallTerms of balls ``centres`` (m, 3) or (3,), ``radii`` (m,) or one float."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    m0, m1, m2 = (c - pin.origin).T
    ax = pin.axes
    a0 = m0 * ax[0, 0] + m1 * ax[1, 0] + m2 * ax[2, 0]
    a1 = m0 * ax[0, 1] + m1 * ax[1, 1] + m2 * ax[2, 1]
    a2 = m0 * ax[0, 2] + m1 * ax[1, 2] + m2 * ax[2, 2]
    r2 = r * r
    k = m0 * m0 + m1 * m1 + m2 * m2 - r2
    return BallTerms(a0, a1, a2, k, -a2, r, r2)


def ball_pairs(pin: Pinhole, terms: BallTerms, p: Pairs) -> tuple[np.ndarray, np.ndarray]:
    """``conic``'s m.L and disc (the same products in the same order: its bits) on
    ``Pairs`` of frame pixels and balls of ``terms``, each part on its block's columns or
    rows."""
    s0, s1, s2 = pin.scale.tolist()
    z, jc, jr = pin.z, p.col_j, p.row_j
    x, y = pin.x[p.col_cols], pin.y[p.row_rows]
    a0, a1, a2, r2 = terms.a0[jc], terms.a1[jc], terms.a2[jc], terms.r2[jc]
    col = a2 * s0 * x - a0 * s2 * z  # (m x L) . Y: the column alone
    disc_c = r2 * pin.n[0][p.col_cols] - col * col
    mixed_c, ml_c = -a1 * s0 * x, a0 * s0 * x + a2 * s2 * z
    a0, a1, a2, r2 = terms.a0[jr], terms.a1[jr], terms.a2[jr], terms.r2[jr]
    row = a1 * s2 * z - a2 * s1 * y  # (m x L) . X: the row alone
    disc = p.summed(disc_c, r2 * pin.n[1][p.row_rows] - row * row)
    c3 = p.summed(mixed_c, a0 * s1 * y)  # the third component, column part + row part
    disc -= c3 * c3
    return p.summed(ml_c, a1 * s1 * y), disc


def conic(pin: Pinhole, centre: np.ndarray, radius: float) -> Conic | None:
    """The test for a sphere over the block of ``pin`` (Pinhole.within), or None when it
    needs the per-pixel form (the camera on or inside the sphere)."""
    terms = ball_terms(pin, centre, radius)
    k, r2 = float(terms.k[0]), float(terms.r2[0])
    if not k > 1e-9 * r2:
        return None
    a0, a1, a2 = float(terms.a0[0]), float(terms.a1[0]), float(terms.a2[0])
    s0, s1, s2 = pin.scale.tolist()
    x, y, z = pin.x, pin.y, pin.z
    row = a1 * s2 * z - a2 * s1 * y  # (m x L) . X: the row alone
    col = a2 * s0 * x - a0 * s2 * z  # . Y: the column alone
    disc = (r2 * pin.n[0] - col * col, r2 * pin.n[1] - row * row)
    ml = pin.parts(a0 * s0, a1 * s1, a2 * s2)  # pin.linear(m) from m's a0, a1, a2
    return Conic(k, ml, disc, (-a1 * s0 * x, a0 * s1 * y))


@dataclass
class Mapped:
    """A frame seen in an affine kind's canonical space, x -> inv (x - origin): the ray
    parameter t is the same in both spaces.

    Orthographic: the canonical origins are still a column part plus a row part
    (``cols``, ``rows``) and the direction ``d`` (inv w) is common; ``axes`` is an Axes of
    them along the unit canonical direction, whose distances are ``stretch`` times t.
    Perspective: the origin is common (``origin``) and g.L' of the canonical direction
    L' = inv L is (inv^T g).L, a column part plus a row part (``linear``); distances stay
    the world pinhole's (``distance``)."""

    inv: np.ndarray
    origin: np.ndarray
    cols: np.ndarray | None = None
    rows: np.ndarray | None = None
    d: np.ndarray | None = None
    axes: Axes | None = None
    stretch: float = 1.0
    pin: Pinhole | None = None

    def linear(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.pin.linear(np.asarray(g) @ self.inv)

    def distance(self, t_l: np.ndarray, rs: slice, cs: slice) -> np.ndarray:
        return self.pin.distance(t_l, rs, cs)

    @property
    def n(self) -> tuple:
        return self.pin.n

    @property
    def near(self) -> float:
        return self.pin.near


def mapped(inv: np.ndarray, origin: np.ndarray, axes: Axes | None, pin: Pinhole | None) -> Mapped:
    """The frame (``axes`` or ``pin``, within a block) in the canonical space of x ->
    inv (x - origin)."""
    if pin is not None:
        return Mapped(inv, inv @ (pin.origin - origin), pin=pin)
    cols, rows, d = inv @ (axes.cols - origin[:, None]), inv @ axes.rows, inv @ axes.w
    size = float(np.linalg.norm(d))
    w = d / size
    helper = np.array([0.0, 0, 1]) if abs(w[2]) < 0.9 else np.array([1.0, 0, 0])
    u = helper - (helper @ w) * w
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    canon = Axes(cols, rows, None, None, u, v, w, 0.0, 0.0, np.array((u, v, w)))
    return Mapped(inv, origin, cols, rows, d, canon, size)


@dataclass(frozen=True)
class Frame:
    """One object's block of a camera frame, as its kind's ``frame_kernel`` sees it.

    Orthographic: ``axes``, the block's parts, and ``ahead``, how far the object's near
    side lies in front of the camera's plane along the rays (its extent's low end less
    the plane's o.w). Perspective: ``pin``, the block's parts (the object lies wholly
    beyond the near plane), and ``test``, the object's bounding-sphere test over the block
    (None where the camera is on or inside that sphere)."""

    axes: Axes | None = None
    ahead: float = 0.0
    pin: Pinhole | None = None
    test: Conic | None = None


@dataclass(frozen=True)
class FrameKernel:
    """A kind's kernel over a block of a frame, in either projection: ``run(rs, cs)`` on
    slices of the block's own rows and columns (from 0) gives (t, part), t (rows, cols)
    and part (rows, cols) or one int8; or, if it ``culls`` (it makes the seed's
    bounding-sphere test itself), (t, part, ok), ok (rows, cols) the rays the test
    passes."""

    run: Callable[[slice, slice], tuple]
    culls: bool = False


@dataclass
class Pairs:
    """Pairs of frame pixels and objects, an object's block of pixels at a time (p pairs),
    with what their blocks share: each block's columns (q entries of an object and a
    frame column) and its rows (s entries of an object and a frame row). A term of the
    column alone is worked once an entry and gathered to the pairs by ``at_col``, one of
    the row alone by ``at_row``: a block of w x h pixels costs w + h of those, not w h."""

    rows: np.ndarray  # (p,) frame rows
    cols: np.ndarray  # (p,) frame columns
    j: np.ndarray  # (p,) objects, among those given the batch
    col_cols: np.ndarray  # (q,) the frame column of each (object, column) entry
    col_j: np.ndarray  # (q,) its object
    at_col: np.ndarray  # (p,) each pair's column entry
    row_rows: np.ndarray  # (s,) the frame row of each (object, row) entry
    row_j: np.ndarray  # (s,)
    at_row: np.ndarray  # (p,)

    def summed(self, col_part: np.ndarray, row_part: np.ndarray) -> np.ndarray:
        """A column part (q,) plus a row part (s,) on the pairs (p,)."""
        return col_part[self.at_col] + row_part[self.at_row]

    def of(self, names: np.ndarray) -> Pairs:
        """The same pairs with their objects renamed: object i becomes ``names[i]``."""
        return replace(self, j=names[self.j], col_j=names[self.col_j], row_j=names[self.row_j])


@dataclass(frozen=True)
class FrameBatch:
    """A kind's kernel over many small objects of a frame at once, by pairs: ``taken``
    (m,) says which of the objects given it works (the others keep their own blocks and
    kernels); ``run(pairs)`` on ``Pairs`` of frame pixels and objects among those given
    gives (t, part, ok), each (p,) or part one int8: the bits each object's own frame
    kernel gives there, ok the rays its bounding-sphere (or disc) test passes."""

    taken: np.ndarray
    run: Callable[[Pairs], tuple]


def choose(
    shape,
    block: tuple,
    axes: Axes | None = None,
    pin: Pinhole | None = None,
    reach: tuple | None = None,
    test: Conic | None = None,
) -> FrameKernel | None:
    """The kind's kernel for this object on this frame, or None for the generic one.

    ``block`` (r0, r1, c0, c1) the object's pixels; ``axes``: an orthographic frame's
    (None where the seed's per-pixel tests cull the object: origins may lie in front of
    it), with ``reach`` the shape's extent along the rays; ``pin``: a perspective frame's
    within the block, ``test`` the object's Conic there. The kernel's ``run`` takes
    frame slices of ``block``.
    """
    if block[1] <= block[0] or block[3] <= block[2]:
        return None  # nothing to intersect
    if axes is not None:
        made = shape.frame_kernel(Frame(axes=axes.within(block), ahead=reach[0] - axes.z))
    elif pin is None or not pin.beyond_near(*shape.bounding_sphere()):
        return None  # across the near plane: the rays' own origins, generic kernel
    else:
        made = shape.frame_kernel(Frame(pin=pin, test=test))
    return None if made is None else FrameKernel(shifted(made.run, block), made.culls)
