"""The report keeps full double precision: every float reads back bit for bit."""

from __future__ import annotations

import json

import numpy as np
from helpers.shapes import ALL_KINDS, random_shapes

from addon.analytic.model import SceneObject
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace
from addon.judge.verdict import judge
from addon.outputs.report import build_report, write_json


def test_every_float_reads_back_bit_for_bit(rng, tmp_path):
    shapes = random_shapes(rng, 16, ALL_KINDS)  # every kind's params read back too
    o = rng.uniform(-12, 12, (300, 3)) * 10.0 ** rng.uniform(-3, 6, (300, 1))
    aim = np.array([s.bounding_sphere()[0] for s in shapes])[rng.integers(0, 16, 300)]
    d = aim - o + rng.normal(size=(300, 3))
    result = trace(make_rays(o, d), shapes, complete=True)
    path = tmp_path / "r.json"
    write_json(path, build_report(judge([SceneObject(s.name, s) for s in shapes], result)))
    report = json.loads(path.read_text())
    assert len(report["rays"]) == 300
    hits = [h for r in report["rays"] for h in r["hits"]]
    assert len(hits) == len(result.hit_t) > 50
    assert np.array_equal([h["t"] for h in hits], result.hit_t)
    assert np.array_equal([h["point"] for h in hits], result.hit_point)
    assert np.array_equal([h["normal"] for h in hits], result.hit_normal)
    assert np.array_equal([r["origin"] for r in report["rays"]], result.rays.origins)
    params = [o["params"] for o in report["objects"]]
    for p, s in zip(params, shapes, strict=True):
        assert p == json.loads(json.dumps(s.params()))  # repr round trip of every float


def test_object_colours_are_told_apart_and_the_palette_is_the_key():
    from addon.outputs.images import APART, palette, palettes

    # Names whose stable colours collide (found by search), and many more besides.
    names = [f"Object.{i:03d}" for i in range(60)]
    plain = np.array([palette(n) for n in names])
    close = np.abs(plain[:, None] - plain[None]).max(axis=2) < APART
    np.fill_diagonal(close, False)
    assert close.any()  # the plain colours would clash
    colours = palettes(names)
    gap = np.abs(colours[:, None] - colours[None]).max(axis=2)
    np.fill_diagonal(gap, 1)
    assert gap.min() >= APART
    first = min(range(60), key=lambda j: names[j])
    np.testing.assert_array_equal(colours[first], plain[first])  # stable where it can be
    np.testing.assert_array_equal(palettes(names[::-1])[::-1], colours)  # order-free


def test_merge_reads_reports_of_format_1_2_and_3(tmp_path):
    from addon.farm.merge import merge

    summary = {
        "rays": 10,
        "hits": 4,
        "ray_cast_hits": 4,
        "disagreements": 0,
        "silhouette": 0,
        "occluded": 0,
        "flipped": 0,
        "max_surface_error": 1e-3,
        "max_normal_error_deg": 0.5,
        "passed": True,
    }
    old = {
        "format": "analytic-raycast-report/1",
        "source": {"scene": "/x/old.blend"},
        "summary": summary,
    }
    failed = summary | {"disagreements": 2, "passed": False, "status": "failed"}
    new = {
        "format": "analytic-raycast-report/2",
        "source": {"file": "/x/new.blend", "scene": "Scene"},
        "summary": failed,
    }
    newest = new | {
        "format": "analytic-raycast-report/3",
        "compare": "bvh",
        "summary": summary,
        "source": {"file": "/x/newest.blend", "scene": "Scene"},
    }
    write_json(tmp_path / "old.json", old)
    write_json(tmp_path / "new.json", new)
    write_json(tmp_path / "newest.json", newest)
    merged, read = merge([str(tmp_path)], tmp_path / "summary.json")
    assert merged["format"] == "analytic-raycast-summary/3" and len(read) == 3
    assert [(f["file"], f["scene"], f["status"], f["report"]) for f in merged["files"]] == [
        ("/x/new.blend", "Scene", "failed", "new.json"),
        ("/x/newest.blend", "Scene", "passed", "newest.json"),
        ("/x/old.blend", None, "passed", "old.json"),
    ]
    assert merged["totals"]["disagreements"] == 2 and merged["passed"] is False


def test_merge_refuses_an_incomplete_report_in_one_line(tmp_path):
    from helpers.cli import run_cli

    write_json(tmp_path / "bad.json", {"format": "analytic-raycast-report/2", "source": {}})
    done = run_cli("merge", tmp_path, "--out", tmp_path / "summary.json")
    assert done.returncode == 2 and "not a usable analytic-raycast report" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "summary.json").exists()


def test_a_reports_size_grows_with_listed_rays_plus_objects_not_their_product():
    """Per object a fixed entry; per listed ray its hits, the objects it may hit and a
    count of those that culled it (named only in small scenes, or when asked)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    from bench_scenes import ALL_KINDS as BENCH_KINDS
    from bench_scenes import camera, primitives

    from addon.analytic.rays import grid_rays
    from addon.outputs.report import CULL_LIST_OBJECTS

    def size(m, rays=None, **kw):
        shapes = primitives(m, 1.5, kinds=BENCH_KINDS)
        grid = grid_rays(camera(480, 270, False, stride=rays or 8))  # 2,040 rays: sampled
        result = trace(grid, shapes, complete=False)
        report = build_report(judge([SceneObject(s.name, s) for s in shapes], result), **kw)
        return len(json.dumps(report)), report

    small, r_small = size(100)
    big, r_big = size(2000)
    assert r_small["rays_listed"]["listed"] == r_big["rays_listed"]["listed"] == 100
    per_object = (big - small) / 1900
    assert per_object < 1500  # bytes: the object entries, nothing per (ray, object) pair
    ray = r_big["rays"][50]
    assert ray["culled"] is None and sum(ray["culled_by"].values()) == 2000 - len(ray["candidates"])
    # Asked for, or in a small scene, the culled objects are named, with their reasons.
    _, named = size(2000, cull_list=True)
    ray = named["rays"][50]
    assert len(ray["culled"]) == sum(ray["culled_by"].values()) > 1900
    few, r_few = size(CULL_LIST_OBJECTS)
    assert all(r["culled"] is not None for r in r_few["rays"])
    assert (big - small) < 0.1 * len(json.dumps(named))  # the lists were the bulk of it
