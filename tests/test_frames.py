"""The frame, camera and view layer the user means: --frame and --frames evaluate each
frame as Blender does (keyframes, shape keys, constraints, camera markers), a report a
frame checked against Workbench renders of the same frames; the same reports through the
Flamenco job type's frame chunks; cameras the view layer does not evaluate refused; a
library of files with and without cameras in one run; another view layer."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.farm import compile_job, python_cli, run_job
from helpers.scenes import look_at, without_timings
from helpers.workbench import mismatch, render_mask

from addon.blender.files import open_blend, quiet, save_copy
from addon.blender.snapshot import read_png

FRAMES = (1, 25, 50)
SIZE = (96, 64)


def animated(path) -> None:
    """A sphere keyframed across, a sphere a shape key squashes into an ellipsoid, a cube a
    Copy Location constraint ties to a keyframed empty, a cylinder standing still, and two
    cameras a marker at frame 25 switches between."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 50
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(-2, 0, 0))
    moving = bpy.context.object
    moving.name = "Moving"
    moving.keyframe_insert("location", frame=1)
    moving.location = (-2, 0, 1.5)
    moving.keyframe_insert("location", frame=50)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0, 0, 0))
    squash = bpy.context.object
    squash.name = "Squash"
    squash.shape_key_add(name="Basis")
    key = squash.shape_key_add(name="Flat")
    for point in key.data:
        point.co.z *= 0.4
    key.value = 0.0
    key.keyframe_insert("value", frame=1)
    key.value = 1.0
    key.keyframe_insert("value", frame=50)
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.location = (2, 0, -1)
    target.keyframe_insert("location", frame=1)
    target.location = (2, 0, 1)
    target.keyframe_insert("location", frame=50)
    bpy.ops.mesh.primitive_cube_add(size=0.8)
    follower = bpy.context.object
    follower.name = "Follower"
    follower.constraints.new("COPY_LOCATION").target = target
    bpy.ops.mesh.primitive_cylinder_add(radius=0.3, depth=0.6, location=(0, 0, -1.6))
    bpy.context.object.name = "Still"
    first = look_at(scene, (0, -9, 1), (0, 0, 0), size=SIZE)
    first.name = "Front"
    second = look_at(scene, (6, -7, 4), (0, 0, 0), size=SIZE)
    second.name = "Side"
    scene.camera = first
    scene.timeline_markers.new("front", frame=1).camera = first
    scene.timeline_markers.new("side", frame=25).camera = second
    scene.frame_set(10)  # saved at a frame of its own
    save_copy(path)


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    """The animated file, checked at FRAMES in one run: (folder, file, the renders)."""
    tmp = tmp_path_factory.mktemp("frames")
    path = tmp / "shot.blend"
    animated(path)
    renders = {}
    for frame in FRAMES:
        bpy.context.scene.frame_set(frame)
        renders[frame] = render_mask(bpy.context.scene)
    done = run_cli("validate", path, "--frames", "1, 25, 50", "--report", f"{tmp}/r/",
                   "--images", tmp / "maps", "--quiet")  # fmt: skip
    assert done.returncode == 0, done.stderr
    return tmp, path, renders


def test_each_frame_gets_its_report_as_blender_evaluates_it(shot):
    tmp, _, renders = shot
    summary = json.loads((tmp / "r/summary.json").read_text())
    assert [(f["frame"], f["report"]) for f in summary["files"]] == [
        (1, "shot/frame-0001.json"), (25, "shot/frame-0025.json"), (50, "shot/frame-0050.json")
    ]  # fmt: skip
    for frame in FRAMES:
        report = json.loads((tmp / f"r/shot/frame-{frame:04d}.json").read_text())
        assert report["source"]["frame"] == frame
        assert report["source"]["camera"]["camera"] == ("Front" if frame < 25 else "Side")
        objects = {o["name"]: o for o in report["objects"]}
        t = (frame - 1) / 49
        z = objects["Moving"]["params"]["center"][2]
        assert 0 < z < 1.5 if 1 < frame < 50 else z == pytest.approx(1.5 * t, abs=1e-6)
        assert objects["Squash"]["kind"] == ("sphere" if frame == 1 else "ellipsoid")
        box = objects["Follower"]["params"]
        centre = np.array(box["apex"]) + np.sum(box["edges"], axis=0) / 2
        assert centre[2] == pytest.approx(-1 + 2 * t, abs=0.2)  # eased keyframes
        assert report["summary"]["passed"] and report["summary"]["coverage"]["share"] == 1
        # Recognised once for every frame where nothing changed: the cylinder stands still.
        again = report["source"]["recognised_again"]
        assert again == ([] if frame == 1 else ["Follower", "Moving", "Squash"]), again
        ours = read_png(tmp / "maps" / "shot" / f"frame-{frame:04d}" / "hit_mask.png")
        differ, away = mismatch(ours[::-1, :, 0] > 0.5, renders[frame])
        assert away <= 0.005 * renders[frame].sum(), (frame, differ, away)


def test_without_frames_the_files_own_frame_is_checked_and_said(shot, tmp_path):
    _, path, _ = shot
    done = run_cli("validate", path, "--report", tmp_path / "r.json", "--stride", "4")
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "r.json").read_text())["source"]["frame"] == 10
    done = run_cli("validate", path, "--frame", "50", "--report", tmp_path / "r.json")
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "r.json").read_text())["source"]["frame"] == 50


@pytest.mark.main_only
def test_flamenco_chunks_a_files_frames_and_gives_the_same_reports(shot, tmp_path):
    tmp, path, _ = shot
    job = compile_job({"files": str(path), "report_dir": str(tmp_path / "r"),
                       "frames": "1, 25, 50", "chunk_size": 2, "command": python_cli(),
                       "extra_args": f"--images {tmp_path / 'maps'}"})  # fmt: skip
    tasks = {t["name"]: t for t in job["tasks"]}
    assert list(tasks) == ["validate-001", "validate-002", "merge"]
    chunks = [t["commands"][0]["parameters"]["args"] for t in list(tasks.values())[:2]]
    assert [a[a.index("--frames") + 1] for a in chunks] == ["1,25", "50"]
    ran = run_job(job, tmp_path)
    assert all(done.returncode == 0 for _, done in ran), [d.stderr for _, d in ran]
    for frame in FRAMES:
        name = f"shot/frame-{frame:04d}.json"
        one = json.loads((tmp / "r" / name).read_text())
        farm = json.loads((tmp_path / "r" / name).read_text())
        for report in (one, farm):  # what this process had seen before is its own
            report.pop("images", None)
            report["source"].pop("recognised_again")
        assert without_timings(farm) == without_timings(one)
    merged = json.loads((tmp_path / "r/summary.json").read_text())
    assert [f["frame"] for f in merged["files"]] == list(FRAMES)


def test_frames_junit_and_page_carry_the_frame(shot, tmp_path):
    tmp, _, _ = shot
    done = run_cli("merge", tmp / "r", "--out", tmp_path / "s.json", "--junit", tmp_path / "j.xml")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "j.xml").read_text()
    assert [f'name="shot.blend [frame {f}]"' in text for f in FRAMES] == [True] * 3


def test_bad_frames_are_one_line(shot, tmp_path):
    _, path, _ = shot
    for args, words in ((["--frames", "5-1"], "runs backwards"),
                        (["--frames", "1-x"], "is not a frame"),
                        (["--frame", "1", "--frames", "2"], "not allowed with argument"),
                        (["--frames", "1-3"], "--report must be a folder")):  # fmt: skip
        done = run_cli("validate", path, "--report", tmp_path / "r.json", *args)
        assert done.returncode == 2 and words in done.stderr, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1


def test_a_camera_the_view_layer_does_not_evaluate_is_refused(tmp_path):
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_uv_sphere_add()
    look_at(scene, (0, -8, 0), size=SIZE)
    spare = bpy.data.collections.new("Spare")
    scene.collection.children.link(spare)
    data = bpy.data.cameras.new("SpareCam")
    cam = bpy.data.objects.new("SpareCam", data)
    spare.objects.link(cam)
    cam.location = (0, -8, 0)
    bpy.context.view_layer.layer_collection.children["Spare"].exclude = True
    other = bpy.data.scenes.new("Other")
    elsewhere = bpy.data.objects.new("OtherCam", bpy.data.cameras.new("OtherCam"))
    other.collection.objects.link(elsewhere)
    path = tmp_path / "cams.blend"
    save_copy(path)
    for name in ("SpareCam", "OtherCam"):
        done = run_cli("validate", path, "--camera", name, "--report", tmp_path / "r.json")
        assert done.returncode == 2, done.stderr
        assert f"camera {name!r} is not in view layer 'ViewLayer'" in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "r.json").exists()


def test_a_library_with_and_without_cameras_in_one_run(tmp_path):
    files = []
    for name, with_camera in (("lit", True), ("asset", False)):
        with quiet():
            bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.mesh.primitive_cube_add()
        if with_camera:
            look_at(bpy.context.scene, (0, -8, 2), size=SIZE)
        files.append(tmp_path / "lib" / f"{name}.blend")
        save_copy(files[-1])
    done = run_cli("validate", *files, "--report", f"{tmp_path}/a/", "--junit", tmp_path / "j.xml")
    assert done.returncode == 0, done.stderr  # a file without a camera is not unreadable
    entries = {e["file"].split("/")[-1]: e for e in
               json.loads((tmp_path / "a/summary.json").read_text())["files"]}  # fmt: skip
    assert entries["asset.blend"]["status"] == "skipped"
    assert "no camera to cast rays from (--camera auto" in entries["asset.blend"]["reason"]
    assert entries["lit.blend"]["status"] == "passed"
    junit = (tmp_path / "j.xml").read_text()
    assert '<skipped message="nothing to check: ' in junit and "has no camera to cast" in junit
    done = run_cli("validate", *files, "--report", f"{tmp_path}/b/", "--camera", "auto-if-missing")
    assert done.returncode == 0, done.stderr
    reports = {p.stem: json.loads(p.read_text()) for p in (tmp_path / "b").glob("*.json")}
    assert reports["asset"]["source"]["camera"]["camera"] == "auto"
    assert reports["lit"]["source"]["camera"]["camera"] == "Camera"
    assert reports["asset"]["summary"]["passed"] and reports["asset"]["summary"]["hits"] > 0


def test_another_view_layer_checks_what_it_renders(tmp_path):
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_uv_sphere_add(location=(-1.5, 0, 0))
    props = bpy.data.collections.new("Props")
    scene.collection.children.link(props)
    bpy.ops.mesh.primitive_cube_add(location=(1.5, 0, 0))
    cube = bpy.context.object
    scene.collection.objects.unlink(cube)
    props.objects.link(cube)
    look_at(scene, (0, -9, 1), size=SIZE)
    layer = scene.view_layers.new("NoProps")
    layer.layer_collection.children["Props"].exclude = True
    path = tmp_path / "layers.blend"
    save_copy(path)
    for name, kinds in ((None, {"sphere", "box"}), ("NoProps", {"sphere", "unsupported"})):
        extra = ["--view-layer", name] if name else []
        done = run_cli("validate", path, "--report", tmp_path / "r.json", *extra)
        assert done.returncode == 0, done.stderr
        report = json.loads((tmp_path / "r.json").read_text())
        assert {o["kind"] for o in report["objects"]} == kinds
        assert report["source"]["view_layer"] == (name or "ViewLayer")
    open_blend(path)
    bpy.context.scene.view_layers["ViewLayer"].use = False  # the render of NoProps alone
    truth = render_mask(bpy.context.scene)
    done = run_cli("validate", path, "--view-layer", "NoProps", "--report", tmp_path / "r.json",
                   "--images", tmp_path / "m")  # fmt: skip
    ours = read_png(tmp_path / "m" / "layers" / "hit_mask.png")[::-1, :, 0] > 0.5
    _, away = mismatch(ours, truth)
    assert away <= 0.005 * truth.sum()
    done = run_cli("validate", path, "--view-layer", "Nope", "--report", tmp_path / "r.json")
    assert done.returncode == 2 and "no view layer named 'Nope'" in done.stderr
