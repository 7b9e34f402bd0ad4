"""Vectors as arrays, and the small numerical pieces every kind's kernels share: the one
home of dot, norm, unit and cross.

Two layouts, named apart. The kernels' arrays are component-major: a vector field over k
rays is (3, k) (or (3, rows, cols) on a camera frame's block), a vector shared by all of
them (3, 1); ``dot``, ``norm``, ``unit``, ``cross_cm`` take those. Meshes and points are
rows, (..., 3): the ``_rows`` functions take those. Either way products are written term
by term, so that a vector and a block of them get the same bits (a numpy reduction over
an axis of 3 costs ten times the arithmetic, and np.cross tens of microseconds a call).
"""

from __future__ import annotations

import math

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component-major dot product, term by term (the same bits for any k)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(dot(a, a))


def unit(a: np.ndarray) -> np.ndarray:
    """(3, k) vectors scaled to unit length, without under/overflow."""
    m = np.maximum(np.maximum(np.abs(a[0]), np.abs(a[1])), np.abs(a[2]))
    s = a / m
    return s / norm(s)


def cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs tens of microseconds a call)."""
    a0, a1, a2 = np.asarray(a, float).tolist()
    b0, b1, b2 = np.asarray(b, float).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_cm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component-major a x b: (3, ...) arrays, either shared (3, 1...)."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def length(a) -> float:
    """|a| of a 3-vector, without under- or overflow (np.linalg.norm costs microseconds)."""
    return math.hypot(*(a.tolist() if isinstance(a, np.ndarray) else a))


def diff_of_squares(a, b):
    """a^2 - b^2 as (a - b)(a + b): exact near a = b where the plain form cancels."""
    return (a - b) * (a + b)


def roots(b, a, disc, k):
    """Both roots of a t^2 + 2 b t + k = 0 given disc = (b^2 - a k)/a, stably.

    q = -b - sign(b) sqrt(a disc); the roots are q/a and k/q (Ray Tracing Gems ch. 7,
    pbrt-v4): never subtracts two nearly equal numbers.
    """
    q = -b - np.copysign(np.sqrt(a * np.maximum(disc, 0)), b)
    return q / a, k / q


def first_positive(*ts):
    """Smallest t > 0 over the candidate arrays (inf if none) and which one it was.

    On a tie the first candidate wins (as argmin would have it).
    """
    best = np.where(ts[0] > 0, ts[0], np.inf)  # NaN compares False: becomes inf
    which = np.zeros(best.shape, np.int8)
    for i, t in enumerate(ts[1:], start=1):
        better = (t > 0) & (t < best)
        best = np.where(better, t, best)
        which[better] = i
    return best, which


def to_canonical(inv: np.ndarray, origin: np.ndarray, o, d):
    """Rays mapped by x -> inv (x - origin): (3, ...) origins and directions.

    ``inv`` is (3, 3, ...) per object (or (3, 3, 1...) broadcast), ``origin`` (3, ...).
    The ray parameter t is the same in both spaces: an affine map keeps it."""
    rel = o - origin
    oc = np.stack([inv[i, 0] * rel[0] + inv[i, 1] * rel[1] + inv[i, 2] * rel[2] for i in range(3)])
    dc = np.stack([inv[i, 0] * d[0] + inv[i, 1] * d[1] + inv[i, 2] * d[2] for i in range(3)])
    return oc, dc


def apply(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m v for (3, 3, ...) matrices and (3, ...) vectors, component-major."""
    return np.stack([m[i, 0] * v[0] + m[i, 1] * v[1] + m[i, 2] * v[2] for i in range(3)])


def apply_t(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m^T v for (3, 3, ...) matrices and (3, ...) vectors (normals by the inverse transpose)."""
    return np.stack([m[0, i] * v[0] + m[1, i] * v[1] + m[2, i] * v[2] for i in range(3)])


# -- rows of 3-vectors, (..., 3) ----------------------------------------------------------


def dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...,) a . b of rows: the same bits as np.sum(a * b, -1)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm_rows(a: np.ndarray) -> np.ndarray:
    return np.sqrt(dot_rows(a, a))


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) a x b of rows (broadcast)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def max_rows(a: np.ndarray) -> np.ndarray:
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])


def min_rows(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(a[..., 0], a[..., 1]), a[..., 2])


def unit_rows(v: np.ndarray) -> np.ndarray:
    """(..., 3) rows scaled to unit length without overflow or underflow (components of
    1e-300 or 1e300: scaled by their largest first); a zero row stays zero."""
    v = np.asarray(v, dtype=np.float64)
    m = np.max(np.abs(v), axis=-1, keepdims=True)
    s = v / np.where(m == 0, 1, m)
    n = norm_rows(s)[..., None]
    return s / np.where(n == 0, 1, n)


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...,) angle between unit rows in degrees, accurate near 0 (atan2 of |a x b|, a.b)."""
    return np.degrees(np.arctan2(norm_rows(cross_rows(a, b)), dot_rows(a, b)))
