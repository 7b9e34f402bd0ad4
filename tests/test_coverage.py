"""Every verdict says how much of what Blender's ray casting stops on it checked: the last
line, the report, the summary, JUnit and the HTML page; --min-coverage fails a file that
checks less, and a file below half says so even under --quiet."""

from __future__ import annotations

import json
import re

import bpy
from helpers.cli import run_cli
from helpers.scenes import look_at
from junitparser import Failure, JUnitXml

from addon.blender.files import quiet, save_copy


def scene(path, monkey_size: float):
    """A UV sphere and Suzanne side by side: the sphere is checked, Suzanne is not."""
    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.8, location=(-1.2, 0, 0))
    bpy.ops.mesh.primitive_monkey_add(size=monkey_size, location=(1.2, 0, 0))
    look_at(bpy.context.scene, (0, -9, 1), (0, 0, 0), size=(96, 64))
    save_copy(path)
    return path


def test_the_last_line_and_the_report_say_the_coverage_and_the_engine(tmp_path):
    path = scene(tmp_path / "a.blend", 1.6)
    for engine, words in (("bvh", "Blender's BVH"), ("ray_cast", "Scene.ray_cast")):
        out = tmp_path / f"{engine}.json"
        done = run_cli("validate", path, "--report", out, "--compare", engine)
        assert done.returncode == 0, done.stderr
        cov = json.loads(out.read_text())["summary"]["coverage"]
        assert cov["checked"] + cov["not_checked"] == cov["ray_cast_hits"] > 500
        assert [c["object"] for c in cov["causes"]] == ["Suzanne"]
        assert "not a sphere" in cov["causes"][0]["reason"]
        line = done.stdout.strip().splitlines()[-1]
        assert f"0 disagree with {words}; checked {cov['share']:.1%} of the " in line, line
        assert f"{cov['ray_cast_hits']:,} rays Blender stops on" in line, line


def test_min_coverage_fails_a_file_that_checks_less_naming_the_causes(tmp_path):
    path = scene(tmp_path / "a.blend", 1.6)
    out = tmp_path / "r.json"
    done = run_cli("validate", path, "--report", out, "--min-coverage", "95%", "--junit",
                   tmp_path / "j.xml", "--quiet")  # fmt: skip
    assert done.returncode == 1, done.stderr
    summary = json.loads(out.read_text())["summary"]
    share = summary["coverage"]["share"]
    assert summary["status"] == "failed" and summary["disagreements"] == 0 and share < 0.95
    (failure,) = summary["failures"]
    assert (
        failure.startswith(f"coverage {share:.1%} of the ")
        and "below --min-coverage 95.0%" in failure
    )
    assert "largest causes: Suzanne (not a sphere" in failure
    (case,) = list(list(JUnitXml.fromfile(str(tmp_path / "j.xml")))[0])
    (result,) = case.result
    assert isinstance(result, Failure) and result.message.startswith(failure)
    # Met, the same file passes.
    done = run_cli("validate", path, "--report", out, "--min-coverage", "0.3", "--quiet")
    assert done.returncode == 0, done.stderr
    assert run_cli("validate", path, "--report", out, "--min-coverage", "1.5").returncode == 2


def test_a_file_that_checks_less_than_half_says_so_even_quietly(tmp_path):
    path = scene(tmp_path / "a.blend", 4.0)
    done = run_cli("validate", path, "--report", tmp_path / "r.json", "--quiet")
    assert done.returncode == 0, done.stderr
    said = [line for line in done.stderr.splitlines() if "coverage: only" in line]
    assert len(said) == 1 and "largest causes: Suzanne" in said[0], done.stderr


def test_the_batch_summary_junit_and_page_carry_the_coverage(tmp_path):
    files = [scene(tmp_path / "s" / f"{k}.blend", size) for k, size in (("a", 1.6), ("b", 1.0))]
    out = tmp_path / "out"
    done = run_cli("validate", *files, "--report", f"{out}/r/", "--junit", out / "j.xml",
                   "--html", out / "h")  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "r/summary.json").read_text())
    t = summary["totals"]
    hits = sum(f["ray_cast_hits"] for f in summary["files"])
    assert t["checked_rays"] == sum(f["checked_rays"] for f in summary["files"])
    assert t["coverage"] == t["checked_rays"] / hits
    assert f"{t['coverage']:.1%} of Blender's {hits:,} hits checked" in done.stdout
    suite = list(JUnitXml.fromfile(str(out / "j.xml")))[0]
    for case in suite:
        entry = next(f for f in summary["files"] if f["file"].endswith(case.name))
        assert f"checked {entry['coverage']:.1%} of the " in case.system_out
    page = (out / "h/index.html").read_text()
    assert '["coverage", "Coverage", "share"]' in page
    data = json.loads(re.search(r'<script id="data" type="application/json">(.*?)</script>',
                                page).group(1))  # fmt: skip
    assert sorted(r["coverage"] for r in data["files"]) == sorted(
        f["coverage"] for f in summary["files"]
    )
    assert all(
        any(p["key"] == "coverage" and p["src"] for p in r["pictures"]) for r in data["files"]
    )
