"""Camera rays: through pixel centres of the exact frame, orthographic or perspective."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

from addon.analytic.inputs import InputError
from addon.blender.camera import camera_rays, empty_rays


def add_camera(scene, kind, location=(1, -9, 2), rotation=(1.4, 0.1, 0.2)):
    data = bpy.data.cameras.new("Cam")
    data.type = kind
    data.ortho_scale = 6
    data.shift_x, data.shift_y = 0.07, -0.03
    data.sensor_fit = "VERTICAL"
    cam = bpy.data.objects.new("Cam", data)
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = location, rotation
    scene.camera = cam
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = 200, 120, 50
    r.pixel_aspect_x, r.pixel_aspect_y = 1.0, 1.3
    bpy.context.view_layer.update()
    return cam


@pytest.mark.parametrize("kind", ["ORTHO", "PERSP"])
@pytest.mark.parametrize("stride", [1, 7])
def test_rays_pass_through_pixel_centres(empty_scene, kind, stride):
    cam = add_camera(empty_scene, kind)
    rays = camera_rays(empty_scene, cam, stride)
    width, height = 100, 60  # 50 % of 200 x 120
    rows, cols = len(range(0, height, stride)), len(range(0, width, stride))
    assert rays.shape == (rows, cols) and len(rays) == rows * cols
    assert rays.parallel == (kind == "ORTHO")
    # Blender's own projection of a point along each ray lands on that pixel's centre
    # (shift, sensor fit and pixel aspect included), row 0 at the top.
    pts = rays.origins + 5.0 * rays.directions
    ndc = np.array([list(world_to_camera_view(empty_scene, cam, Vector(p)))[:2] for p in pts])
    j, i = np.divmod(np.arange(len(rays)), cols)
    expect = np.stack([(i * stride + 0.5) / width, 1 - (j * stride + 0.5) / height], axis=1)
    np.testing.assert_allclose(ndc, expect, atol=1e-6)
    m = np.array(cam.matrix_world)
    if kind == "ORTHO":
        u, v, w = rays.basis
        np.testing.assert_allclose(w, -m[:3, 2] / np.linalg.norm(m[:3, 2]), atol=1e-7)
        np.testing.assert_allclose(u, m[:3, 0], atol=1e-7)
        assert rays.t_max.shape == (1,)
    # The rays start on the near clip plane, clip_start along the view, and end on the far one.
    forward = -m[:3, 2] / np.linalg.norm(m[:3, 2])
    near, far = cam.data.clip_start, cam.data.clip_end
    depth = (rays.origins - m[:3, 3]) @ forward
    np.testing.assert_allclose(depth, near, rtol=1e-6)
    ends = (
        rays.origins
        + np.broadcast_to(rays.t_max_at(slice(None)), len(rays))[:, None] * rays.directions
    )
    np.testing.assert_allclose((ends - m[:3, 3]) @ forward, far, rtol=1e-6)
    if kind == "PERSP":  # on the lines from the camera's origin
        line = np.cross(rays.origins - m[:3, 3], rays.directions)
        assert np.abs(line).max() < 1e-12


def test_no_camera_or_a_huge_frame_is_refused(empty_scene):
    with pytest.raises(InputError, match="no camera"):
        camera_rays(empty_scene)
    cam = add_camera(empty_scene, "PERSP")
    with pytest.raises(InputError, match="use a stride of"):
        camera_rays(empty_scene, cam, size=(50_000, 50_000))


def test_empties_marked_as_sources_cast_along_local_z(empty_scene):
    import addon

    addon.register()
    try:
        for name, loc, marked in (("A", (0, 0, -3), True), ("B", (1, 2, 3), False)):
            bpy.ops.object.empty_add(location=loc, rotation=(0.5, 0, 0))
            bpy.context.object.name = name
            bpy.context.object.analytic_raycast.ray_source = marked
        rays = empty_rays(empty_scene)
        assert len(rays) == 1
        np.testing.assert_allclose(rays.origins[0], [0, 0, -3])
        np.testing.assert_allclose(rays.directions[0], [0, -np.sin(0.5), np.cos(0.5)], atol=1e-7)
    finally:
        addon.unregister()
