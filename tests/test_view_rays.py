"""Rays from the view you are looking through. Headless there is no 3D viewport, so the view
path gets what a region would give it: a region_3d's view_matrix and window_matrix and the
region's size. Set up as Blender's "view through camera" (the camera's inverse world
matrix, its projection for the region's size), it gives the camera path's rays."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from mathutils import Matrix

import addon
from addon.analytic.view_grid import view_grid, view_rays
from addon.blender.camera import camera_rays
from addon.blender.convert import matrix_array


def camera(scene, kind: str, size=(64, 48)):
    data = bpy.data.cameras.new("Cam")
    data.type, data.ortho_scale, data.lens = kind, 6.0, 35
    data.shift_x, data.shift_y, data.clip_start, data.clip_end = 0.1, -0.05, 0.5, 40.0
    data.sensor_fit = "VERTICAL"
    cam = bpy.data.objects.new("Cam", data)
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (1.0, -8.0, 2.0), (1.3, 0.1, 0.2)
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = size
    bpy.context.view_layer.update()
    return cam


def through_camera(cam, size):
    """What a region looking through the camera gives (Blender keeps them in float32)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    window = cam.calc_matrix_camera(depsgraph, x=size[0], y=size[1])
    return matrix_array(cam.matrix_world.inverted()), matrix_array(window)


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
@pytest.mark.parametrize("stride", [1, 5])
def test_a_view_through_the_camera_gives_the_camera_rays(empty_scene, kind, stride):
    size = (64, 48)
    cam = camera(empty_scene, kind, size)
    want = camera_rays(empty_scene, cam, stride)
    view, window = through_camera(cam, size)
    got = view_rays(view, window, size, stride)
    assert got.shape == want.shape and got.parallel == want.parallel
    # Equal to the single precision of the matrices a region holds.
    np.testing.assert_allclose(got.origins, want.origins, atol=2e-6 * 8)
    np.testing.assert_allclose(got.directions, want.directions, atol=1e-6)
    np.testing.assert_allclose(
        got.t_max_at(np.arange(len(got))), want.t_max_at(np.arange(len(want))), rtol=1e-5
    )
    grid = view_grid(view, window, size, stride)
    assert (grid.near, grid.far) == pytest.approx((0.5, 40.0), rel=1e-5)
    assert grid.ortho == (kind == "ORTHO")


def test_a_free_view_casts_what_it_shows(empty_scene):
    """A perspective view of its own (not a camera's): its rays pass through the pixels the
    projection puts them at, from its clip start to its clip end."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1)
    eye = Matrix.Translation((0.0, -6.0, 1.0)) @ Matrix.Rotation(np.radians(80), 4, "X")
    view = matrix_array(eye.inverted())
    w, h = 80, 60
    window = perspective(0.1, 100.0, w, h)
    rays = view_rays(view, window, (w, h), 4)
    assert rays.shape == (15, 20)
    # Each ray's far end projects back onto its pixel centre.
    end = rays.origins + rays.t_max_at(np.arange(len(rays)))[:, None] * rays.directions
    clip = np.c_[end, np.ones(len(end))] @ (window @ view).T
    ndc = clip[:, :2] / clip[:, 3:]
    pixel = rays.grid_pixel(np.arange(len(rays)))  # [row, col], row 0 at the top
    np.testing.assert_allclose((ndc[:, 0] + 1) / 2 * w, pixel[:, 1] + 0.5, atol=1e-5)
    np.testing.assert_allclose((1 - ndc[:, 1]) / 2 * h, pixel[:, 0] + 0.5, atol=1e-5)
    np.testing.assert_allclose(clip[:, 2] / clip[:, 3], 1.0, atol=1e-9)  # on the far plane
    start = np.c_[rays.origins, np.ones(len(end))] @ (window @ view).T
    np.testing.assert_allclose(start[:, 2] / start[:, 3], -1.0, atol=1e-9)  # the near one
    with pytest.raises(ValueError, match="clips everything"):
        view_rays(view, perspective(5.0, 1.0, w, h), (w, h))
    with pytest.raises(ValueError, match="singular"):
        view_rays(view, np.zeros((4, 4)), (w, h))


def perspective(near: float, far: float, w: int, h: int) -> np.ndarray:
    """A perspective projection of 50 degrees vertical field, as a region's window_matrix."""
    f = 1 / np.tan(np.radians(25))
    return np.array(
        [
            [f * h / w, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, -1, 0],
        ]
    )


def test_cast_from_view_casts_through_the_3d_viewport(empty_scene):
    """Headless Blender keeps its default layout's 3D viewport (a region and its region_3d,
    not drawn): Cast from View casts through that region's matrices at the stride. With no
    3D viewport on the screen, Cast says why it cannot."""
    from addon.blender.ui import state

    addon.register()
    try:
        settings = empty_scene.analytic_raycast
        items = [i.identifier for i in settings.bl_rna.properties["ray_source"].enum_items]
        assert items == ["CAMERA", "VIEW", "AUTO", "FILE", "EMPTIES"]
        settings.ray_source, settings.stride = "VIEW", 16
        bpy.ops.mesh.primitive_uv_sphere_add(radius=3)
        area = next(a for a in bpy.context.screen.areas if a.type == "VIEW_3D")
        region = next(r for r in area.regions if r.type == "WINDOW")
        r3d = area.spaces.active.region_3d
        assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
        rays = state.get(settings.run_id).analysis.trace.rays
        want = view_rays(
            matrix_array(r3d.view_matrix),
            matrix_array(r3d.window_matrix),
            (region.width, region.height),
            16,
        )
        assert rays.shape == want.shape == (-(-region.height // 16), -(-region.width // 16))
        np.testing.assert_array_equal(rays.origins, want.origins)
        assert state.get(settings.run_id).summary["hits"] > 0
        area.type = "OUTLINER"  # no 3D viewport left
        assert bpy.ops.analytic_raycast.cast.poll() is False
        with pytest.raises(RuntimeError, match="No 3D viewport to look through"):
            bpy.ops.analytic_raycast.cast()
    finally:
        addon.unregister()
