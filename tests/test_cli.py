"""The command line as a pipeline runs it: results, exit codes, and every bad input refused."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from helpers.cli import run_cli, write_json

SEED_PRIMITIVES = {
    "objects": [
        {
            "name": "Cylinder 1",
            "kind": "cylinder",
            "c1": [20, 50, 50],
            "c2": [50, 50, 50],
            "radius": 10,
            "capped": False,
        },
        {
            "name": "Cylinder 2",
            "kind": "cylinder",
            "c1": [35, 55, 40],
            "c2": [35, 55, 60],
            "radius": 5,
            "capped": False,
        },
        {"name": "Sphere 1", "kind": "sphere", "center": [20, 50, 50], "radius": 10},
        {
            "name": "Box 1",
            "kind": "box",
            "apex": [35, 45, 40],
            "edges": [[15, 0, 0], [0, 15, 0], [0, 0, 20]],
        },
        {
            "name": "Box 2",
            "kind": "box",
            "apex": [30, 55, 40],
            "edges": [[5, 0, 0], [0, -5, 0], [0, 0, 20]],
        },
    ]
}
SEED_RAYS = {
    "rays": [
        {"origin": [32, 52, 0], "direction": [0, 0, 1]},
        {"origin": [32, 58, 0], "direction": [0, 0, 1]},
    ]
}


def test_cast_reports_the_seed_in_full_precision(tmp_path):
    prims = write_json(tmp_path / "p.json", SEED_PRIMITIVES)
    rays = write_json(tmp_path / "r.json", SEED_RAYS)
    out = tmp_path / "report.json"
    done = run_cli("cast", prims, "--rays", rays, "--bounds", "exercise", "--report", out)
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert report["format"] == "analytic-raycast-report/4" and report["blender"] is None
    assert report["bounds"] == "exercise"
    rects = {o["name"]: o["rect"] for o in report["objects"]}
    assert rects["Cylinder 1"] == [10, 60, 40, 60]
    ray1, ray2 = report["rays"]
    assert ray1["candidates"] == ["Cylinder 1", "Cylinder 2", "Box 2"]
    assert [h["object"] for h in ray1["hits"]] == ["Box 2", "Cylinder 1"]
    cyl = ray1["hits"][1]
    assert cyl["t"] == 50 - np.sqrt(96)  # bit for bit: the report keeps every digit
    assert cyl["normal"][2] == pytest.approx(-2 * np.sqrt(6) / 5, abs=1e-15)
    assert ray2["hits"][0]["normal"] == pytest.approx([0, 0.8, -0.6], abs=1e-15)
    assert report["summary"]["pairs_culled"] == 5 and report["summary"]["passed"]


def test_validate_a_saved_scene_leaves_it_untouched(tmp_path):
    import bpy

    from addon.analytic.seed import seed_shapes
    from addon.blender.build import add_object
    from addon.blender.files import quiet, save_copy

    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    for shape in seed_shapes():
        add_object(shape)
    bpy.ops.mesh.primitive_monkey_add(location=(0, 0, 0))
    scene = tmp_path / "seed.blend"
    save_copy(scene)
    digest = hashlib.sha256(scene.read_bytes()).hexdigest()
    rays = write_json(tmp_path / "r.json", SEED_RAYS)
    out = tmp_path / "report.json"
    done = run_cli("validate", scene, "--rays", rays, "--report", out)
    assert done.returncode == 0, done.stderr
    assert hashlib.sha256(scene.read_bytes()).hexdigest() == digest
    assert not list(tmp_path.glob("*.blend1"))
    report = json.loads(out.read_text())
    assert report["blender"] == bpy.app.version_string
    kinds = {o["name"]: o["kind"] for o in report["objects"]}
    assert kinds["Suzanne"] == "unsupported" and kinds["Cylinder 1"] == "cylinder"
    assert [r["agree"] for r in report["rays"]] == [True, True]
    assert report["rays"][1]["ray_cast"]["object"] == "Cylinder 1"
    # Refuses to overwrite the scene it reads, and leaves it alone.
    done = run_cli("validate", scene, "--rays", rays, "--report", scene)
    assert done.returncode == 2 and "overwrite" in done.stderr
    assert hashlib.sha256(scene.read_bytes()).hexdigest() == digest


def test_validate_exits_1_when_ray_cast_disagrees(tmp_path):
    import bmesh
    import bpy

    from addon.blender.files import quiet, save_copy

    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=2)
    bm = bmesh.new()
    bm.from_mesh(bpy.context.object.data)
    for face in bm.faces:
        face.normal_flip()
    bm.to_mesh(bpy.context.object.data)
    scene = tmp_path / "flipped.blend"
    save_copy(scene)
    rays = write_json(
        tmp_path / "r.json", {"rays": [{"origin": [0, 0, -9], "direction": [0, 0, 3]}]}
    )
    done = run_cli("validate", scene, "--rays", rays, "--report", tmp_path / "o.json")
    assert done.returncode == 1, done.stderr
    report = json.loads((tmp_path / "o.json").read_text())
    assert report["summary"]["flipped"] == 1 and not report["summary"]["passed"]


def bad_cases(tmp_path):
    prims = write_json(tmp_path / "p.json", SEED_PRIMITIVES)
    rays = write_json(tmp_path / "r.json", SEED_RAYS)
    text = tmp_path / "notes.txt"
    text.write_text("not json {")
    corrupt = tmp_path / "corrupt.blend"
    corrupt.write_bytes(b"BLENDER-v500" + b"\x00garbage" * 40)
    notblend = tmp_path / "image.blend"
    notblend.write_bytes(b"\x89PNG\r\n" + bytes(100))

    def rays_with(ray):
        return write_json(tmp_path / f"r{abs(hash(json.dumps(ray)))}.json", {"rays": [ray]})

    def raw(name, content):
        path = tmp_path / f"{name}.json"
        path.write_text(content)
        return path

    def prims_with(obj):
        return write_json(tmp_path / f"p{abs(hash(json.dumps(obj)))}.json", {"objects": [obj]})

    out = tmp_path / "out.json"
    return out, [
        (["cast", tmp_path / "missing.json", "--rays", rays], "not found"),
        (["cast", text, "--rays", rays], "not valid JSON"),
        (["cast", prims, "--rays", text], "not valid JSON"),
        (
            ["cast", prims, "--rays", rays_with({"origin": [0, 0, 0], "direction": [0, 0, 0]})],
            "direction is zero",
        ),
        (
            ["cast", prims, "--rays", rays_with({"origin": [0, 0, 0], "direction": [0, 0, 1e999]})],
            "not finite",
        ),
        (
            ["cast", prims, "--rays", rays_with({"origin": [0, "x", 0], "direction": [0, 0, 1]})],
            "3 numbers",
        ),
        (["cast", prims, "--rays", write_json(tmp_path / "e.json", {"rays": []})], "empty"),
        (["cast", prims_with({"name": "T", "kind": "torus"}), "--rays", rays], "unknown kind"),
        (
            [
                "cast",
                prims_with({"name": "S", "kind": "sphere", "center": [0, 0, 0], "radius": -1}),
                "--rays",
                rays,
            ],
            "radius",
        ),
        (
            [
                "cast",
                prims_with(
                    {
                        "name": "B",
                        "kind": "box",
                        "apex": [0, 0, 0],
                        "edges": [[1, 0, 0], [2, 0, 0], [0, 0, 1]],
                    }
                ),
                "--rays",
                rays,
            ],
            "degenerate",
        ),
        (["cast", prims, "--rays", rays, "--bounds", "loose"], "invalid choice"),
        (["cast", prims], "required"),
        # Hostile files: numbers no double holds, nesting deeper than a parser goes, values
        # outside the range the arithmetic supports, outputs that cannot be written.
        (
            [
                "cast",
                prims,
                "--rays",
                raw(
                    "huge",
                    '{"rays": [{"origin": [1' + "0" * 400 + ', 0, 0], "direction": [0, 0, 1]}]}',
                ),
            ],
            "too large for a double",
        ),
        (
            [
                "cast",
                raw(
                    "hugep",
                    '{"objects": [{"name": "S", "kind": "sphere", "center": [0, 0, '
                    '0], "radius": 1' + "0" * 400 + "}]}",
                ),
                "--rays",
                rays,
            ],
            "too large for a double",
        ),
        (["cast", raw("deep", "[" * 100_000 + "]" * 100_000), "--rays", rays], "nested too deeply"),
        (
            [
                "cast",
                prims_with({"name": "S", "kind": "sphere", "center": [0, 0, 0], "radius": 1e300}),
                "--rays",
                rays,
            ],
            "outside the supported range (1e-100 to 1e+100)",
        ),
        (
            ["cast", prims, "--rays", rays_with({"origin": [1e200, 0, 0], "direction": [0, 0, 1]})],
            "outside the supported range",
        ),
        (["cast", prims, "--rays", rays, "--report", text / "r.json"], "is a file, not a folder"),
        (
            ["cast", prims, "--rays", rays, "--report", "/proc/analytic-raycast.json"],
            "cannot write report",
        ),
        (["validate", tmp_path / "missing.blend", "--rays", rays], "not found"),
        (["validate", notblend, "--rays", rays], "not a .blend file"),
        (["validate", corrupt, "--rays", rays], "cannot open"),
        (
            ["validate", corrupt, "--rays", rays_with({"origin": [0, 0], "direction": [0, 0, 1]})],
            "3 numbers",
        ),
        # The overlays' categories and the mesh trade's targets.
        (["validate", corrupt, "--overlays", "hits,walls"], "unknown overlay category 'walls'"),
        (["validate", corrupt, "--overlays", ","], "unknown overlay category"),
        (["validate", corrupt, "--target-gap", "0"], "must be a finite number > 0"),
        (["validate", corrupt, "--target-gap", "inf"], "must be a finite number > 0"),
        (["validate", corrupt, "--rays", rays, "--target-normal-deg", "180"], "below 180"),
        (["validate", corrupt, "--snapshot-view", "top"], "invalid choice"),
        # Exactly singular axes: numpy's "Singular matrix" named nothing.
        (
            [
                "cast",
                prims_with(
                    {
                        "name": "E",
                        "kind": "ellipsoid",
                        "center": [0, 0, 0],
                        "axes": [[1, 0, 0], [0, 1, 0], [1, 1, 0]],
                    }
                ),
                "--rays",
                rays,
            ],
            "span no volume",
        ),
    ]


def test_every_bad_input_gets_one_line_exit_2_and_no_output(tmp_path):
    out, cases = bad_cases(tmp_path)
    for args, words in cases:
        extra = [] if "required" == words or "--report" in args else ["--report", out]
        done = run_cli(*args, *extra)
        assert done.returncode == 2, (args, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], (args, done.stderr)
        assert "Traceback" not in done.stderr
        assert not out.exists(), args
        assert not list(tmp_path.glob(".out.json*")), "no half-written report left behind"


def test_outputs_that_cannot_be_written_get_one_line_exit_2_and_no_output(tmp_path):
    """A name longer than the file system takes (each output kind), and a folder where
    files cannot be made though every permission test passes as root (/proc): refused
    before any work, in one line, nothing written, the scene untouched."""
    from pathlib import Path

    from helpers.scenes import make_scene

    scene = make_scene(tmp_path / "scene.blend", "PERSP", 3)
    before = hashlib.sha256(scene.read_bytes()).hexdigest()
    long = tmp_path / ("x" * 300)
    out = tmp_path / "out.json"
    cases = [
        ["--report", f"{long}.json"],
        ["--save", f"{long}.blend"],
        ["--junit", f"{long}.xml"],
        ["--images", str(long)],
        ["--html", str(long)],
        ["--report", str(tmp_path / ("y" * 300) / "r.json")],
    ]
    if Path("/proc/self").exists():
        cases += [["--save", "/proc/scene.blend"], ["--junit", "/proc/junit.xml"]]
    for extra in cases:
        report = [] if extra[0] == "--report" else ["--report", out]
        done = run_cli("validate", scene, "--stride", "8", *extra, *report)
        assert done.returncode == 2, (extra, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "cannot write" in lines[0], (extra, done.stderr)
        assert not out.exists() and not list(tmp_path.glob(".*")), extra
    assert hashlib.sha256(scene.read_bytes()).hexdigest() == before


def test_single_precision_only_when_asked(tmp_path):
    prims = write_json(tmp_path / "p.json", SEED_PRIMITIVES)
    rays = write_json(tmp_path / "r.json", SEED_RAYS)
    reports = {}
    for precision in ("double", "single"):
        out = tmp_path / f"{precision}.json"
        extra = [] if precision == "double" else ["--precision", "single"]
        assert run_cli("cast", prims, "--rays", rays, "--report", out, *extra).returncode == 0
        reports[precision] = json.loads(out.read_text())
    assert reports["double"]["precision"] == "double"  # the default, and said so
    assert reports["single"]["precision"] == "single"
    t = [[h["t"] for r in reports[p]["rays"] for h in r["hits"]] for p in ("double", "single")]
    assert t[0] != t[1] and np.allclose(t[0], t[1], rtol=1e-6)


def test_a_byte_order_mark_is_fine(tmp_path):
    prims = tmp_path / "p.json"
    prims.write_bytes(b"\xef\xbb\xbf" + json.dumps(SEED_PRIMITIVES).encode())
    rays = tmp_path / "r.json"
    rays.write_bytes(b"\xef\xbb\xbf" + json.dumps(SEED_RAYS).encode())
    done = run_cli("cast", prims, "--rays", rays, "--report", tmp_path / "o.json")
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "o.json").read_text())["summary"]["hits"] == 2


def test_outputs_honour_the_umask(tmp_path):
    import os
    import stat

    prims = write_json(tmp_path / "p.json", SEED_PRIMITIVES)
    rays = write_json(tmp_path / "r.json", SEED_RAYS)
    for mask, mode in ((0o022, 0o644), (0o077, 0o600), (0o002, 0o664)):
        out = tmp_path / f"o{mask:o}.json"
        old = os.umask(mask)
        try:
            done = run_cli("cast", prims, "--rays", rays, "--report", out)
        finally:
            os.umask(old)
        assert done.returncode == 0, done.stderr
        assert stat.S_IMODE(out.stat().st_mode) == mode


def test_cast_reads_every_kind_and_finds_hits_worked_by_hand(tmp_path):
    objects = [
        {
            "name": "E",
            "kind": "ellipsoid",
            "center": [0, 0, 0],
            "axes": [[2, 0, 0], [0, 1, 0], [0, 0, 1]],
        },
        {
            "name": "C",
            "kind": "cone",
            "c1": [10, 0, 0],
            "c2": [10, 0, 2],
            "radius1": 1,
            "radius2": 0,
        },
        {"name": "P", "kind": "plane", "apex": [20, 0, 0], "edges": [[2, 0, 0], [0, 1, 0]]},
        {"name": "D", "kind": "disc", "center": [35, 0, 0], "normal": [1, 0, 0], "radius": 1},
        {
            "name": "Y",
            "kind": "cylinder",
            "c1": [40, 0, 0],
            "c2": [40, 0, 2],
            "section": [[2, 0, 0], [0, 1, 0]],
            "capped": False,
        },
    ]
    rays = [
        ((0, 0, -5), (0, 0, 1)),  # E's bottom: z = -1, t = 4
        ((10.5, 0, -1), (0, 0, 1)),  # C's base cap: t = 1
        ((7, 0, 1), (1, 0, 0)),  # C's side at radius 1/2: x = 9.5, t = 2.5
        ((21, 0.5, 3), (0, 0, -1)),  # P from above: t = 3
        ((30, 0.3, 0.4), (1, 0, 0)),  # D from behind its normal: t = 5
        ((35, -5, 1), (0, 1, 0)),  # D in its own plane: no hit
        ((37, 0, 1), (1, 0, 0)),  # Y's side at x = 38: t = 1
    ]
    prims = write_json(tmp_path / "p.json", {"objects": objects})
    rays_f = write_json(
        tmp_path / "r.json", {"rays": [{"origin": o, "direction": d} for o, d in rays]}
    )
    out = tmp_path / "o.json"
    done = run_cli("cast", prims, "--rays", rays_f, "--report", out)
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert [o["kind"] for o in report["objects"]] == [
        "ellipsoid",
        "cone",
        "plane",
        "disc",
        "cylinder",
    ]
    assert report["objects"][1]["params"]["radius1"] == 1.0
    assert report["objects"][4]["params"]["section"] == [[2, 0, 0], [0, 1, 0]]
    first = [r["hits"][0] if r["hits"] else None for r in report["rays"]]
    expect = [
        ("E", 4, (0, 0, -1)),
        ("C", 1, (0, 0, -1)),
        ("C", 2.5, (-2 / np.sqrt(5), 0, 1 / np.sqrt(5))),
        ("P", 3, (0, 0, 1)),
        ("D", 5, (-1, 0, 0)),
        None,
        ("Y", 1, (-1, 0, 0)),
    ]
    for hit, want in zip(first, expect, strict=True):
        if want is None:
            assert hit is None
            continue
        assert hit["object"] == want[0]
        assert hit["t"] == pytest.approx(want[1], rel=1e-15)
        np.testing.assert_allclose(hit["normal"], want[2], atol=1e-15)
