"""What CI reads: the JUnit file (read back with junitparser) and the HTML report (loaded
from disk in headless Chromium), both checked against summary.json and the reports."""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import ROOT, run_cli
from junitparser import Error, Failure, JUnitXml, Skipped

sys.path.insert(0, str(ROOT / "tools"))
import html_shot  # noqa: E402  (the README picture's batch: the same page is tested here)
from helpers import chromium  # noqa: E402

RANK = {"failed": 0, "error": 1, "passed": 2, "skipped": 3}
MAPS = {"normal", "depth", "object_id", "hit_mask", "coverage", "surface_diff", "normal_diff"}


def load(path: Path) -> dict:
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """The sample batch validated with --html and --junit: (its folder, the files)."""
    tmp = tmp_path_factory.mktemp("ci")
    files = html_shot.sample_scenes(tmp / "scenes")
    done = html_shot.validate(files, tmp / "out")
    assert done.returncode == 2, done.stderr  # an unreadable file among them
    return tmp / "out", files


def worst_first(report: dict) -> list[dict]:
    """The report's disagreeing rays, farthest from the exact surface first."""
    bad = [r for r in report["rays"] if r["status"] == "disagree"]

    def badness(ray: dict) -> tuple[float, float]:
        surface = ray["surface_error"]
        return (float("inf") if surface is None else surface), ray["normal_error_deg"] or 0.0

    return sorted(bad, key=badness, reverse=True)


def test_junit_counts_and_cases_match_the_summary(batch):
    out, _ = batch
    summary = load(out / "reports/summary.json")
    t = summary["totals"]
    xml = JUnitXml.fromfile(str(out / "junit.xml"))
    (suite,) = list(xml)
    assert (
        (suite.tests, suite.failures, suite.errors, suite.skipped)
        == (t["files"], t["failed"], t["errors"], t["skipped"])
        == (5, 1, 1, 1)
    )
    cases = {(c.classname, c.name): c for c in suite}
    assert len(cases) == t["files"]
    for entry in summary["files"]:
        path = Path(entry["file"])
        case = cases[(str(path.parent), path.name)]
        results = list(case.result)
        report = load(out / "reports" / entry["report"])
        if entry["status"] == "passed":
            assert results == []
            assert case.time == pytest.approx(report["timings_s"]["total"], abs=1e-3)
        elif entry["status"] == "error":
            assert [type(r) for r in results] == [Error] and results[0].message == entry["reason"]
        elif entry["status"] == "skipped":
            assert [type(r) for r in results] == [Skipped]
            assert results[0].message.startswith(
                "nothing to check: no primitive (a sphere, ellipsoid"
            )
        else:
            assert [type(r) for r in results] == [Failure]
            message = results[0].message
            # First the mesh's own defect (every face of the sphere turned inward), then the
            # rays' counts.
            assert message.startswith("Sphere.002: all of its 960 faces point inward"), message
            assert (
                f"; {entry['disagreements']:,} of {entry['rays']:,} rays disagree with "
                f"Blender's BVH ({entry['flipped']:,} flipped, {entry['silhouette']:,} "
                "silhouette)"
            ) in message, message
            # And what the verdict covered: the share of Blender's hits checked.
            assert message.endswith(
                f"checked {entry['coverage']:.1%} of the {entry['ray_cast_hits']:,} rays "
                "Blender stops on"
            ), message
            # The worst ray: its pixel and both answers' objects, as the report lists it.
            worst = worst_first(report)[0]
            row, col = worst["pixel"]
            obj = worst["ray_cast"]["object"]
            assert (
                f"worst: pixel [{row}, {col}] (ray {worst['index']}): analytic "
                f"{worst['hits'][0]['object']}, ray_cast {obj}: {worst['reason']}"
            ) in message
            lines = results[0].text.splitlines()
            assert (
                len(lines) == 21
                and lines[-1] == f"... and {entry['disagreements'] - 20:,} more: see the report"
            )


def test_merge_gives_the_same_junit_and_a_single_file_one_case(batch, tmp_path):
    out, files = batch
    merged = tmp_path / "merged.xml"
    done = run_cli(
        "merge", out / "reports", "--out", out / "reports/summary.json", "--junit", merged
    )
    assert done.returncode == 2, done.stderr
    assert merged.read_bytes() == (out / "junit.xml").read_bytes()
    one = tmp_path / "one.xml"
    done = run_cli("validate", files[0], "--report", tmp_path / "r.json", "--junit", one)
    assert done.returncode == 0, done.stderr
    (suite,) = list(JUnitXml.fromfile(str(one)))
    assert suite.tests == 1 and suite.failures == suite.errors == suite.skipped == 0
    (case,) = list(suite)
    assert (case.classname, case.name) == (str(files[0].parent), files[0].name)


def test_junit_and_html_outputs_are_checked_before_any_work(batch, tmp_path):
    _, files = batch
    blocker = tmp_path / "file"
    blocker.write_text("")
    (tmp_path / "taken/index.html").mkdir(parents=True)
    for args, why in (
        (["--junit", blocker / "j.xml"], "cannot write JUnit file"),
        (["--html", blocker], "cannot write HTML report"),
        (["--junit", files[0]], "refusing to overwrite an input file"),
        (["--html", tmp_path / "taken"], "HTML report path is a folder"),
        (["--html", tmp_path / "h", "--images", blocker], "cannot write images"),
    ):
        done = run_cli("validate", files[0], "--report", tmp_path / "r.json", *args)
        assert done.returncode == 2, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and why in done.stderr, done.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["file", "index.html", "taken"]
    done = run_cli("merge", tmp_path, "--out", tmp_path / "s.json", "--junit", blocker / "j.xml")
    assert done.returncode == 2 and "cannot write JUnit file" in done.stderr


def test_merge_refuses_a_malformed_report_in_one_line_and_writes_nothing(batch, tmp_path):
    out, _ = batch
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    shutil.copytree(out / "html", tmp_path / "html")  # its maps: beside, as the reports name them
    (reports / "summary.json").unlink()
    passed = reports / "shots/ortho.json"
    good = load(passed)
    for bad in (
        {"summary": {**good["summary"], "rays": "many"}},
        {"warnings": 5},
        {"source": {**good["source"], "file": 3}},
    ):
        passed.write_text(json.dumps({**good, **bad}))
        done = run_cli(
            "merge",
            reports,
            "--out",
            tmp_path / "s.json",
            "--junit",
            tmp_path / "j.xml",
            "--html",
            tmp_path / "h",
        )
        assert done.returncode == 2, done.stderr + done.stdout
        lines = done.stderr.strip().splitlines()
        assert (
            len(lines) == 1 and "shots/ortho.json: not a usable analytic-raycast report" in lines[0]
        ), (bad, done.stdout)
        assert not any(
            p.exists() for p in (tmp_path / "s.json", tmp_path / "j.xml", tmp_path / "h")
        )
    # A picture that is gone (or no path at all) is named on the page, not shown.
    good["images"]["maps"]["normal"]["file"] = str(tmp_path / "gone.png")
    good["images"]["maps"]["depth"]["file"] = "bad\u0000path.png"
    passed.write_text(json.dumps(good))
    done = run_cli(
        "merge",
        reports,
        "--out",
        tmp_path / "s.json",
        "--html",
        tmp_path / "h",
        "--images",
        tmp_path / "html",
    )
    assert done.returncode == 2, done.stderr  # the unreadable file among them
    data = json.loads(
        re.search(
            r'<script id="data" type="application/json">(.*?)</script>',
            (tmp_path / "h/index.html").read_text(),
        ).group(1)
    )
    row = next(f for f in data["files"] if f["report"] == "reports/shots/ortho.json")
    pictures = {p["key"]: p["src"] for p in row["pictures"]}
    assert pictures["normal"] is None and pictures["depth"] is None
    assert pictures["object_id"] and (tmp_path / "h" / pictures["object_id"]).is_file()


class Dom(HTMLParser):
    """The parts of the report page the tests read: the files table's rows (cells by
    column key), the detail's pictures, legend and rays, every src and href."""

    def __init__(self, text: str):
        super().__init__()
        self.rows, self.rays, self.pictures, self.objects, self.links = [], [], {}, [], []
        self.page, self.detail = None, None
        self._cell, self._in_page, self._map, self._ray = None, False, None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a:
                self.links.append(a[key])
        if tag == "tr" and "data-i" in a:
            self.rows.append(
                {
                    "i": int(a["data-i"]),
                    "status": a["data-status"],
                    "chosen": "chosen" in (a.get("class") or ""),
                }
            )
        elif tag == "td" and "data-key" in a:
            self._cell = a["data-key"]
            self.rows[-1][self._cell] = ""
        elif tag == "tr" and "data-ray" in a:
            self.rays.append(int(a["data-ray"]))
        elif tag == "section" and a.get("id") == "detail":
            self.detail = int(a["data-i"]) if "data-i" in a else None
        elif tag == "figure":
            self._map = a["data-map"]
            self.pictures[self._map] = None
        elif tag == "img" and self._map:
            self.pictures[self._map] = a.get("data-ok")
        elif tag == "div" and "data-object" in a:
            self.objects.append(a["data-object"])
        elif tag == "span" and a.get("id") == "page":
            self._in_page = True

    def handle_endtag(self, tag):
        if tag == "td":
            self._cell = None
        elif tag == "figure":
            self._map = None

    def handle_data(self, data):
        if self._cell:
            self.rows[-1][self._cell] += data
        if self._in_page:
            self.page, self._in_page = data, False


def expected_order(entries: list[dict], key: str = "status", desc: bool = False) -> list[dict]:
    """The page's order: failures first by default; by a column, files without a value last
    and ties in the default order."""

    def default(e):
        return (RANK[e["status"]], e["file"])

    if key == "status":
        return sorted(entries, key=lambda e: (RANK[e["status"]] * (-1 if desc else 1), e["file"]))
    have = sorted((e for e in entries if e.get(key) is not None), key=default)
    have = sorted(have, key=lambda e: e[key], reverse=desc)  # stable: ties keep the default
    return have + sorted((e for e in entries if e.get(key) is None), key=default)


def check_row(row: dict, entry: dict, under: str) -> None:
    assert row["file"] == os.path.relpath(entry["file"], under)
    assert row["status"] == entry["status"]
    for key in ("rays", "hits", "disagreements", "silhouette", "flipped"):
        value = entry.get(key)
        assert row[key] == ("\u2013" if value is None else f"{value:,}"), key
    for key in ("max_surface_error", "max_normal_error_deg"):
        value = entry.get(key)
        if value is None:
            assert row[key] == "\u2013"
        else:
            assert float(row[key]) == pytest.approx(value, rel=5e-3), key


def browser():
    if chromium.executable() is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: .ci/run installs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")


@pytest.mark.main_only
def test_html_report_in_chromium(batch, tmp_path):
    browser()
    out, _ = batch
    summary = load(out / "reports/summary.json")
    entries = summary["files"]
    under = os.path.commonpath([str(Path(e["file"]).parent) for e in entries])
    text = (out / "html/index.html").read_text()
    assert not re.search(r"https?:", text.replace("Content-Security-Policy", ""))
    # The folder moves as a whole: the page keeps its pictures.
    moved = tmp_path / "moved"
    shutil.copytree(out / "html", moved)
    page = moved / "index.html"

    dom = Dom(chromium.dump_dom(page))
    want = expected_order(entries)
    assert [r["status"] for r in dom.rows] == [e["status"] for e in want]
    assert [r["status"] for r in dom.rows][:2] == ["failed", "error"]  # failures first
    for row, entry in zip(dom.rows, want, strict=True):
        check_row(row, entry, under)
    assert dom.page == "page 1 of 1 (5 files)"
    # The first file is shown: the failed one, with its maps, legend and worst rays.
    failed = want[0]
    report = load(out / "reports" / failed["report"])
    assert dom.rows[0]["chosen"] and dom.detail == dom.rows[0]["i"]
    # every picture loaded: the maps and the overlay snapshot validate --html wrote
    assert dom.pictures == dict.fromkeys(MAPS | {"snapshot"}, "1")
    assert sorted(dom.objects) == sorted(report["images"]["maps"]["object_id"]["palette"])
    assert dom.rays == [r["index"] for r in worst_first(report)][:100]
    for link in dom.links:
        assert not re.match(r"[a-z]+:", link) and (moved / link).is_file(), link

    # Sorted by a column, a page of two at a time, and filtered.
    for key in ("rays", "max_normal_error_deg", "file"):
        for desc in (False, True):
            dom = Dom(
                chromium.dump_dom(page, f"sort={key}&dir={'desc' if desc else 'asc'}&per=2&page=2")
            )
            want = expected_order(entries, key, desc)[2:4]
            for row, entry in zip(dom.rows, want, strict=True):
                check_row(row, entry, under)
            assert dom.page == "page 2 of 3 (5 files)"
    dom = Dom(chromium.dump_dom(page, "q=props/"))
    assert sorted(r["file"] for r in dom.rows) == ["props/flipped.blend", "props/suzanne.blend"]
    assert dom.page == "page 1 of 1 (2 files of 5)"

    # The screenshot the README shows.
    shot = chromium.screenshot(page, tmp_path / "shot.png", html_shot.WINDOW)
    from addon.blender.snapshot import read_png

    pixels = read_png(shot)
    assert pixels.shape == (html_shot.WINDOW[1], html_shot.WINDOW[0], 4)
    colours = np.unique((pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 200  # text, badges and the maps, not a blank page


@pytest.mark.main_only
def test_merge_html_copies_the_pictures_and_shows_a_snapshot(batch, tmp_path):
    """merge --html: pictures from elsewhere are copied beside the page; a report's overlay
    snapshot (images.snapshot) is shown first when it has one."""
    browser()
    out, _ = batch
    reports, maps = tmp_path / "reports", tmp_path / "maps"
    shutil.copytree(out / "reports", reports)
    shutil.copytree(out / "html", maps)  # the maps, elsewhere than the page to come
    summary = load(reports / "summary.json")
    k, failed = next((k, e) for k, e in enumerate(summary["files"]) if e["status"] == "failed")
    snapshot = maps / "snap.png"

    def moved(original: Path, name: str) -> str:  # a picture's path, now under maps/
        where = (original.parent / name).resolve()  # relative to the report's own folder
        return str(maps / where.relative_to(out / "html"))

    for path in reports.rglob("*.json"):
        report = load(path)
        original = out / "reports" / path.relative_to(reports)
        images = report.get("images") or {}
        for entry in images.get("maps", {}).values():
            entry["file"] = moved(original, entry["file"])
        if images.get("snapshot"):  # validate's own snapshot, moved with the maps
            images["snapshot"] = moved(original, images["snapshot"])
        if path == reports / failed["report"]:
            shutil.copy(report["images"]["maps"]["normal"]["file"], snapshot)
            report["images"]["snapshot"] = str(snapshot)
        path.write_text(json.dumps(report))
    html = tmp_path / "merged"
    done = run_cli(
        "merge", reports, "--out", reports / "summary.json", "--html", html, "--images", maps
    )
    assert done.returncode == 2, done.stderr
    assert (html / f"pictures/{k}/snapshot.png").read_bytes() == snapshot.read_bytes()
    shutil.rmtree(maps)  # the maps' own folder is gone (the snapshot with it): copies remain
    dom = Dom(chromium.dump_dom(html / "index.html", f"file={k}"))
    assert dom.detail == k
    assert dom.pictures == dict.fromkeys(MAPS | {"snapshot"}, "1")
    passed = next(i for i, e in enumerate(summary["files"]) if e["status"] == "passed")
    dom = Dom(chromium.dump_dom(html / "index.html", f"file={passed}"))
    assert dom.pictures == dict.fromkeys(MAPS | {"snapshot"}, "1") and dom.rays == []
