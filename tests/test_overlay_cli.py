"""validate's overlay choices: --overlays for --save and the snapshot, the snapshot per file
(from the camera, the automatic view or a side view) and its fallback where gpu drawing
is refused, the mesh trade's --target-gap / --target-normal-deg."""

from __future__ import annotations

import json

import bpy
import numpy as np
from helpers.cli import run_cli
from helpers.scenes import make_scene

from addon.blender.files import open_blend
from addon.blender.snapshot import read_png
from addon.blender.tags import TAG


def test_save_bakes_the_chosen_categories_and_the_report_says_which(tmp_path):
    scene = make_scene(tmp_path / "s.blend", "PERSP", seed=3)
    out = tmp_path / "copy.blend"
    done = run_cli(
        "validate",
        scene,
        "--report",
        tmp_path / "r.json",
        "--save",
        out,
        "--overlays",
        "normals,hits,bounds",
        "--target-gap",
        "0.002",
        "--target-normal-deg",
        "2",
        "--stride",
        "2",
    )
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["overlays"]["categories"] == ["hits", "normals", "bounds"]
    open_blend(out)
    assert sorted(o.name for o in bpy.data.objects if o.get(TAG)) == ["Bounds", "Normals", "Rays"]
    # At stride 2 the marks are thinned to every 4th ray across and down: one per 8 pixels.
    assert report["overlays"]["every"] == 4 and report["rays_listed"]["all"]
    kept = [
        r for r in report["rays"] if r["hits"] and r["pixel"][0] % 8 == 0 and r["pixel"][1] % 8 == 0
    ]
    assert len(bpy.data.objects["Normals"].data.edges) == len(kept) > 5
    rays = bpy.data.objects["Rays"].data
    styles = np.empty(len(rays.vertices), np.int32)
    rays.attributes["category"].data.foreach_get("value", styles)
    assert set(styles) == {0}  # hits only: no misses, no culled rays
    # The trade for the targets given, per object read from a mesh.
    for entry in report["objects"]:
        trade = entry["trade"]
        assert trade["target"] == {"gap": 0.002, "normal_deg": 2.0}
        if entry["kind"] == "box":
            assert trade["needed"] is None and "exact surface" in trade["reason"]
        else:
            needed = trade["needed"]
            assert needed["gap"] <= 0.002 and needed["normal_deg"] <= 2.0
            assert needed["triangles"] > trade["triangles"]
            if entry["mesh"]["mesh"] == "uv_sphere":
                assert needed["rings"] == needed["segments"] // 2


def test_images_write_the_snapshot_from_the_camera_the_auto_view_or_the_side(tmp_path):
    scene = make_scene(tmp_path / "s.blend", "ORTHO", seed=4)
    for args, view in (
        ([], "camera"),
        (["--camera", "auto"], "camera"),
        (["--snapshot-view", "side"], "side"),
    ):
        images, out = tmp_path / f"img-{len(args)}", tmp_path / f"copy-{len(args)}.blend"
        done = run_cli(
            "validate",
            scene,
            "--report",
            tmp_path / "r.json",
            "--images",
            images,
            "--save",
            out,
            "--resolution",
            "192",
            "128",
            *args,
        )
        assert done.returncode == 0, done.stderr
        report = json.loads((tmp_path / "r.json").read_text())
        info = report["images"]["snapshot_info"]
        assert info["overlays"] == "gpu" and info["view"] == view
        picture = read_png(tmp_path / report["images"]["snapshot"])[::-1]
        assert picture.shape == (128, 192, 4) and info["size"] == [192, 128]
        assert set(info["legend"]) == {"gap", "normal_angle"}
        assert coloured(picture, info) > 20, args  # the overlays are drawn
        # The view made for the snapshot is gone again: not in the saved copy.
        open_blend(out)
        assert not [c for c in bpy.data.cameras if c.get(TAG)]
        assert not [o for o in bpy.data.objects if o.get(TAG) and o.type == "CAMERA"]


def test_where_gpu_drawing_is_refused_the_baked_overlays_are_rendered(
    tmp_path, monkeypatch, capsys
):
    """A Blender that refuses headless gpu drawing (as 4.x did before a render): the snapshot
    renders the baked overlays instead, says so in the report and on stderr, and leaves no
    overlay behind in the file."""
    import addon.blender.snapshot as snapshot
    from addon.cli import main

    scene = make_scene(tmp_path / "s.blend", "PERSP", seed=5)

    def refused(*_args, **_kwargs):
        raise SystemError("gpu drawing is not available in background mode")

    monkeypatch.setattr(snapshot, "draw_offscreen", refused)
    status = main(
        [
            "validate",
            str(scene),
            "--report",
            str(tmp_path / "r.json"),
            "--images",
            str(tmp_path / "img"),
            "--resolution",
            "192",
            "128",
            "--quiet",
        ]
    )
    assert status == 0
    report = json.loads((tmp_path / "r.json").read_text())
    info = report["images"]["snapshot_info"]
    assert info["overlays"].startswith("baked (gpu drawing failed: gpu drawing is not")
    said = [w for w in report["warnings"] if w.startswith("snapshot:")]
    assert len(said) == 1 and "baked overlays were rendered" in said[0]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "snapshot: this Blender refused headless gpu drawing" in err[0]
    assert not [
        d
        for d in (*bpy.data.objects, *bpy.data.meshes, *bpy.data.materials, *bpy.data.collections)
        if d.get(TAG)
    ]
    # The baked marks are in the picture: the normals' tubes in their heat colours.
    assert coloured(read_png(tmp_path / report["images"]["snapshot"])[::-1], info) > 10


def coloured(picture: np.ndarray, info: dict) -> int:
    """Pixels of colour (the scene renders grey) above the snapshot's legend."""
    top = min(s["at"][0] for s in info["legend"].values()) - 25
    rgb = picture[:top, :, :3]
    return int(np.sum(rgb.max(axis=2) - rgb.min(axis=2) > 0.25))


def test_a_runs_default_overlays_are_the_panels():
    from addon.outputs.overlays import DEFAULT_CATEGORIES
    from addon.outputs.request import Options

    assert Options().overlays == DEFAULT_CATEGORIES
