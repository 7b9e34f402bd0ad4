"""Camera rays against Blender's own render of the same camera: the truth the tool did not
compute. `validate --images` writes hit_mask.png; Workbench renders the same scene with
flat white surfaces on a transparent film; the two agree up to silhouette pixels."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest
from helpers.scenes import look_at
from helpers.workbench import mismatch, render_mask
from mathutils import Euler, Matrix

from addon.blender.files import open_blend, quiet, save_copy
from addon.blender.snapshot import read_png
from addon.cli import main

SIZE = (96, 64)


def primitives_scene(kind: str) -> bpy.types.Object:
    """A sphere, a cube and a cylinder in a new file, and a camera looking at them."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1)
    bpy.ops.mesh.primitive_cube_add(size=1, location=(2, 0.5, 0.3), rotation=(0.3, 0.2, 0.4))
    bpy.ops.mesh.primitive_cylinder_add(vertices=64, radius=0.5, depth=3, location=(-2, 1, 0))
    data = bpy.data.cameras.new("Cam")
    data.type, data.ortho_scale = kind, 7
    cam = bpy.data.objects.new("Cam", data)
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.5, -8, 1), (np.radians(85), 0, 0.05)
    scene.camera = cam
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = *SIZE, 100
    return cam


def rig(cam, scale, rotation=(0, 0, 0)) -> None:
    """Parent the camera to an empty of this scale, keeping (or shearing) its view."""
    scene = bpy.context.scene
    parent = bpy.data.objects.new("Rig", None)
    scene.collection.objects.link(parent)
    parent.scale, parent.rotation_euler = scale, rotation
    bpy.context.view_layer.update()
    view = Matrix.Translation((0.5, -8, 1)) @ Euler((np.radians(85), 0, 0.05)).to_matrix().to_4x4()
    cam.parent = parent
    cam.matrix_basis = parent.matrix_world.inverted() @ view
    if rotation != (0, 0, 0):  # turned inside an unevenly scaled parent: a sheared view
        cam.rotation_euler.x += 0.2


def setup(case: str) -> None:
    kind, what = case.split(" ", 1)
    cam = primitives_scene(kind)
    r = bpy.context.scene.render
    if what == "scaled 2 1 1":
        cam.scale = (2, 1, 1)
    elif what == "scaled 0.5":
        cam.scale = (0.5, 0.5, 0.5)
    elif what == "under a 0.01 rig":
        rig(cam, (0.01, 0.01, 0.01))
    elif what == "sheared by its rig":
        rig(cam, (1, 2, 0.5), (0.3, 0.2, 0.1))
    elif what == "clip start cuts":
        cam.data.clip_start = 8.3  # through the sphere; a box wholly before it vanishes
        bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0.6, -7, 1))
    elif what == "clip end cuts":
        cam.data.clip_end = 8.2
    elif what == "border":
        r.use_border = True
        r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.13, 0.71, 0.21, 0.83
    elif what == "border cropped":
        r.use_border = r.use_crop_to_border = True
        r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = 0.13, 0.71, 0.21, 0.83
    else:
        assert what == "plain"


CASES = [
    f"{kind} {what}"
    for kind in ("PERSP", "ORTHO")
    for what in (
        "plain",
        "scaled 2 1 1",
        "scaled 0.5",
        "under a 0.01 rig",
        "sheared by its rig",
        "clip start cuts",
        "clip end cuts",
        "border",
        "border cropped",
    )
]


@pytest.mark.parametrize("case", CASES)
def test_hit_mask_is_blenders_render(tmp_path, case):
    setup(case)
    path = tmp_path / "scene.blend"
    save_copy(path)
    report = tmp_path / "report.json"
    code = main(
        [
            "validate",
            str(path),
            "--images",
            str(tmp_path / "maps"),
            "--report",
            str(report),
            "--quiet",
        ]
    )
    assert code == 0
    result = json.loads(report.read_text())
    ours = read_png(tmp_path / "maps" / "scene" / "hit_mask.png")[::-1, :, 0] > 0.5
    open_blend(path)  # the file as saved: the render sees exactly what validate read
    truth = render_mask(bpy.context.scene)
    differ, off_silhouette = mismatch(ours, truth)
    assert truth.sum() > 20 and off_silhouette == 0 and differ <= 0.01 * truth.size, (
        case,
        int(truth.sum()),
        int(ours.sum()),
        differ,
        off_silhouette,
    )
    assert result["summary"]["hits"] == ours.sum()
    assert not [w for w in result["warnings"] if w.startswith("viewport and render differ")]
    data = bpy.data.cameras[0]
    assert result["source"]["camera"]["clip"] == [data.clip_start, data.clip_end]


def test_a_resolution_percentage_casts_the_frame_blender_renders(tmp_path):
    """159 x 100 at 10 % renders 15 x 10 pixels, a frame of 3:2 (Blender takes its aspect
    from the whole pixels it renders), not 159:100 (Camera.view_frame's). A plane's top
    edge lies between the top row's rays of the two frames: the render shows that row
    empty, the rows below it covered, and so must the rays."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = 159, 100, 10
    data = bpy.data.cameras.new("Cam")  # lens 50 mm, sensor 36 mm fitted to the width
    cam = bpy.data.objects.new("Cam", data)
    scene.collection.objects.link(cam)
    cam.rotation_euler = (np.radians(90), 0, 0)  # at the origin, looking along +y
    scene.camera = cam
    # The top row's centre, 10 ahead: a half height of 0.36 / aspect at unit distance.
    half = data.sensor_width / 2 / data.lens
    rendered, unscaled = (10 * half / aspect * (1 - 1 / 10) for aspect in (15 / 10, 159 / 100))
    edge = (rendered + unscaled) / 2
    bpy.ops.mesh.primitive_plane_add(
        size=1, location=(0, 10, (edge - 20) / 2), rotation=(np.radians(90), 0, 0)
    )
    bpy.context.object.scale = (40, edge + 20, 1)
    path = tmp_path / "scene.blend"
    save_copy(path)
    truth = render_mask(scene, percentage=10)
    assert truth.shape == (10, 15) and not truth[0].any() and truth[1:].all()
    report = tmp_path / "report.json"
    assert main(["validate", str(path), "--report", str(report), "--quiet"]) == 0
    rays = json.loads(report.read_text())["rays"]
    ours = np.zeros((10, 15), bool)
    for ray in rays:
        ours[tuple(ray["pixel"])] = bool(ray["hits"])
    assert len(rays) == 150 and np.array_equal(ours, truth), ours.sum(axis=1)


def test_the_cases_change_the_render(tmp_path):
    """Each camera case above differs from the plain view, so the test could fail."""
    counts = {}
    for case in (
        "PERSP plain",
        "PERSP clip start cuts",
        "PERSP clip end cuts",
        "ORTHO plain",
        "ORTHO scaled 0.5",
        "ORTHO sheared by its rig",
    ):
        setup(case)
        counts[case] = int(render_mask(bpy.context.scene).sum())
    assert counts["PERSP clip end cuts"] < 0.8 * counts["PERSP plain"]
    assert counts["PERSP clip start cuts"] != counts["PERSP plain"]
    assert counts["ORTHO sheared by its rig"] < 0.5 * counts["ORTHO plain"]


def test_a_zero_scale_camera_is_refused(tmp_path, capsys):
    cam = primitives_scene("PERSP")
    cam.scale = (1, 0, 1)
    path = tmp_path / "scene.blend"
    save_copy(path)
    code = main(["validate", str(path), "--report", str(tmp_path / "r.json"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "zero scale" in err[0], err
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize(
    "fractions", [(0.2, 0.85, 0.1, 0.7), (0.7, 0.9, 0.0, 1.0), (0.13, 0.71, 0.21, 0.83)]
)
def test_the_border_covers_the_pixels_blender_renders(fractions):
    """The border's pixels, rounded as Blender rounds them (0.7 of 90 rows is 63 in its
    single precision, 62 in double): a plane filling the frame renders exactly there."""
    from addon.blender.camera import border_window

    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=100)
    data = bpy.data.cameras.new("Cam")
    data.type, data.ortho_scale = "ORTHO", 10
    cam = bpy.data.objects.new("Cam", data)
    scene.collection.objects.link(cam)
    cam.location = (0, 0, 10)
    scene.camera = cam
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = 160, 90, 100
    r.use_border = True
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = fractions
    window = border_window(scene, (160, 90))
    rows, cols = np.nonzero(render_mask(scene)[::-1])  # row 0 at the bottom, as Blender counts
    assert window["x"] == [cols.min(), cols.max() + 1]
    assert window["y"] == [rows.min(), rows.max() + 1]
    r.use_crop_to_border = True
    x0, x1 = window["x"]
    y0, y1 = window["y"]
    assert render_mask(scene).shape == (y1 - y0, x1 - x0)


def test_what_the_render_sees_otherwise_is_said(tmp_path, capsys):
    """Objects the render evaluates or shows otherwise than the viewport (which the check,
    like Scene.ray_cast, follows) get a warning each, in the report and on stderr; and
    the render does differ there, so the warning is due."""
    primitives_scene("PERSP")
    objects = bpy.context.scene.objects
    cube = next(o for o in objects if o.name.startswith("Cube"))
    sub = cube.modifiers.new("Smooth", "SUBSURF")
    sub.levels, sub.render_levels = 0, 3
    sphere = next(o for o in objects if o.name.startswith("Sphere"))
    sphere.hide_render = True
    tube = next(o for o in objects if o.name.startswith("Cylinder"))
    tube.hide_set(True)  # the eye: the viewport only, a render shows it
    bpy.ops.mesh.primitive_circle_add(vertices=3, radius=1.5, location=(0, 0, 0))
    ring = bpy.context.object
    bpy.ops.mesh.primitive_ico_sphere_add(radius=0.2, location=(0, 0, 0))
    bpy.context.object.parent = ring
    ring.instance_type = "VERTS"
    cube, sphere, ring, tube = cube.name, sphere.name, ring.name, tube.name  # opened anew
    path = tmp_path / "scene.blend"
    save_copy(path)
    code = main(
        [
            "validate",
            str(path),
            "--images",
            str(tmp_path / "maps"),
            "--report",
            str(tmp_path / "r.json"),
            "--quiet",
        ]
    )
    assert code == 0
    said = [
        w
        for w in json.loads((tmp_path / "r.json").read_text())["warnings"]
        if w.startswith("viewport and render differ:")
    ]
    assert len(said) == 3, said
    assert any(cube in w and "levels 0 in the viewport, 3 in renders" in w for w in said)
    assert any(sphere in w and "hidden in renders" in w for w in said)
    assert any(tube in w and "renders but is hidden in the viewport" in w for w in said)
    assert len([x for x in capsys.readouterr().err.splitlines() if "render differ" in x]) == 3
    # The ring's instances are checked by both engines; its child at its own place, which
    # renders only as the instances, is not checked at all.
    report = json.loads((tmp_path / "r.json").read_text())
    child = next(o for o in report["objects"] if o["name"].startswith("Icosphere"))
    assert child["params"] is None and "not rendered at its own place" in child["reason"]
    assert [g["count"] for g in report["instances"]] == [3]
    ours = read_png(tmp_path / "maps" / "scene" / "hit_mask.png")[::-1, :, 0] > 0.5
    open_blend(path)
    _, off_silhouette = mismatch(ours, render_mask(bpy.context.scene))
    assert off_silhouette > 0  # the render does see it otherwise


def test_an_instancer_hidden_in_renders_is_not_checked_nor_its_child_at_its_place(tmp_path):
    """A plane instancing its child sphere on its vertices, itself hidden in renders (Show
    Instancer off): the render shows neither the plane nor the child at its own place,
    and neither is checked (each says why); its instances are, and the hit mask is the
    render's there."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_plane_add(size=6, rotation=(np.radians(90), 0, 0))
    plane = bpy.context.object
    plane.instance_type = "VERTS"
    plane.show_instancer_for_render = plane.show_instancer_for_viewport = False
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1, location=(0, -0.5, 0))
    child = bpy.context.object
    child.parent = plane
    look_at(scene, (0, -20, 0), kind="ORTHO", size=(96, 54), scale=14)
    names = plane.name, child.name
    path = tmp_path / "scene.blend"
    save_copy(path)
    for engine in ("ray_cast", "bvh"):
        report = tmp_path / f"{engine}.json"
        maps = tmp_path / engine
        args = ["validate", str(path), "--compare", engine, "--images", str(maps)]
        assert main([*args, "--report", str(report), "--quiet"]) == 0
        data = json.loads(report.read_text())
        reasons = {o["name"]: o["reason"] for o in data["objects"]}
        assert "not rendered" in reasons[names[0]], reasons
        assert "not rendered at its own place" in reasons[names[1]], reasons
        assert data["instances"][0]["count"] == 4 and data["summary"]["coverage"]["share"] == 1
        ours = read_png(maps / "scene" / "hit_mask.png")[::-1, :, 0] > 0.5
        open_blend(path)
        truth = render_mask(bpy.context.scene)
        centre = (27, 48)  # the plane and the child's own place: not rendered, not hit
        assert not ours[centre] and not truth[centre]
        _, off_silhouette = mismatch(ours, truth)
        assert off_silhouette <= 0.005 * truth.sum(), off_silhouette


def test_a_collection_hidden_in_renders_and_a_background_set_are_said(tmp_path):
    """A cube in a collection whose parent collection is hidden in renders (the camera
    icon), and a sphere in the scene's background set: the viewport's ray casting sees
    the cube and not the sphere, the render the other way round; each is said (neither
    was: a new user's trial)."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    parent, child = bpy.data.collections.new("Parent"), bpy.data.collections.new("Child")
    scene.collection.children.link(parent)
    parent.children.link(child)
    parent.hide_render = True
    bpy.ops.mesh.primitive_cube_add(size=2, location=(-2, 0, 0))
    cube = bpy.context.object
    for coll in cube.users_collection:
        coll.objects.unlink(cube)
    child.objects.link(cube)
    backdrop = bpy.data.scenes.new("Backdrop")
    bpy.context.window.scene = backdrop
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1, location=(2, 0, 0))
    bpy.context.window.scene = scene
    scene.background_set = backdrop
    look_at(scene, (0, -10, 0), kind="ORTHO", size=(96, 48), scale=8)
    names = cube.name
    path = tmp_path / "scene.blend"
    save_copy(path)
    report = tmp_path / "r.json"
    main(
        [
            "validate",
            str(path),
            "--scene",
            scene.name,
            "--images",
            str(tmp_path / "maps"),
            "--report",
            str(report),
            "--quiet",
        ]
    )
    said = [w for w in json.loads(report.read_text())["warnings"] if "render differ" in w]
    assert any(names in w and "hidden in renders by its collection" in w for w in said), said
    assert any("background set 'Backdrop'" in w for w in said), said
    ours = read_png(tmp_path / "maps" / "scene" / "hit_mask.png")[::-1, :, 0] > 0.5
    open_blend(path)
    truth = render_mask(bpy.context.scene)
    cube_px, sphere_px = (24, 24), (24, 72)
    assert ours[cube_px] and not truth[cube_px]
    assert truth[sphere_px] and not ours[sphere_px]
