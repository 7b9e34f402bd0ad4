"""Camera grids built by hand (numpy only), for the frame pass's tests."""

from __future__ import annotations

import numpy as np

from addon.analytic.rays import Grid


def camera(rng, ortho: bool, width=160, height=90, stride=1) -> Grid:
    """A camera 20 units out, looking at the origin, turned at random about its view axis."""
    eye = rng.normal(size=3)
    eye *= 20 / np.linalg.norm(eye)
    forward = -eye / 20
    up = np.cross(forward, rng.normal(size=3))
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, -forward, eye
    half_w, z = (9.0, -1.0) if ortho else (0.45, -1.0)
    half_h = half_w * height / width
    corners = np.array(
        [[half_w, half_h, z], [half_w, -half_h, z], [-half_w, -half_h, z], [-half_w, half_h, z]]
    )
    rows, cols = len(range(0, height, stride)), len(range(0, width, stride))
    return Grid(rows, cols, stride, width, height, corners, m, ortho)
