"""--camera auto: files without a camera get an orthographic view framing every visible
object; a file's own camera is unaffected, and one named "auto" wins."""

from __future__ import annotations

import json
from pathlib import Path

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from helpers.cli import run_cli
from helpers.scenes import make_scene, without_timings
from mathutils import Quaternion, Vector

from addon.blender.camera import camera_rays
from addon.blender.files import quiet, save_copy
from addon.blender.snapshot import read_png


def asset_file(path: Path) -> Path:
    """No camera; primitives spread out and stretched (a tall cylinder, a wide box), one
    hidden far away (the view must not frame it)."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(location=(6, 2, -1), radius=1.5)
    bpy.ops.mesh.primitive_cube_add(location=(-7, 3, 0.5), rotation=(0.3, 0.2, 0.4))
    bpy.context.object.scale = (3, 0.5, 0.5)
    bpy.ops.mesh.primitive_cylinder_add(location=(0, -6, 4), depth=9, radius=0.7)
    bpy.ops.mesh.primitive_ico_sphere_add(location=(1, 8, -5), subdivisions=3)
    bpy.ops.mesh.primitive_cube_add(location=(200, 0, 0))
    bpy.context.object.name = "Hidden"
    bpy.context.object.hide_set(True)
    # An instanced collection: its geometry is framed where the instance puts it.
    coll = bpy.data.collections.new("Kit")
    bpy.ops.mesh.primitive_cube_add(location=(0, 0, 0), size=1)
    part = bpy.context.object
    part.name = "Part"
    for c in list(part.users_collection):
        c.objects.unlink(part)
    coll.objects.link(part)
    inst = bpy.data.objects.new("Instance", None)
    inst.instance_type, inst.instance_collection = "COLLECTION", coll
    inst.location = (-2, -3, 9)
    bpy.context.scene.collection.objects.link(inst)
    save_copy(path)
    return path


def load(path: Path) -> dict:
    return json.loads(path.read_text())


def test_auto_view_frames_every_visible_object(tmp_path):
    scene = asset_file(tmp_path / "asset.blend")
    out, img = tmp_path / "r.json", tmp_path / "img"
    # Opt-in: without --camera auto the file is refused as before.
    done = run_cli("validate", scene, "--report", out)
    assert done.returncode == 2 and "has no camera to cast rays from" in done.stderr
    done = run_cli(
        "validate", scene, "--camera", "auto", "--stride", "3", "--report", out, "--images", img
    )
    assert done.returncode == 0, done.stderr
    report = load(out)
    view = report["source"]["camera"]
    assert view["camera"] == "auto" and view["projection"] == "orthographic"
    assert view["resolution"] == [960, 540] and view["stride"] == 3  # the default size
    assert report["summary"]["rays"] == 320 * 180 and report["summary"]["disagreements"] == 0
    assert view["auto"]["framed_corners"] == 5 * 8  # the instance's cube, not the hidden one
    # Every visible object is seen, and none touches the frame's edge (clipped there).
    seen = {o["name"]: o["nearest_hits"] for o in report["objects"] if o["params"]}
    assert set(seen) == {"Sphere", "Cube", "Cylinder", "Icosphere"}
    assert min(seen.values()) > 100, seen
    mask = read_png(img / "asset/hit_mask.png")[..., 0] > 0.5
    assert mask.shape == (180, 320) and mask.sum() == report["summary"]["hits"]
    edge = np.concatenate([mask[0], mask[-1], mask[:, 0], mask[:, -1]])
    assert not edge.any()

    # The report records the view: a Blender camera made from it casts the same rays, and
    # every framed object lies inside its frame and its clip range.
    with quiet():
        bpy.ops.wm.open_mainfile(filepath=str(scene))
    data = bpy.data.cameras.new("Made")
    data.type, data.ortho_scale = "ORTHO", view["auto"]["ortho_scale"]
    data.clip_start, data.clip_end = view["clip"]
    cam = bpy.data.objects.new("Made", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = view["auto"]["location"]
    cam.rotation_mode = "QUATERNION"
    cam.rotation_quaternion = Quaternion(view["auto"]["rotation_quaternion"])
    bpy.context.view_layer.update()
    scn = bpy.context.scene
    made = camera_rays(scn, cam, 3, (960, 540))
    ray = report["rays"][5]
    i = ray["index"]
    np.testing.assert_allclose(made.origins[i], ray["origin"], atol=1e-5)
    np.testing.assert_allclose(made.directions[i], ray["direction"], atol=1e-6)
    assert made.grid_pixel(i).tolist() == ray["pixel"]
    scn.render.resolution_x, scn.render.resolution_y = 960, 540
    part = bpy.data.objects["Part"]
    boxes = [
        (o.name, o.matrix_world, o.bound_box)
        for o in scn.objects
        if o.type == "MESH" and o.name != "Hidden"
    ]
    boxes.append(("Instance", bpy.data.objects["Instance"].matrix_world, part.bound_box))
    assert len(boxes) == 5
    seen = []
    for name, matrix, box in boxes:
        for corner in box:
            x, y, depth = world_to_camera_view(scn, cam, matrix @ Vector(corner))
            assert 0 < x < 1 and 0 < y < 1, name
            assert data.clip_start < depth < data.clip_end, name
            seen.append((x, y))
    span = np.ptp(np.array(seen), axis=0)  # and tightly: 5 % to spare on either side
    assert 0.85 < span.max() < 1 / 1.1 + 1e-3, span


def test_a_file_with_a_camera_is_unaffected_and_a_camera_named_auto_wins(tmp_path):
    scene = make_scene(tmp_path / "cam.blend", "PERSP", 7)
    reports = {}
    for key, args in (("own", []), ("auto", ["--camera", "auto", "--stride", "4"])):
        out = tmp_path / f"{key}.json"
        done = run_cli("validate", scene, "--report", out, *args)
        assert done.returncode == 0, done.stderr
        reports[key] = load(out)
        if key == "own":
            assert done.stderr == ""
    # No camera named "auto": the auto view, not the file's camera.
    assert reports["own"]["source"]["camera"]["camera"] == "Cam"
    assert reports["auto"]["source"]["camera"]["camera"] == "auto"
    assert reports["auto"]["summary"]["rays"] == 240 * 135
    # A camera object named "auto" wins, with a warning (stderr and report), and gives the
    # report of that camera.
    with quiet():
        bpy.ops.wm.open_mainfile(filepath=str(scene))
    bpy.data.objects["Cam"].name = "auto"
    save_copy(scene)
    out = tmp_path / "named.json"
    done = run_cli("validate", scene, "--report", out, "--camera", "auto", "--quiet")
    assert done.returncode == 0, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "camera named 'auto' is used" in lines[0], done.stderr
    named = load(out)
    assert named["warnings"] == [lines[0].split(": ", 2)[2]]
    assert named["source"]["camera"]["camera"] == "auto" and "auto" not in named["source"]["camera"]
    mine = without_timings(reports["own"])
    theirs = without_timings(named)
    for r in (mine, theirs):
        r["source"]["camera"].pop("camera")
        r.pop("warnings")
    assert mine == theirs


def test_the_panel_casts_from_the_auto_view(empty_scene):
    import addon
    from addon.blender.ui import state

    addon.register()
    try:
        bpy.ops.mesh.primitive_uv_sphere_add(location=(2, 0, 0))
        bpy.ops.mesh.primitive_cube_add(location=(-2, 1, 0))
        settings = empty_scene.analytic_raycast
        settings.ray_source, settings.stride = "AUTO", 8
        assert bpy.ops.analytic_raycast.cast.poll()  # no camera needed
        assert bpy.ops.analytic_raycast.cast() == {"FINISHED"}
        prefix = f"frame {empty_scene.frame_current}: "  # the panel names the frame it checked
        assert settings.summary.startswith(prefix), settings.summary
        line = settings.summary.removeprefix(prefix)
        assert line.startswith(f"{120 * 68:,} rays") and "0 disagree" in line, line
        run = state.get(settings.run_id).summary  # every count the panel's line shows
        for key, word in (("silhouette", "silhouette"), ("occluded", "occluded")):
            assert f", {run[key]:,} {word}" in line, line
        hits = int(line.split(", ")[1].split()[0].replace(",", ""))
        assert hits > 100
    finally:
        addon.unregister()


@pytest.mark.parametrize("what", ["nothing", "suzanne"])
def test_nothing_to_frame_or_check_is_skipped(tmp_path, what):
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    if what == "suzanne":
        bpy.ops.mesh.primitive_monkey_add()
    save_copy(tmp_path / "f.blend")
    out = tmp_path / "r.json"
    done = run_cli(
        "validate",
        tmp_path / "f.blend",
        "--camera",
        "auto",
        "--stride",
        "8",
        "--report",
        out,
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    assert "nothing to check" in done.stderr
    report = load(out)
    assert report["summary"]["status"] == "skipped"
    assert report["source"]["camera"]["auto"]["framed_corners"] == (8 if what == "suzanne" else 0)
