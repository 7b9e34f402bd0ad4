"""Rays through a view given by its matrices: a 3D viewport's view and projection.

A region of Blender's 3D viewport looks through its ``view_matrix`` (world to view, a
rigid motion) and ``window_matrix`` (view to clip space, perspective or orthographic, its
clip range and any lens shift or camera zoom folded in) at ``width`` x ``height`` pixels.
Unprojecting the clip-space corners on the near and far planes gives the frame and the
clip range, so the view's pixels are a camera grid like any other (``rays.Grid``): each
ray through a pixel centre, from the near plane to the far one.
"""

from __future__ import annotations

import numpy as np

from .rays import Grid, Rays, grid_rays

# Clip-space corners: top-right, bottom-right, bottom-left, top-left (the Grid's order).
NDC_CORNERS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]])


def view_grid(
    view_matrix: np.ndarray, window_matrix: np.ndarray, size: tuple[int, int], stride: int = 1
) -> Grid:
    """The camera grid of a view: every ``stride``-th pixel of ``size`` (width, height).

    ValueError for matrices that give no view (singular, not finite, an empty clip range)."""
    view = np.asarray(view_matrix, dtype=np.float64).reshape(4, 4)
    window = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    width, height = (int(x) for x in size)
    if width < 1 or height < 1 or stride < 1:
        raise ValueError(f"a view of {width} x {height} pixels at stride {stride} has no rays")
    if not (np.all(np.isfinite(view)) and np.all(np.isfinite(window))):
        raise ValueError("the view's matrices are not finite")
    try:
        camera, unproject = np.linalg.inv(view), np.linalg.inv(window)
    except np.linalg.LinAlgError:
        raise ValueError("the view's matrices are singular") from None
    lengths = np.linalg.norm(camera[:3, :3], axis=0)
    camera[:3, :3] /= lengths  # a rigid view: axes of unit length, as the Grid takes them

    def at(depth: float) -> np.ndarray:  # view-space frame corners on a clip plane
        p = np.c_[NDC_CORNERS, np.full(4, depth), np.ones(4)] @ unproject.T
        return p[:, :3] / p[:, 3:]

    near_corners, far_corners = at(-1.0), at(1.0)
    near, far = float(-near_corners[0, 2]), float(-far_corners[0, 2])
    ortho = bool(window[3, 3] != 0)
    if not far > near or (not ortho and not near > 0):
        raise ValueError(f"the view clips everything (near {near:g}, far {far:g})")
    rows, cols = range(0, height, stride), range(0, width, stride)
    return Grid(
        rows=len(rows),
        cols=len(cols),
        stride=stride,
        width=width,
        height=height,
        corners=near_corners,
        matrix=camera,
        ortho=ortho,
        near=near,
        far=far,
    )


def view_rays(
    view_matrix: np.ndarray, window_matrix: np.ndarray, size: tuple[int, int], stride: int = 1
) -> Rays:
    """A ray through every ``stride``-th pixel centre of the view, row 0 at the top."""
    return grid_rays(view_grid(view_matrix, window_matrix, size, stride))
