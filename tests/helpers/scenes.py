"""Scenes built in Blender the way artists build them, with the parameters known."""

from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

from addon.blender.files import quiet, save_copy

# Blender's Add > Mesh menu: what each makes, and the kind it is under any transform.
ADD_MESH = {
    "uv_sphere": (
        lambda: bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24),
        "ellipsoid",
    ),
    "ico_sphere": (lambda: bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3), "ellipsoid"),
    "cylinder": (lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=48), "cylinder"),
    "open_tube": (
        lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=32, end_fill_type="NOTHING"),
        "cylinder",
    ),
    "cone": (lambda: bpy.ops.mesh.primitive_cone_add(vertices=48), "cone"),
    "truncated_cone": (
        lambda: bpy.ops.mesh.primitive_cone_add(
            vertices=40, radius1=1, radius2=0.5, end_fill_type="TRIFAN"
        ),
        "cone",
    ),
    "open_cone": (
        lambda: bpy.ops.mesh.primitive_cone_add(vertices=32, end_fill_type="NOTHING"),
        "cone",
    ),
    "cube": (lambda: bpy.ops.mesh.primitive_cube_add(), "box"),
    "plane": (lambda: bpy.ops.mesh.primitive_plane_add(), "plane"),
    "grid": (lambda: bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=3), "plane"),
    "circle": (lambda: bpy.ops.mesh.primitive_circle_add(vertices=48, fill_type="NGON"), "disc"),
    "fan_circle": (
        lambda: bpy.ops.mesh.primitive_circle_add(vertices=32, fill_type="TRIFAN"),
        "disc",
    ),
}


def add_mesh_scene(rng, spacing: float = 3.2) -> dict[str, str]:
    """Every Add > Mesh primitive on a grid, each under a random non-uniform scale and
    rotation; returns object name -> the kind it should be read as."""
    expect = {}
    for i, (name, (add, kind)) in enumerate(ADD_MESH.items()):
        add()
        obj = bpy.context.object
        obj.name = name
        obj.location = (((i % 4) - 1.5) * spacing, (i // 4 - 1) * spacing, 0)
        obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
        obj.scale = rng.uniform(0.5, 1.4, 3).tolist()
        expect[name] = kind
    bpy.context.view_layer.update()
    return expect


def look_at(scene, eye, target=(0, 0, 0), kind="PERSP", size=(160, 120), scale=12.0):
    """A camera at ``eye`` looking at ``target``, made the scene's, at ``size`` pixels."""
    data = bpy.data.cameras.new("Camera")
    data.type, data.ortho_scale = kind, scale
    cam = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(cam)
    cam.location = eye
    cam.rotation_euler = (Vector(target) - Vector(eye)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = size
    bpy.context.view_layer.update()
    return cam


def make_scene(path: Path, camera_kind: str, seed: int, flipped: bool = False) -> Path:
    rng = np.random.default_rng(seed)
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    adders = (
        bpy.ops.mesh.primitive_uv_sphere_add,
        bpy.ops.mesh.primitive_cube_add,
        bpy.ops.mesh.primitive_cylinder_add,
    )
    for i in range(6):
        adders[i % 3](
            location=rng.uniform(-3, 3, 3).tolist(), rotation=rng.uniform(-1, 1, 3).tolist()
        )
    if flipped:
        import bmesh

        bpy.ops.mesh.primitive_uv_sphere_add(location=(0, -4, 0), radius=0.8)
        bm = bmesh.new()
        bm.from_mesh(bpy.context.object.data)
        for face in bm.faces:
            face.normal_flip()
        bm.to_mesh(bpy.context.object.data)
    data = bpy.data.cameras.new("Cam")
    data.type, data.ortho_scale = camera_kind, 10
    cam = bpy.data.objects.new("Cam", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0, -15, 0), (np.pi / 2, 0, 0)
    bpy.context.scene.camera = cam
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 72, 48
    save_copy(path)
    return path


def without_timings(report: dict) -> dict:
    return {k: v for k, v in report.items() if k != "timings_s"}


def mixed_scene(path: Path, seed: int = 7, size=(320, 180)) -> Path:
    """24 primitives (every Add > Mesh kind twice) on a 6 x 4 grid under random rotations
    and scales, seen by a perspective camera at ``size``; saved to ``path``."""
    rng = np.random.default_rng(seed)
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    kinds = list(ADD_MESH.items()) * 2
    for i, (name, (add, _)) in enumerate(kinds):
        add()
        obj = bpy.context.object
        obj.name = f"{name}.{i // len(ADD_MESH)}"
        obj.location = (((i % 6) - 2.5) * 2.6, (i // 6 - 1.5) * 2.6, 0)
        obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
        obj.scale = rng.uniform(0.6, 1.2, 3).tolist()
    cam = look_at(bpy.context.scene, (0, -15, 11), (0, -0.5, 0), size=size)
    cam.data.lens = 36
    save_copy(path)
    return path
