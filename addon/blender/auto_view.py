"""``--camera auto``: an orthographic view framing every visible object, for files without a
camera (asset files), as Blender's View All frames them, from the default viewport's
direction.

No camera object is made (the file is not changed): the view is a camera grid of its own,
and the report records it (location, rotation, ortho scale, clip range), so that a camera
with those settings renders the same frame.
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Quaternion

from ..analytic.inputs import InputError
from ..analytic.rays import Grid, Rays, grid_rays
from .camera import BYTES_PER_RAY, check_memory
from .convert import matrix_array
from .recognise import NOT_GEOMETRY
from .tags import ours

AUTO = "auto"
AUTO_SIZE = (960, 540)  # pixels, when no --resolution is given
# The 3D viewport's view of Blender's startup file (Layout workspace): from front right,
# above, looking down at the origin (region_3d.view_rotation, w x y z).
DEFAULT_VIEW = (0.7123758792877197, 0.4410620927810669, 0.28735825419425964, 0.4641229212284088)
MARGIN = 0.05  # of the objects' larger extent across the view, on every side of the frame
DEPTH_PAD = 0.1  # of the objects' size, before the nearest and after the farthest point


def visible_corners(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer) -> np.ndarray:
    """(k, 3) world corners of the bounding boxes of everything visible that has a surface:
    objects and the instances they make (instanced collections, Geometry Nodes), as
    evaluated (the view layer's depsgraph holds what is visible only). Cameras, lights,
    empties and our overlays are left out."""
    view_layer.update()
    corners = []
    for inst in view_layer.depsgraph.object_instances:
        obj = inst.instance_object if inst.is_instance else inst.object
        owner = (inst.parent if inst.is_instance else inst.object).original
        if obj.type in NOT_GEOMETRY or obj.type == "EMPTY" or ours(owner) or ours(obj.original):
            continue
        box = np.array([list(c) for c in obj.bound_box], dtype=np.float64)
        m = matrix_array(inst.matrix_world)
        world = box @ m[:3, :3].T + m[:3, 3]
        if np.all(np.isfinite(world)):
            corners.append(world)
    return np.concatenate(corners) if corners else np.zeros((0, 3))


def frame_points(points: np.ndarray, rotation: np.ndarray, size: tuple[int, int]) -> dict:
    """The orthographic view, looking along ``rotation``'s -Z, whose frame of ``size``
    pixels holds every point with MARGIN to spare, and whose clip range holds them all.

    Returns the camera's world matrix (4, 4), its frame corners in camera space and
    ``ortho_scale`` (the frame's larger side, as Blender's sensor fit AUTO takes it), and
    the clip range [near, far]. Without points it frames the unit cube about the origin.
    """
    if len(points) == 0:
        points = np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
    local = points @ rotation  # camera-space coordinates (rotation only)
    lo, hi = local.min(axis=0), local.max(axis=0)
    extent = hi - lo
    scale = float(np.abs(local).max())
    tiny = 1e-6 * max(scale, 1.0)  # a single point still gets a frame and a clip range
    width, height = size
    aspect = width / height
    half = extent[:2] / 2 + MARGIN * max(float(extent[:2].max()), tiny)
    half_x = max(half[0], half[1] * aspect)
    half_y = half_x / aspect
    pad = DEPTH_PAD * max(float(extent.max()), tiny)
    centre = (lo + hi) / 2
    eye = np.array([centre[0], centre[1], hi[2] + pad])  # in front of every point
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = rotation @ eye
    corners = np.array(
        [
            [half_x, half_y, -1.0],
            [half_x, -half_y, -1.0],
            [-half_x, -half_y, -1.0],
            [-half_x, half_y, -1.0],
        ]
    )
    return {
        "matrix": matrix,
        "corners": corners,
        "ortho_scale": 2 * (half_x if width >= height else half_y),
        "clip": [pad / 2, float(extent[2]) + 1.5 * pad],
    }


def auto_rays(
    scene: bpy.types.Scene,
    view_layer: bpy.types.ViewLayer,
    stride: int = 1,
    size: tuple[int, int] | None = None,
    cost: float = BYTES_PER_RAY,
) -> tuple[Rays, dict]:
    """The auto view's rays (every ``stride``-th pixel, row 0 at the top) and what the
    report says of the view (``source.camera``)."""
    if stride < 1:
        raise InputError(f"stride must be at least 1, not {stride}")
    width, height = size or AUTO_SIZE
    check_memory((0, height), (0, width), stride, (width, height), cost)
    rotation = np.array([list(r) for r in Quaternion(DEFAULT_VIEW).normalized().to_matrix()])
    points = visible_corners(scene, view_layer)
    view = frame_points(points, rotation, (width, height))
    near, far = view["clip"]
    rows, cols = range(0, height, stride), range(0, width, stride)
    grid = Grid(
        rows=len(rows),
        cols=len(cols),
        stride=stride,
        width=width,
        height=height,
        corners=view["corners"],
        matrix=view["matrix"],
        ortho=True,
        near=near,
        far=far,
    )
    m = view["matrix"]
    source = {
        "camera": AUTO,
        "projection": "orthographic",
        "resolution": [width, height],
        "stride": stride,
        "clip": [near, far],
        "border": None,
        "auto": {
            "location": m[:3, 3].tolist(),
            "rotation_quaternion": list(Quaternion(DEFAULT_VIEW).normalized()),
            "direction": (-m[:3, 2]).tolist(),
            "ortho_scale": view["ortho_scale"],
            "framed_corners": len(points),
        },
    }
    return grid_rays(grid), source
