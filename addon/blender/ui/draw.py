"""Drawing the overlays with the gpu module: the viewport's draw handler and offscreen frames.

The same batches serve both. Nothing here runs at register time; in background mode
only the snapshot draws, after a render has made the GPU context available.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...outputs.overlays import CATEGORY_NAMES, SCREEN_POINT, SCREEN_WIDTH, Overlay


@dataclass
class Batch:
    batch: object  # gpu.types.GPUBatch
    points: bool  # points (markers) or lines
    size: float  # line width or point size, per unit of the base width


def make_batches(overlay: Overlay, categories, normal_colors: str = "heat") -> list[Batch]:
    """The marks the categories show: a thick-line batch per layer (POLYLINE_FLAT_COLOR),
    a point batch per kind of marker (POINT_FLAT_COLOR), a colour per mark."""
    import gpu
    from gpu_extras.batch import batch_for_shader

    lines_shader = gpu.shader.from_builtin("POLYLINE_FLAT_COLOR")
    points_shader = point_shader()
    out = []
    for kind, marks in overlay.select(categories).items():
        if not len(marks):
            continue
        color = overlay.colors(kind, marks, normal_colors).astype(np.float32)
        if kind != "Markers":
            pos = np.empty((2 * len(marks), 3), np.float32)
            pos[0::2], pos[1::2] = marks.start, marks.end
            data = {"pos": pos, "color": np.repeat(color, 2, axis=0)}
            out.append(
                Batch(batch_for_shader(lines_shader, "LINES", data), False, SCREEN_WIDTH[kind])
            )
            continue
        names = CATEGORY_NAMES[kind]
        for style in np.unique(marks.category):  # heat first, disagreements on top
            sel = marks.category == style
            data = {"pos": marks.at[sel].astype(np.float32), "color": color[sel]}
            out.insert(
                0 if names[style] == "heat" else len(out),
                Batch(
                    batch_for_shader(points_shader, "POINTS", data),
                    True,
                    SCREEN_POINT[names[style]],
                ),
            )
    return out


def point_shader() -> object:
    """Points of a colour each: POINT_FLAT_COLOR where Blender has it (5.0 does, 4.2 not),
    FLAT_COLOR drawing points before."""
    import gpu

    try:
        return gpu.shader.from_builtin("POINT_FLAT_COLOR")
    except ValueError:
        return gpu.shader.from_builtin("FLAT_COLOR")


def draw_batches(
    batches: list[Batch], viewport: tuple[int, int], line_width: float, depth: bool
) -> None:
    """Draw in the current GPU context with its current view and projection matrices."""
    import gpu

    lines = gpu.shader.from_builtin("POLYLINE_FLAT_COLOR")
    points = point_shader()
    gpu.state.blend_set("ALPHA")
    gpu.state.depth_test_set("LESS_EQUAL" if depth else "NONE")
    for b in batches:
        if b.points:
            size = max(1.0, b.size * line_width)
            gpu.state.point_size_set(size)
            points.bind()
            try:
                points.uniform_float("size", size)  # the point shader's own, where it has one
            except ValueError:
                pass
            b.batch.draw(points)
        else:
            lines.bind()
            lines.uniform_float("viewportSize", viewport)
            lines.uniform_float("lineWidth", max(1.0, b.size * line_width))
            b.batch.draw(lines)
    gpu.state.point_size_set(1.0)
    gpu.state.depth_test_set("NONE")
    gpu.state.blend_set("NONE")


def draw_offscreen(
    batches: list[Batch],
    view: np.ndarray,
    projection: np.ndarray,
    size: tuple[int, int],
    width: float,
) -> np.ndarray:
    """(h, w, 4) float RGBA of the batches drawn over transparency, row 0 at the bottom."""
    import gpu
    from mathutils import Matrix

    w, h = size
    offscreen = gpu.types.GPUOffScreen(w, h)
    try:
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
            with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                gpu.matrix.load_matrix(Matrix(view.tolist()))
                gpu.matrix.load_projection_matrix(Matrix(projection.tolist()))
                draw_batches(batches, (w, h), width, depth=False)
            pixels = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        pixels.dimensions = w * h * 4
        return np.array(pixels, dtype=np.float32).reshape(h, w, 4)
    finally:
        offscreen.free()


def viewport_callback() -> None:
    """The SpaceView3D draw handler: the current scene's last run, as its settings ask."""
    import bpy

    from . import state
    from .props import shown_categories

    context = bpy.context
    scene, region = context.scene, context.region
    settings = getattr(scene, "analytic_raycast", None)
    if settings is None or region is None:
        return
    run = state.get(settings.run_id)
    if run is None:
        return
    categories = shown_categories(settings)
    key = (categories, settings.color_mode, round(settings.normal_length, 12))
    batches = run.batches.get(key)
    if batches is None:
        overlay = state.overlay(run, settings.normal_length)
        batches = run.batches[key] = make_batches(overlay, categories, settings.color_mode.lower())
    draw_batches(batches, (region.width, region.height), settings.line_width, depth=True)
