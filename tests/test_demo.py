"""make demo: the seed exercise built in Blender, read back, cast and compared."""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli

from addon.analytic.seed import seed_rays
from addon.blender.analyse import analyse_scene
from addon.blender.demo import build_seed_scene
from addon.blender.files import open_blend
from addon.blender.snapshot import read_png
from addon.blender.tags import OVERLAY_COLLECTION
from addon.judge.compare import AGREE


def test_demo_prints_the_seed_tables_and_writes_report_and_scene(tmp_path):
    done = run_cli("demo", "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    text = done.stdout
    # The rectangles in both modes, each cull decision, hits and normals.
    assert "Cylinder 1  [10, 60, 40, 60]             [20, 50, 40, 60]" in text
    assert "Box 2       [30, 35, 50, 55]             [30, 35, 50, 55]" in text
    assert "Sphere 1     culled: outside the bounding rectangle" in text
    assert "normal=(0, 0.2, -0.979796)" in text and "normal=(0, 0.8, -0.6)" in text
    # Q4: the bounding spheres' test, by hand: sqrt(212.5), sqrt(112.5), sqrt(325),
    # sqrt(125) and 10; Sphere 1's centre is sqrt(148) and sqrt(208) from the two rays.
    section = text.split("Bounding spheres (Q4")[1].split("Hits, nearest first")[0]
    q4 = {" ".join(line.split()[:2]): line for line in section.splitlines()[3:] if line.strip()}
    for name, radius in (
        ("Box 1", 212.5),
        ("Box 2", 112.5),
        ("Cylinder 1", 325),
        ("Cylinder 2", 125),
    ):
        assert f" {math.sqrt(radius):.6g} " in q4[name], q4[name]
    sphere = q4["Sphere 1"].split()
    assert sphere[-4:] == [f"{math.sqrt(148):.6g}", "culled", f"{math.sqrt(208):.6g}", "culled"]

    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["summary"]["passed"] and report["summary"]["disagreements"] == 0
    objects = {o["name"]: o for o in report["objects"]}
    assert set(objects) == {"Cylinder 1", "Cylinder 2", "Sphere 1", "Box 1", "Box 2"}
    assert objects["Cylinder 1"]["params"]["capped"] is False
    # Read back from single-precision meshes: the seed's numbers to float32 accuracy.
    np.testing.assert_allclose(objects["Cylinder 1"]["rect"], [20, 50, 40, 60], rtol=1e-6)
    np.testing.assert_allclose(
        objects["Box 2"]["params"]["edges"], [[5, 0, 0], [0, -5, 0], [0, 0, 20]]
    )
    ray1, ray2 = report["rays"]
    assert sorted(ray1["candidates"]) == ["Box 2", "Cylinder 1", "Cylinder 2"]
    assert sorted(ray2["candidates"]) == ["Cylinder 1", "Cylinder 2"]
    hits1 = {h["object"]: h for h in ray1["hits"]}
    assert list(hits1) == ["Box 2", "Cylinder 1"]
    assert hits1["Box 2"]["normal"] == pytest.approx([0, 0, -1], abs=1e-7)
    assert hits1["Cylinder 1"]["normal"] == pytest.approx([0, 0.2, -2 * math.sqrt(6) / 5], abs=1e-6)
    assert hits1["Cylinder 1"]["t"] == pytest.approx(50 - math.sqrt(96), rel=1e-6)
    assert ray2["hits"][0]["normal"] == pytest.approx([0, 0.8, -0.6], abs=1e-6)
    assert ray1["ray_cast"]["object"] == "Box 2" and ray2["ray_cast"]["object"] == "Cylinder 1"

    # The snapshot: the render size, overlays drawn by the gpu code.
    assert report["snapshot"]["size"] == [960, 540] and report["snapshot"]["overlays"] == "gpu"
    assert read_png(tmp_path / "out" / "snapshot.png").shape == (540, 960, 4)
    # The saved scene opens with the five objects, its camera and the baked overlays.
    open_blend(tmp_path / "out" / "seed.blend")
    names = {o.name for o in bpy.data.objects}
    assert names == set(objects) | {"Snapshot Camera", "Bounds", "Rays", "Normals"}
    assert sorted(o.name for o in bpy.data.collections[OVERLAY_COLLECTION].objects) == [
        "Bounds",
        "Normals",
        "Rays",
    ]


def test_capped_cylinder_2_is_hit_at_z_40_in_blender_too():
    build_seed_scene(cylinder2_capped=True)
    result = analyse_scene(bpy.context.scene, seed_rays())
    tr = result.trace
    j = [s.name for s in tr.shapes].index("Cylinder 2")
    sel = tr.hit_obj == j
    assert tr.hit_ray[sel].tolist() == [0, 1]
    np.testing.assert_allclose(tr.hit_t[sel], [40, 40], rtol=1e-7)
    np.testing.assert_allclose(tr.hit_normal[sel], [[0, 0, -1]] * 2, atol=1e-7)
    assert np.all(result.comparison.status == AGREE)
    # Ray 1 meets Box 2 and Cylinder 2 at the same z = 40: Blender may pick either.
    assert result.comparison.other.name[1] == "Cylinder 2"


def test_the_cull_table_names_the_rays_where_they_are():
    import re

    from addon.analytic.seed import RAY_ORIGINS, seed_rays
    from addon.blender.analyse import analyse_scene
    from addon.blender.demo import build_seed_scene, format_tables

    build_seed_scene(segments=16)
    import bpy

    text = format_tables(analyse_scene(bpy.context.scene, seed_rays(), "tight"))
    named = re.findall(r"ray (\d) at \(([\d.]+), ([\d.]+)\)", text)
    assert [(int(i), float(x), float(y)) for i, x, y in named] == [
        (k + 1, *RAY_ORIGINS[k, :2]) for k in range(2)
    ]
