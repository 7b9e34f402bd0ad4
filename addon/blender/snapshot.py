"""A picture: the scene rendered from a camera (Workbench), the overlays drawn on top by the
viewport's own gpu code, and the heat legend. Where gpu drawing is refused, the baked
overlay objects are rendered instead, and the result says so. The camera is the scene's,
or one of ours for the moment: ``--camera auto``'s view, or a side view framing the scene."""

from __future__ import annotations

import tempfile
from contextlib import contextmanager
from pathlib import Path

import bpy
import numpy as np

from ..outputs.legend import draw_legend
from ..outputs.overlays import DEFAULT_CATEGORIES, Overlay, screen_scale
from ..outputs.png import write_png
from .auto_view import frame_points, visible_corners
from .camera import render_size
from .convert import matrix_array
from .files import quiet
from .ui.draw import draw_offscreen, make_batches

# What a snapshot render changes for a moment, and restores.
RENDER_SETTINGS = (
    "engine",
    "resolution_x",
    "resolution_y",
    "resolution_percentage",
    "filepath",
    "film_transparent",
    "use_border",
)


@contextmanager
def render_settings(scene: bpy.types.Scene, camera, size: tuple[int, int], path: str):
    """Workbench at ``size`` from ``camera`` for one render, the scene's own settings restored."""
    r = scene.render
    saved = [getattr(r, k) for k in RENDER_SETTINGS]
    saved_format, saved_camera = r.image_settings.file_format, scene.camera
    try:
        values = ("BLENDER_WORKBENCH", *size, 100, path, False, False)  # the whole frame
        for key, value in zip(RENDER_SETTINGS, values, strict=True):
            setattr(r, key, value)
        r.image_settings.file_format, scene.camera = "PNG", camera
        yield
    finally:
        for key, value in zip(RENDER_SETTINGS, saved, strict=True):
            setattr(r, key, value)
        r.image_settings.file_format, scene.camera = saved_format, saved_camera


def read_png(path: str | Path) -> np.ndarray:
    """(h, w, 4) float RGBA, row 0 at the bottom (Blender's image order)."""
    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(h, w, 4)
    finally:
        bpy.data.images.remove(img)


def render(scene: bpy.types.Scene, camera, size: tuple[int, int]) -> np.ndarray:
    """A Workbench render of the scene from ``camera``, as an RGBA array."""
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "render.png")
        with render_settings(scene, camera, size, path), quiet():
            bpy.ops.render.render(write_still=True, scene=scene.name)
        return read_png(path)


def camera_matrices(scene, camera, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """View and projection matrices of the camera for a frame of ``size`` pixels."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    projection = camera.calc_matrix_camera(depsgraph, x=size[0], y=size[1])
    view = np.linalg.inv(matrix_array(camera.matrix_world))
    return view, matrix_array(projection)


def snapshot(
    scene: bpy.types.Scene,
    overlay: Overlay,
    path: str | Path,
    camera=None,
    size: tuple[int, int] | None = None,
    line_width: float = 2.0,
    categories=DEFAULT_CATEGORIES,
    normal_colors: str = "heat",
) -> dict:
    """Write ``path`` (PNG): the scene from ``camera`` with the overlays the categories show
    and the heat legend. Returns how it was made: {"size", "overlays": "gpu" | "baked
    (why)", "legend": {measure: {"min", "max", "units", "at": [row, col0, col1] of its
    ramp, row 0 at the top}} for the heat shown}."""
    camera = camera or scene.camera
    size = size or render_size(scene)
    base = render(scene, camera, size)  # also makes gpu drawing available in background
    view, projection = camera_matrices(scene, camera, size)
    try:
        batches = make_batches(overlay, categories, normal_colors)
        lines = draw_offscreen(batches, view, projection, size, line_width)
        alpha = lines[..., 3:4]
        picture = base * (1 - alpha) + lines * alpha
        how = "gpu"
    except (SystemError, RuntimeError, ValueError) as err:  # gpu drawing refused
        thicker = screen_scale(overlay, categories, view, projection, size[0])
        picture = render_baked(scene, overlay, camera, size, categories, normal_colors, thicker)
        how = f"baked (gpu drawing failed: {err})"
    picture = picture[::-1].copy()  # rows top first, as the picture is seen
    picture[..., 3] = 1.0
    legend = overlay.shown_legend(categories, normal_colors)
    where = draw_legend(picture, legend) or {}
    write_png(path, picture)
    legend = {m: {**s, "at": where[m]} for m, s in legend.items() if s is not None}
    return {"size": list(size), "overlays": how, "legend": legend}


def render_baked(
    scene: bpy.types.Scene,
    overlay: Overlay,
    camera: bpy.types.Object,
    size: tuple[int, int],
    categories,
    normal_colors: str,
    scale: float = 1.0,
) -> np.ndarray:
    """The scene rendered with the overlays baked in for the moment (their tubes and dots
    ``scale`` times as thick), then cleared (with any the scene had baked before:
    validate's copy of a file is never saved over it)."""
    from .bake import bake, clear_all

    bake(scene, overlay, categories, normal_colors, scale)
    try:
        return render(scene, camera, size)
    finally:
        clear_all(scene)


@contextmanager
def temporary_camera(
    scene: bpy.types.Scene, matrix: np.ndarray, ortho_scale: float, clip: tuple[float, float]
):
    """An orthographic camera of ours in the scene for one render, removed afterwards."""
    from mathutils import Matrix

    from .tags import TAG

    data = bpy.data.cameras.new("Analytic Raycast View")
    data.type, data.ortho_scale = "ORTHO", float(ortho_scale)
    data.clip_start, data.clip_end = float(clip[0]), float(clip[1])
    cam = bpy.data.objects.new("Analytic Raycast View", data)
    cam[TAG] = "camera"
    data[TAG] = "camera"
    scene.collection.objects.link(cam)
    cam.matrix_world = Matrix(np.asarray(matrix).tolist())
    try:
        bpy.context.view_layer.update()
        yield cam
    finally:
        bpy.data.objects.remove(cam)
        bpy.data.cameras.remove(data)


def side_view(scene: bpy.types.Scene, direction: np.ndarray, size: tuple[int, int]) -> dict:
    """An orthographic view from the side of ``direction`` (the rays' way: turned a right
    angle about the world's up, or about x for rays straight up or down), framing every
    visible object as ``--camera auto`` frames them: its matrix, ortho_scale and clip."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    side = np.array([-d[1], d[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:  # looking straight down or up: look along y instead
        side, up = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    z = -side / np.linalg.norm(side)  # a camera looks along its -Z
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    rotation = np.stack([x, np.cross(z, x), z], axis=1)
    frame = frame_points(visible_corners(scene, bpy.context.view_layer), rotation, size)
    return {"matrix": frame["matrix"], "ortho_scale": frame["ortho_scale"], "clip": frame["clip"]}
