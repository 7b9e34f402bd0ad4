"""Ray bundles: (n, 3) float64 origins and directions, all rays at once.

Directions may have any non-zero finite length; they are normalised once here
so that every ray parameter ``t`` downstream is a distance in scene units.
Parallel bundles (orthographic cameras, the seed's rays along +z) carry an
image-plane frame (u, v, w): w is the common direction and the bounding
rectangles of the seed live in the plane spanned by u and v.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

X, Y, Z = np.eye(3)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Normalise each row without overflow or underflow (components 1e-300 or 1e300)."""
    v = np.asarray(v, dtype=np.float64)
    m = np.max(np.abs(v), axis=-1, keepdims=True)
    s = v / m
    return s / np.sqrt(np.einsum("...i,...i->...", s, s))[..., None]


def image_frame(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal (u, v) across the unit direction w; the world xy axes for w = +-z."""
    if w[0] == 0 and w[1] == 0:
        return X.copy(), Y.copy()
    # Project the world axis least aligned with w out of it (Gram-Schmidt).
    helper = Z if abs(w[2]) < 0.9 else X
    u = helper - (helper @ w) * w
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    return u, v


@dataclass(frozen=True)
class Rays:
    origins: np.ndarray  # (n, 3)
    directions: np.ndarray  # (n, 3) unit
    given: np.ndarray  # (n, 3) directions as the caller gave them
    frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (u, v, w) if parallel
    shape: tuple[int, int] | None = None  # (rows, cols) when the rays form an image grid
    stride: int = 1  # grid rays: every stride-th pixel of the frame

    def __len__(self) -> int:
        return len(self.origins)

    @property
    def parallel(self) -> bool:
        return self.frame is not None

    def grid_pixel(self, index: np.ndarray) -> np.ndarray:
        """(k, 2) frame pixel (row, column) of grid rays, row 0 at the top."""
        rows, cols = np.divmod(np.asarray(index), self.shape[1])
        return np.stack([rows, cols], axis=-1) * self.stride

    def pixels(self) -> np.ndarray:
        """(n, 2) image-plane coordinates (x_pix, y_pix) of the origins; parallel rays only."""
        u, v, _ = self.frame
        return np.stack([self.origins @ u, self.origins @ v], axis=1)


def check_rays(origins: np.ndarray, directions: np.ndarray) -> str | None:
    """Why these arrays are not a valid bundle, or None."""
    if origins.ndim != 2 or origins.shape[1:] != (3,) or directions.shape != origins.shape:
        return "origins and directions must both be (n, 3) arrays"
    bad = ~np.all(np.isfinite(origins), axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: origin is not finite"
    bad = ~np.all(np.isfinite(directions), axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: direction is not finite"
    bad = np.all(directions == 0, axis=1)
    if bad.any():
        return f"ray {int(np.argmax(bad))}: direction is zero"
    return None


def make_rays(
    origins,
    directions,
    frame: tuple[np.ndarray, np.ndarray] | None = None,
    shape: tuple[int, int] | None = None,
    stride: int = 1,
) -> Rays:
    """A bundle from explicit rays; detects a common direction and gives it a frame.

    ``frame`` = (u, v) overrides the image-plane axes of a parallel bundle (a camera's).
    """
    o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(directions, dtype=np.float64)
    g = np.broadcast_to(g, o.shape).copy() if g.ndim == 1 else g.reshape(-1, 3)
    problem = check_rays(o, g)
    if problem:
        raise ValueError(problem)
    d = unit_rows(g)
    full = None
    if len(d) and np.all(d == d[0]):  # exactly parallel, so the seed's tests are exact
        w = d[0]
        u, v = frame if frame is not None else image_frame(w)
        full = (np.asarray(u, float), np.asarray(v, float), w)
    return Rays(o, d, g, full, shape, stride)
