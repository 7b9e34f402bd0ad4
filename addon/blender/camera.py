"""Rays from Blender: a camera's pixels, or Empty objects marked as ray sources."""

from __future__ import annotations

import bpy
import numpy as np

from ..analytic.inputs import InputError, NoCamera, available_memory
from ..analytic.rays import Grid, Rays, grid_rays, make_rays, stride_that_fits, window_pixels
from .convert import matrix_array

# The object property (an add-on PropertyGroup, stored with the file) marking ray sources.
SOURCE_GROUP, SOURCE_FLAG = "analytic_raycast", "ray_source"
# What one ray costs in memory through the analysis alone (rays and their near-plane
# origins, depth buffer, hits, normals: 122 bytes measured at peak), with some to spare.
BYTES_PER_RAY = 160
USABLE = 0.8  # of the memory free, for one run


def check_memory(
    rows: tuple[int, int],
    cols: tuple[int, int],
    stride: int,
    size: tuple[int, int],
    cost: float = BYTES_PER_RAY,
) -> None:
    """InputError, before anything is allocated, when the window's rays at ``stride`` would
    take more memory than is free (``cost`` bytes a ray, as ``tasks.bytes_per_ray`` says
    of the run asked for), naming the stride that fits."""
    n = len(window_pixels(*rows, stride)) * len(window_pixels(*cols, stride))
    free = available_memory()
    if n * cost <= USABLE * free:
        return
    need = stride_that_fits(rows, cols, stride, cost, USABLE * free)
    advice = f"use a stride of {need} or more" if need else "not even one ray fits"
    raise InputError(
        f"{size[0]:,} x {size[1]:,} pixels at stride {stride} is {n:,} rays, about "
        f"{n * cost / 2**30:,.1f} GB with what was asked for, and {free / 2**30:,.1f} GB are "
        f"free: {advice}"
    )


def render_size(scene: bpy.types.Scene) -> tuple[int, int]:
    """The render resolution in pixels, with the resolution percentage applied."""
    r = scene.render
    return r.resolution_x * r.resolution_percentage // 100, (
        r.resolution_y * r.resolution_percentage // 100
    )


def view_frame(scene, camera, size: tuple[int, int] | None = None) -> np.ndarray:
    """The camera's frame corners (top-right, bottom-right, bottom-left, top-left), local.

    The frame is the one Blender renders at ``size`` pixels (the scene's render_size if
    None): a render takes its aspect from the whole pixels it renders, the resolution
    percentage applied and rounded down (159 x 100 at 10 % renders 15 x 10, a frame of
    3:2), where ``Camera.view_frame`` takes the resolution's. Unless the two are in
    proportion, the resolution is set for the call and restored at once.
    """
    r = scene.render
    size = size or render_size(scene)
    if size[0] * r.resolution_y == size[1] * r.resolution_x:  # the same aspect
        return np.array([list(c) for c in camera.data.view_frame(scene=scene)])
    saved = r.resolution_x, r.resolution_y, r.resolution_percentage
    try:
        r.resolution_x, r.resolution_y, r.resolution_percentage = size[0], size[1], 100
        return np.array([list(c) for c in camera.data.view_frame(scene=scene)])
    finally:
        r.resolution_x, r.resolution_y, r.resolution_percentage = saved


def render_matrix(camera: bpy.types.Object) -> np.ndarray:
    """The camera's world matrix as Blender renders from it: its location and rotation
    only. A render is the same whatever the camera's object scale or its parents' (an
    FBX rig at 0.01, say): each axis is taken at unit length."""
    m = matrix_array(camera.matrix_world)
    if not np.all(np.isfinite(m)):
        raise InputError(f"camera {camera.name!r} has a transform that is not finite")
    lengths = np.linalg.norm(m[:3, :3], axis=0)
    if not np.all(lengths > 1e-30 * max(1.0, float(np.abs(m[:3, 3]).max()))):
        raise InputError(f"camera {camera.name!r} has a zero scale: it renders no view")
    m[:3, :3] /= lengths
    if abs(np.linalg.det(m[:3, :3])) < 1e-9:
        raise InputError(f"camera {camera.name!r} is flattened by its transform: no view")
    return m


def border_window(scene: bpy.types.Scene, size: tuple[int, int]) -> dict | None:
    """The render border as the render takes it: the frame pixels [x0, x1) x [y0, y1)
    (y from the bottom, as Blender counts), or None when the whole frame renders."""
    r = scene.render
    if not r.use_border:
        return None
    width, height = size

    # Blender truncates border * size to whole pixels (render_init_from_main), the product
    # in single precision as its C code forms it (float * int): 0.7 * 90 is 63 there, 62.99..
    # in double.
    def pixel(fraction: float, count: int) -> int:
        return int(np.float32(fraction) * np.float32(count))

    x0, x1 = pixel(r.border_min_x, width), pixel(r.border_max_x, width)
    y0, y1 = pixel(r.border_min_y, height), pixel(r.border_max_y, height)
    if (x0, x1, y0, y1) == (0, width, 0, height):
        return None
    return {"x": [x0, x1], "y": [y0, y1], "crop": bool(r.use_crop_to_border)}


def camera_rays(
    scene: bpy.types.Scene,
    camera: bpy.types.Object | None = None,
    stride: int = 1,
    size: tuple[int, int] | None = None,
    cost: float = BYTES_PER_RAY,
) -> Rays:
    """A ray through the centre of every ``stride``-th pixel of the frame, row 0 at the top.

    As Blender renders the camera: ``Camera.view_frame`` gives the exact frame (sensor
    fit, shift, pixel aspect); the camera's location and rotation place it, its scale
    does not; rays run from its near clip plane to its far one, and only the pixels of
    the render border are cast. An orthographic camera casts parallel rays along its -Z,
    with its X and Y as the image-plane axes (the seed's case); a perspective camera
    casts along the lines from its origin.
    """
    camera = camera or scene.camera
    if camera is None or camera.type != "CAMERA":
        raise NoCamera(
            f"scene {scene.name!r} has no camera to cast rays from (--camera auto frames "
            "every visible object; --camera auto-if-missing does so where a file has none)"
        )
    if stride < 1:
        raise InputError(f"stride must be at least 1, not {stride}")
    if camera.data.type not in ("ORTHO", "PERSP"):
        raise InputError(
            f"camera {camera.name!r} is {camera.data.type.lower()}: only "
            "perspective and orthographic cameras are supported"
        )
    m = render_matrix(camera)
    width, height = size or render_size(scene)
    border = border_window(scene, (width, height))
    x0, x1, y0, y1 = (0, width, 0, height) if border is None else (*border["x"], *border["y"])
    top = height - y1  # the border's first row, counted from the top
    check_memory((top, height - y0), (x0, x1), stride, (width, height), cost)
    rows, cols = window_pixels(top, height - y0, stride), window_pixels(x0, x1, stride)
    if len(cols) == 0 or len(rows) == 0:
        what = "its render border holds" if border else "it renders"
        raise InputError(f"camera {camera.name!r}: {what} no pixels ({width} x {height})")
    near, far = float(camera.data.clip_start), float(camera.data.clip_end)
    if not 0 <= near < far:
        raise InputError(f"camera {camera.name!r} clips everything (start {near}, end {far})")
    full = None
    if border is not None and not border["crop"]:  # the render keeps the whole frame
        full = (len(range(0, height, stride)), len(range(0, width, stride)))
    grid = Grid(
        rows=len(rows),
        cols=len(cols),
        stride=stride,
        width=width,
        height=height,
        corners=view_frame(scene, camera, (width, height)),
        matrix=m,
        ortho=camera.data.type == "ORTHO",
        near=near,
        far=far,
        first=(rows.start, cols.start),
        full=full,
    )
    return grid_rays(grid)


def camera_source(scene: bpy.types.Scene, camera: bpy.types.Object, rays: Rays) -> dict:
    """What the report says of the camera the rays came from."""
    grid = rays.grid
    out = {
        "camera": camera.name,
        "projection": "orthographic" if grid.ortho else "perspective",
        "resolution": [grid.width, grid.height],
        "stride": grid.stride,
        "clip": [grid.near, grid.far],
        "border": border_window(scene, (grid.width, grid.height)),
    }
    scale = np.linalg.norm(matrix_array(camera.matrix_world)[:3, :3], axis=0)
    if np.abs(scale - 1).max() > 1e-6:
        out["object_scale_ignored"] = scale.tolist()  # as the render ignores it
    return out


def is_ray_source(obj: bpy.types.Object) -> bool:
    """An Empty marked as a ray source in its object properties (read even unregistered)."""
    if obj.type != "EMPTY":
        return False
    group = getattr(obj, SOURCE_GROUP, None)
    if group is not None and hasattr(group, SOURCE_FLAG):
        return bool(getattr(group, SOURCE_FLAG))
    stored = obj.get(SOURCE_GROUP)
    return bool(stored and stored.get(SOURCE_FLAG))


def empty_rays(scene: bpy.types.Scene, view_layer=None) -> Rays:
    """A ray from every visible ray-source Empty, along its local +Z."""
    view_layer = view_layer or scene.view_layers[0]
    sources = sorted(
        (o for o in scene.objects if is_ray_source(o) and o.visible_get(view_layer=view_layer)),
        key=lambda o: o.name,
    )
    if not sources:
        raise InputError(
            "no Empty is marked as a ray source (Object properties > Analytic Raycast)"
        )
    origins, directions = [], []
    for obj in sources:
        m = matrix_array(obj.matrix_world)
        d = m[:3, :3] @ [0.0, 0.0, 1.0]
        if not np.all(np.isfinite(m)) or not np.any(d):
            raise InputError(f"ray source {obj.name!r} has a degenerate transform")
        origins.append(m[:3, 3])
        directions.append(d)
    return make_rays(np.array(origins), np.array(directions))
