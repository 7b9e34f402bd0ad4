"""Blender's own render as the truth for camera rays: which pixels show any surface.

Workbench with flat light, one white colour, a transparent film and no anti-aliasing
renders every pixel whose view ray meets a face (within the clip range, inside the
render border) opaque, and every other pixel transparent. Nothing of the add-on is used
to make it, so it checks the camera rays independently.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import bpy
import numpy as np

from addon.blender.files import quiet

SETTINGS = {"engine": "BLENDER_WORKBENCH", "film_transparent": True, "resolution_percentage": 100}


def render_mask(scene: bpy.types.Scene, camera=None, percentage: int = 100) -> np.ndarray:
    """(rows, cols) bool, row 0 at the top: the pixels Blender's render covers, at this
    resolution percentage.

    With a render border the picture is the whole frame (the border's inside rendered)
    unless it is cropped to the border, as Blender writes it. The scene's settings are
    restored afterwards."""
    return render_pixels(scene, camera, percentage)[..., 3] > 0.5


def render_colours(scene: bpy.types.Scene, camera=None) -> np.ndarray:
    """(rows, cols, 4) RGBA, row 0 at the top: Blender's render with each surface in its
    material's viewport colour (an instance's, its mesh's), flat, unlit, without
    anti-aliasing, and no view transform."""
    view = scene.view_settings
    saved = view.view_transform, view.look
    try:
        view.view_transform = "Standard"
        return render_pixels(scene, camera, 100, "MATERIAL")
    finally:
        view.view_transform, view.look = saved


def render_pixels(
    scene: bpy.types.Scene, camera=None, percentage: int = 100, colour: str = "SINGLE"
) -> np.ndarray:
    """(rows, cols, 4) RGBA of a flat Workbench render, row 0 at the top."""
    r, display = scene.render, scene.display
    shading = display.shading
    saved = {k: getattr(r, k) for k in SETTINGS} | {"camera": scene.camera}
    saved_shading = (shading.light, shading.color_type, tuple(shading.single_color))
    saved_aa, saved_format = display.render_aa, (r.image_settings.file_format, r.filepath)
    try:
        for key, value in (SETTINGS | {"resolution_percentage": percentage}).items():
            setattr(r, key, value)
        display.render_aa = "OFF"
        shading.light, shading.color_type, shading.single_color = "FLAT", colour, (1, 1, 1)
        if camera is not None:
            scene.camera = camera
        with tempfile.TemporaryDirectory() as tmp:
            path = str(Path(tmp) / "mask.png")
            r.image_settings.file_format, r.filepath = "PNG", path
            r.image_settings.color_mode = "RGBA"
            with quiet():
                bpy.ops.render.render(write_still=True, scene=scene.name)
            img = bpy.data.images.load(path, check_existing=False)
            try:
                w, h = img.size
                px = np.empty(w * h * 4, np.float32)
                img.pixels.foreach_get(px)
            finally:
                bpy.data.images.remove(img)
        return px.reshape(h, w, 4)[::-1]
    finally:
        for key in SETTINGS:
            setattr(r, key, saved[key])
        scene.camera = saved["camera"]
        shading.light, shading.color_type, shading.single_color = saved_shading
        display.render_aa = saved_aa
        r.image_settings.file_format, r.filepath = saved_format


def silhouette(mask: np.ndarray) -> np.ndarray:
    """Pixels of a mask next to a pixel of the other value (8-neighbourhood): where a
    tessellated mesh and its exact surface may honestly differ by a pixel."""
    padded = np.pad(mask, 1, mode="edge")
    edge = np.zeros(mask.shape, bool)
    h, w = mask.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            edge |= padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] != mask
    return edge


def mismatch(ours: np.ndarray, render: np.ndarray) -> tuple[int, int]:
    """(pixels that differ, of which not on a silhouette of either mask)."""
    assert ours.shape == render.shape, (ours.shape, render.shape)
    differ = ours != render
    honest = silhouette(ours) | silhouette(render)
    return int(differ.sum()), int((differ & ~honest).sum())
