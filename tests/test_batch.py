"""Headless batch validation: many files, bad ones among them, workers, pictures, merge."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import bpy
import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import make_scene, without_timings

from addon.blender.files import quiet, save_copy
from addon.blender.snapshot import read_png


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    d = tmp_path_factory.mktemp("scenes")
    out = {
        "ortho": make_scene(d / "ortho.blend", "ORTHO", 1),
        "persp": make_scene(d / "persp.blend", "PERSP", 2),
        "flipped": make_scene(d / "flipped.blend", "PERSP", 3, flipped=True),
    }
    (d / "corrupt.blend").write_bytes(b"BLENDER-v500" + b"\x01junk" * 64)
    out["corrupt"] = d / "corrupt.blend"
    out["missing"] = d / "missing.blend"
    return out


def load(path: Path) -> dict:
    return json.loads(path.read_text())


def test_several_files_with_a_corrupt_and_a_missing_one(scenes, tmp_path):
    files = [scenes[k] for k in ("ortho", "persp", "corrupt", "missing")]
    out, img = tmp_path / "reports", tmp_path / "images"
    done = run_cli("validate", *files, "--report", f"{out}/", "--images", img)
    assert done.returncode == 2  # bad input among the files: recorded, the others ran
    progress = done.stderr.splitlines()
    assert progress[0].startswith("[1/4]") and "about" in progress[0]
    assert any("scene file not found" in line for line in progress)
    summary = load(out / "summary.json")
    status = {Path(f["file"]).name: f["status"] for f in summary["files"]}
    assert status == {
        "ortho.blend": "passed",
        "persp.blend": "passed",
        "corrupt.blend": "error",
        "missing.blend": "error",
    }
    assert summary["totals"]["errors"] == 2 and not summary["passed"]
    for name in ("ortho", "persp"):
        report = load(out / f"{name}.json")
        assert report["format"] == "analytic-raycast-report/4"
        assert report["summary"]["rays"] == 72 * 48
        assert report["parallel"] == (name == "ortho")
        # Many rays: a sample is listed, every object carries its statistics.
        assert report["rays_listed"]["all"] is False and len(report["rays"]) <= 1100
        obj = next(o for o in report["objects"] if o["kind"] == "sphere")
        assert (
            obj["surface_error_p99"]
            <= obj["max_surface_error"]
            <= obj["deviation"]["surface"] + 1e-3
        )
        check_images(report, img / name)
    # merge of the per-file reports is the summary of the multi-file run: given one by one,
    # or as the folder itself (its summary skipped, and replaced), as the README says.
    merged = out / "merged.json"
    done = run_cli("merge", *[out / f"{Path(f).stem}.json" for f in files], "--out", merged)
    assert done.returncode == 2 and load(merged) == summary
    merged.unlink()
    for args in ([out], sorted(out.glob("*.json"))):
        done = run_cli("merge", *args, "--out", out / "summary.json")
        assert done.returncode == 2, done.stderr
        assert load(out / "summary.json") == summary


def check_images(report: dict, folder: Path) -> None:
    """The PNGs open, have the grid's size, and their pixels say what the report says."""
    maps = report["images"]["maps"]
    assert set(maps) == {
        "normal",
        "depth",
        "object_id",
        "hit_mask",
        "coverage",
        "surface_diff",
        "normal_diff",
    }
    pictures = {k: read_png(folder / f"{k}.png")[::-1] for k in maps}  # row 0 at the top
    for pic in pictures.values():
        assert pic.shape == (48, 72, 4)
    hits = [r for r in report["rays"] if r["hits"]]
    misses = [r for r in report["rays"] if not r["hits"]]
    assert hits and misses
    palette = maps["object_id"]["palette"]
    for ray in hits:
        row, col = ray["pixel"]
        nearest = ray["hits"][0]
        decoded = pictures["normal"][row, col, :3] * 2 - 1
        np.testing.assert_allclose(decoded, nearest["normal"], atol=2.5 / 255)
        np.testing.assert_allclose(
            pictures["object_id"][row, col, :3], palette[nearest["object"]], atol=1 / 255
        )
        assert pictures["hit_mask"][row, col, 0] == 1
        near, far = maps["depth"]["near"], maps["depth"]["far"]
        grey = 0.1 + 0.9 * (far - nearest["t"]) / (far - near)
        assert pictures["depth"][row, col, 0] == pytest.approx(grey, abs=1 / 255)
    for ray in misses:
        row, col = ray["pixel"]
        assert (
            pictures["hit_mask"][row, col, 0] == 0 and pictures["normal"][row, col, :3].max() == 0
        )


def test_jobs_2_gives_the_reports_of_jobs_1(scenes, tmp_path):
    files = [scenes[k] for k in ("ortho", "persp", "flipped")]
    runs = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        done = run_cli("validate", *files, "--report", f"{out}/", "--jobs", jobs, "--quiet")
        assert done.returncode == 1  # the flipped file fails
        assert done.stderr == ""  # --quiet
        runs[jobs] = {p.name: without_timings(load(p)) for p in out.glob("*.json")}
    assert runs[1] == runs[2]
    flipped = runs[1]["flipped.json"]["summary"]
    assert flipped["flipped"] > 0 and not flipped["passed"]


def test_outputs_never_overwrite_an_input(scenes, tmp_path):
    scene = scenes["ortho"]
    digest = hashlib.sha256(scene.read_bytes()).hexdigest()
    for args in (
        ["--report", scene],
        ["--report", tmp_path / "r.json", "--save", scene],
        ["--report", tmp_path / "r.json", "--save", f"{scene.parent}/"],  # scene.parent/ortho.blend
    ):
        done = run_cli("validate", scene, *args)
        assert done.returncode == 2 and "overwrite" in done.stderr, args
        assert len(done.stderr.strip().splitlines()) == 1
    assert hashlib.sha256(scene.read_bytes()).hexdigest() == digest
    assert not (tmp_path / "r.json").exists()


def test_save_compare_none_stride_and_tolerance(scenes, tmp_path):
    scene = scenes["persp"]
    saved = tmp_path / "with-overlays.blend"
    out = tmp_path / "r.json"
    done = run_cli(
        "validate",
        scene,
        "--report",
        out,
        "--save",
        saved,
        "--compare",
        "none",
        "--stride",
        "4",
        "--resolution",
        "40",
        "30",
    )
    assert done.returncode == 0, done.stderr
    report = load(out)
    assert report["summary"]["rays"] == 10 * 8 and report["summary"]["ray_cast_hits"] is None
    assert all(r["ray_cast"] is None for r in report["rays"])
    assert report["rays"][1]["pixel"] == [0, 4]
    with quiet():
        bpy.ops.wm.open_mainfile(filepath=str(saved))
    assert {"Rays", "Normals", "Markers"} <= {o.name for o in bpy.data.objects}
    # A pipeline demanding more accuracy than the meshes have: the file fails.
    done = run_cli("validate", scene, "--report", out, "--tolerance-surface", "1e-6", "--quiet")
    assert done.returncode == 1
    report = load(out)
    assert report["summary"]["disagreements"] > 0
    # Blender's hit too far behind the exact surface is said so, with the distances.
    reasons = [r["reason"] for r in report["rays"] if r["status"] == "disagree"]
    behind = [r for r in reasons if "behind its exact surface (allowed " in r]
    assert behind and not any(
        " is in front" in r and r.split()[2] in r.split(" but ")[1] for r in reasons
    ), reasons[:3]


def test_blender_c_command_shares_the_parser(scenes, tmp_path):
    import addon
    from addon.blender.ui import registration

    addon.register()
    try:
        assert "cli" in registration._handles
        cli = registration._cli  # what `blender -c analytic_raycast ...` calls
        out = tmp_path / "r.json"
        assert cli(["validate", str(scenes["ortho"]), "--report", str(out), "--quiet"]) == 0
        assert load(out)["summary"]["passed"]
        assert cli(["validate", str(scenes["ortho"]), "--report", str(out), "--jobs", "2"]) == 2
        assert cli(["validate", "--report", str(out)]) == 2
    finally:
        addon.unregister()
    assert "cli" not in registration._handles


def test_outputs_are_named_by_path_so_they_never_collide(scenes, tmp_path):
    """a/scene.blend, b/scene.blend and scene-2.blend: three reports, three folders of
    images, three copies, named by their paths under the root."""
    import os
    import shutil
    import stat

    src = tmp_path / "src"
    for rel in ("a/scene.blend", "b/scene.blend", "scene-2.blend"):
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(scenes["ortho" if rel.startswith("a") else "persp"], src / rel)
    files = [src / "a/scene.blend", src / "b/scene.blend", src / "scene-2.blend"]
    out, img, saved = tmp_path / "reports", tmp_path / "images", tmp_path / "copies"
    old = os.umask(0o022)
    try:
        done = run_cli(
            "validate",
            *files,
            "--report",
            f"{out}/",
            "--images",
            img,
            "--save",
            f"{saved}/",
            "--stride",
            "6",
            "--quiet",
        )
    finally:
        os.umask(old)
    assert done.returncode == 0, done.stderr
    names = ("a/scene", "b/scene", "scene-2")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*.json")) == sorted(
        [f"{n}.json" for n in names] + ["summary.json"]
    )
    summary = load(out / "summary.json")
    assert [f["report"] for f in summary["files"]] == [f"{n}.json" for n in names]
    assert [Path(f["file"]) for f in summary["files"]] == [f.resolve() for f in files]
    assert load(out / "a/scene.json")["parallel"] and not load(out / "b/scene.json")["parallel"]
    for n in names:
        assert (img / n / "hit_mask.png").is_file() and (saved / f"{n}.blend").is_file()
    # Readable by others (CI collectors): 0666 less the umask, whatever made the file.
    written = [p for d in (out, img, saved) for p in d.rglob("*") if p.is_file()]
    assert written and {stat.S_IMODE(p.stat().st_mode) for p in written} == {0o644}
    # The same names when the files are split into runs, given the same root.
    done = run_cli("validate", files[1], "--report", f"{tmp_path}/one/", "--root", src, "--quiet")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "one/b/scene.json").is_file()
    done = run_cli("validate", scenes["ortho"], "--report", f"{tmp_path}/x/", "--root", src)
    assert done.returncode == 2 and "is not under --root" in done.stderr


def test_nothing_to_check_is_said_and_counted_apart(tmp_path):
    """Only Suzanne, or only a camera: exit 0, one line on stderr (with --quiet too), the
    status "skipped", no ray_cast spent on rays that cannot find anything to compare."""
    paths = {}
    for what in ("suzanne", "camera"):
        with quiet():
            bpy.ops.wm.read_factory_settings(use_empty=True)
        if what == "suzanne":
            bpy.ops.mesh.primitive_monkey_add()
        data = bpy.data.cameras.new("Cam")
        cam = bpy.data.objects.new("Cam", data)
        bpy.context.scene.collection.objects.link(cam)
        cam.location, cam.rotation_euler = (0, -8, 0), (np.pi / 2, 0, 0)
        bpy.context.scene.camera = cam
        bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 640, 480
        paths[what] = tmp_path / f"{what}.blend"
        save_copy(paths[what])
    for what, path in paths.items():
        out = tmp_path / f"{what}.json"
        done = run_cli("validate", path, "--report", out, "--quiet")
        assert done.returncode == 0, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "nothing to check" in lines[0], done.stderr
        report = load(out)
        s = report["summary"]
        assert s["status"] == "skipped" and s["checked"] is False and s["passed"] is True
        assert s["ray_cast_hits"] is None and "ray_cast" not in report["timings_s"]
        assert any(w.startswith("nothing to check") for w in report["warnings"])
    scene = make_scene(tmp_path / "real.blend", "ORTHO", 4)
    done = run_cli("validate", *paths.values(), scene, "--report", f"{tmp_path}/all/")
    assert done.returncode == 0
    assert sum("nothing to check" in line for line in done.stderr.splitlines()) >= 2
    t = load(tmp_path / "all/summary.json")["totals"]
    assert (t["files"], t["checked"], t["passed"], t["skipped"], t["errors"]) == (3, 1, 1, 2, 0)


def test_scene_picks_one_scene_of_a_file(tmp_path):
    make_scene(tmp_path / "two.blend", "PERSP", 5)
    with quiet():
        bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "two.blend"))
    other = bpy.data.scenes.new("Other")
    other.view_layers[0].name = "Other layer"
    other.camera = bpy.data.objects["Cam"]
    other.collection.objects.link(bpy.data.objects["Cam"])
    other.render.resolution_x, other.render.resolution_y = 30, 20
    save_copy(tmp_path / "two.blend")
    reports = {}
    for name in (None, "Other"):
        out = tmp_path / f"{name}.json"
        done = run_cli(
            "validate",
            tmp_path / "two.blend",
            "--report",
            out,
            *(["--scene", name] if name else []),
        )
        assert done.returncode == 0, done.stderr
        reports[name] = load(out)
    assert reports[None]["source"]["scene"] == "Scene"
    assert reports["Other"]["source"]["scene"] == "Other"
    # The view layer checked is the scene's own, and said so.
    assert reports["Other"]["source"]["view_layer"] == "Other layer"
    assert reports[None]["source"]["view_layer"] == "ViewLayer"
    assert reports["Other"]["summary"]["rays"] == 30 * 20 and reports["Other"]["objects"] == []
    done = run_cli(
        "validate", tmp_path / "two.blend", "--report", tmp_path / "x.json", "--scene", "Missing"
    )
    assert done.returncode == 2 and "no scene named 'Missing'" in done.stderr


def test_a_file_blender_crashes_on_is_an_error_entry_even_with_one_job(scenes, tmp_path):
    """A file that kills its process (SIGSEGV, as Blender does rendering an empty point
    cloud in Workbench for --images, now and then: no Python code can catch it). With
    several files and one job each runs in a worker, so that file is an error entry and
    the others are still checked (the run died with it, no summary: a new user's trial)."""
    crash = tmp_path / "crash.blend"
    crash.write_bytes(scenes["persp"].read_bytes())
    out = tmp_path / "reports"
    site = Path(__file__).parent / "helpers" / "crash_site"
    done = run_cli(
        "validate", crash, scenes["ortho"], "--report", f"{out}/", "--quiet", path=(site,)
    )
    assert done.returncode == 2, done.stderr
    entries = {Path(e["file"]).name: e for e in load(out / "summary.json")["files"]}
    assert entries["crash.blend"]["status"] == "error"
    assert entries["crash.blend"]["reason"].startswith(f"Blender crashed on {crash}")
    assert entries["ortho.blend"]["status"] == "passed"
    reason = entries["crash.blend"]["reason"]
    assert done.stderr.strip().splitlines() == [f"analytic-raycast: {reason}"]
