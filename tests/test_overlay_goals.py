"""Overlays that show the analysis without hiding the scene, measured on Workbench renders
(320 x 180) of a mixed scene of 24 primitives and of its `validate --stride 8 --save` copy:
from the scene's camera they change at most 25% of the frame, from a side view at most
35% of it and at most half of the objects' pixels. The same run's snapshot carries the
heat legend, which matches the report's extremes."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import mixed_scene

from addon.blender.files import open_blend, quiet
from addon.blender.snapshot import read_png
from addon.outputs.legend import ramp

SIZE = (320, 180)


def workbench(path, side: bool) -> np.ndarray:
    """(h, w, 4) RGBA, row 0 at the top: the file's scene by Workbench (studio light,
    material colours, no anti-aliasing, transparent film), from its camera or from the
    side (+x, orthographic, framing the grid)."""
    open_blend(path)
    scene = bpy.context.scene
    camera = scene.camera
    if side:
        data = bpy.data.cameras.new("Side")
        data.type, data.ortho_scale = "ORTHO", 12
        camera = bpy.data.objects.new("Side", data)
        scene.collection.objects.link(camera)
        camera.location, camera.rotation_euler = (22, -0.5, 0.3), (np.pi / 2, 0, np.pi / 2)
    r, shading = scene.render, scene.display.shading
    r.engine, r.film_transparent = "BLENDER_WORKBENCH", True
    r.resolution_x, r.resolution_y, r.resolution_percentage = *SIZE, 100
    scene.display.render_aa = "OFF"
    shading.light, shading.color_type = "STUDIO", "MATERIAL"
    scene.camera = camera
    out = path.with_suffix(f".{'side' if side else 'camera'}.png")
    r.filepath, r.image_settings.file_format, r.image_settings.color_mode = str(out), "PNG", "RGBA"
    with quiet():
        bpy.ops.render.render(write_still=True)
    return read_png(out)[::-1]


def coverage(before: np.ndarray, after: np.ndarray) -> tuple[float, float]:
    """The share of the frame the overlays changed, and of the objects' pixels."""
    changed = np.abs(before - after).max(axis=2) > 0.02
    objects = before[..., 3] > 0.5
    return float(changed.mean()), float(changed[objects].mean())


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("goals")
    scene = mixed_scene(tmp / "mixed.blend", size=SIZE)
    done = run_cli(
        "validate",
        scene,
        "--stride",
        "8",
        "--save",
        tmp / "copy.blend",
        "--images",
        tmp / "images",
        "--report",
        tmp / "report.json",
    )
    assert done.returncode == 0, done.stderr
    return tmp, json.loads((tmp / "report.json").read_text())


@pytest.mark.parametrize("side", [False, True], ids=["camera", "side"])
def test_the_baked_overlays_leave_the_scene_in_view(validated, side):
    tmp, report = validated
    assert report["summary"]["rays"] == 40 * 23 and report["summary"]["hits"] > 200
    before, after = workbench(tmp / "mixed.blend", side), workbench(tmp / "copy.blend", side)
    frame, objects = coverage(before, after)
    print(
        f"{'side' if side else 'camera'}: {frame:.1%} of the frame, {objects:.1%} of "
        f"the objects' pixels changed"
    )
    assert frame <= (0.35 if side else 0.25)
    assert objects <= 0.5
    assert frame >= 0.005 and objects >= 0.02  # and they are there to be seen


def test_the_snapshot_has_the_overlays_and_the_legend_of_the_reports_extremes(validated):
    tmp, report = validated
    images, summary = report["images"], report["summary"]
    info = images["snapshot_info"]
    assert images["snapshot"] == "images/mixed/snapshot.png"  # from the report's folder
    assert info["overlays"] == "gpu" and info["view"] == "camera" and info["size"] == [*SIZE]
    legend = report["overlays"]["legend"]
    assert report["overlays"]["categories"] == ["hits", "normals", "disagreements", "heat"]
    # The legend's ends are the report's extremes over every compared ray (all are listed).
    errors = [r["surface_error"] for r in report["rays"] if r["surface_error"] is not None]
    angles = [r["normal_error_deg"] for r in report["rays"] if r["normal_error_deg"] is not None]
    assert report["rays_listed"]["all"]
    assert legend["gap"]["max"] == summary["max_surface_error"] and legend["gap"]["min"] == min(
        errors
    )
    assert legend["normal_angle"]["max"] == summary["max_normal_error_deg"]
    assert legend["normal_angle"]["min"] == min(angles)
    assert legend["gap"]["units"] == "scene units" and legend["normal_angle"]["units"] == "deg"
    # The snapshot shows both ramps where it says, blue (min) to red (max).
    picture = read_png(tmp / images["snapshot"])[::-1]
    assert picture.shape == (SIZE[1], SIZE[0], 4)
    for measure in ("gap", "normal_angle"):
        shown = info["legend"][measure]
        assert {k: shown[k] for k in ("min", "max", "units")} == legend[measure]
        row, c0, c1 = shown["at"]
        bar = picture[row, c0:c1, :3]
        want = ramp(np.linspace(0, 1, c1 - c0))[:, :3]
        np.testing.assert_allclose(bar, want, atol=2 / 255)
    # Overlay colours where the scene has none: the normals' heat, the hit rays' green.
    above = picture[: shown["at"][0] - 20]
    greenish = (above[..., 1] > 0.6) & (above[..., 0] < 0.3) & (above[..., 2] < 0.4)
    assert greenish.sum() > 20
