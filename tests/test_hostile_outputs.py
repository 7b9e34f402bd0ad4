"""Reports and outputs as a hostile reviewer hands them over: a report is input, so a path
in it is a request to read a file, its status a claim to check against its counts; an
output path may be a device, a pipe or a folder another run is writing."""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import unquote

import pytest
from helpers.cli import ROOT, run_cli, write_json
from helpers.scenes import make_scene

HOSTILE = ("javascript:alert(document.title)", "a#b?c%d 20", "<img src=x onerror=alert(1)>")
SECRET = b"\x89PNG\r\n\x1a\nTHE-SECRET-BYTES-" + os.urandom(8).hex().encode()


def load(path: Path) -> dict:
    return json.loads(Path(path).read_text())


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """Three scenes with hostile names (the last one fails: a flipped sphere), validated
    with --html and --junit: (the output folder, the scenes)."""
    tmp = tmp_path_factory.mktemp("hostile")
    scenes = [
        make_scene(tmp / "scenes" / f"{name}.blend", "PERSP", i, flipped=i == 2)
        for i, name in enumerate(HOSTILE)
    ]
    out = tmp / "out"
    done = run_cli(
        "validate",
        *scenes,
        "--report",
        f"{out}/reports/",
        "--html",
        out / "html",
        "--junit",
        out / "junit.xml",
        "--quiet",
    )
    assert done.returncode == 1, done.stderr
    return out, scenes


def page_data(page: Path) -> dict:
    text = Path(page).read_text()
    return json.loads(
        re.search(r'<script id="data" type="application/json">(.*?)</script>', text).group(1)
    )


def outputs_hold(folder: Path, data: bytes) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file() and data in p.read_bytes()]


def test_merge_takes_a_picture_only_from_inside_the_reports_folder(batch, tmp_path):
    """A picture a report names is read only if it lies inside the report's folder tree
    (symlinks followed), is a regular file and a PNG; anything else is named on the page
    and on stderr as not shown, and its bytes are nowhere in the output."""
    out, _ = batch
    reports = tmp_path / "job/reports"
    shutil.copytree(out / "reports", reports)
    shutil.copytree(out / "html", tmp_path / "job/html")
    (reports / "summary.json").unlink()
    outside = tmp_path / "outside.png"  # a PNG, but not the report's to name
    outside.write_bytes(SECRET)
    (reports / "link.png").symlink_to(outside)  # inside the folder, pointing out of it
    (reports / "text.png").write_bytes(b"not a picture at all")
    os.mkfifo(reports / "fifo.png")  # reading it would wait for ever
    env_file = Path(f"/proc/{os.getpid()}/environ")
    claims = {
        "snapshot": str(outside),  # absolute, outside
        "normal": "/etc/passwd",
        "depth": "../../outside.png",  # relative: from the report's folder it leaves it
        "object_id": "link.png",
        "hit_mask": "text.png",
        "surface_diff": "fifo.png",
        "normal_diff": str(env_file),
    }
    name = sorted(p for p in reports.glob("*.json"))[0]
    report = load(name)
    report["images"]["snapshot"] = claims["snapshot"]
    for key, path in claims.items():
        if key != "snapshot":
            report["images"]["maps"][key]["file"] = path
    write_json(name, report)
    html = tmp_path / "merged"
    # From a folder where "../../outside.png" is the secret: never the current folder.
    cwd = tmp_path / "a/b"
    cwd.mkdir(parents=True)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "addon",
            "merge",
            reports,
            "--out",
            tmp_path / "summary.json",
            "--html",
            html,
        ],
        cwd=cwd,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 1, done.stderr
    assert outputs_hold(html, SECRET) == [] and outputs_hold(html, b"root:") == []
    assert not (html / "pictures").exists()  # nothing copied at all
    row = next(
        r for r in page_data(html / "index.html")["files"] if r["report"].endswith(name.name)
    )
    shown = {p["key"]: (p["src"], p["why"]) for p in row["pictures"]}
    assert shown == {
        "snapshot": (None, "outside the report's folder"),
        "normal": (None, "outside the report's folder"),
        "depth": (None, "outside the report's folder"),
        "object_id": (None, "outside the report's folder"),
        "hit_mask": (None, "not a PNG file"),
        "surface_diff": (None, "not a regular file"),
        "normal_diff": (None, "outside the report's folder"),
        "coverage": (None, "outside the report's folder"),  # beside, as validate wrote it
    }
    said = [line for line in done.stderr.splitlines() if "not shown" in line]
    assert len(said) == 24 and all(line.startswith("analytic-raycast: ") for line in said)
    assert len([line for line in said if name.name in line]) == 8  # the others' maps: beside
    # The other reports' pictures, beside the reports as validate wrote them, are shown
    # once their folder is named.
    done = run_cli(
        "merge",
        reports,
        "--out",
        tmp_path / "summary.json",
        "--html",
        html,
        "--images",
        tmp_path / "job/html",
    )
    others = [
        r for r in page_data(html / "index.html")["files"] if not r["report"].endswith(name.name)
    ]
    assert others and all(p["src"] for r in others for p in r["pictures"])
    assert outputs_hold(html, SECRET) == []


def test_picture_links_are_encoded_and_relative(batch):
    """Each path segment percent-encoded, each link led by "./": a file named
    "javascript:..." is a file, and # ? % stay part of its name."""
    out, _ = batch
    data = page_data(out / "html/index.html")
    links = [p["src"] for r in data["files"] for p in r["pictures"]]
    assert len(links) == 3 * 8
    for link in links:
        assert link.startswith("./") and not re.search(r"[#?:<>]", link), link
        assert (out / "html" / unquote(link)).is_file(), link
    csp = html.unescape(
        re.search(
            r'http-equiv="Content-Security-Policy" content="([^"]*)"',
            (out / "html/index.html").read_text(),
        ).group(1)
    )
    assert "unsafe-inline" not in csp and "'sha256-" in csp


@pytest.mark.main_only
def test_clicking_every_link_opens_no_dialog_and_no_request_leaves_the_folder(batch):
    from helpers import chromium, devtools

    if chromium.executable() is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: .ci/run installs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    out, _ = batch
    page = out / "html/index.html"
    folder = devtools.file_url(out / "html") + "/"
    clicked = 0
    with devtools.Browser() as chrome:
        for k in range(3):
            url = f"{devtools.file_url(page)}#file={k}"
            tab = chrome.open(url)
            links = chrome.evaluate(tab, "document.querySelectorAll('a').length")
            assert links == 8
            assert chrome.evaluate(
                tab, "[...document.images].every(i => i.complete && i.naturalWidth > 0)"
            )
            for j in range(links):
                chrome.go(tab, url)
                assert chrome.click(tab, "a", j)
                clicked += 1
            for row in range(3):  # and the table's rows, which choose a file
                chrome.go(tab, url)
                assert chrome.click(tab, "#files tbody tr", row)
    assert clicked == 24
    assert chrome.dialogs == []
    strays = [u for u in chrome.requests if not u.startswith(folder) and u != "about:blank"]
    assert strays == []
    assert any("javascript%3A" in u for u in chrome.requests)  # its pictures were opened


FORGED = [
    {"status": "ok"},
    {"status": ["passed"]},
    {"status": "passed", "passed": True},  # with its disagreements left as they are
    {"status": "failed", "passed": True},
    {"passed": "yes"},
]


@pytest.mark.parametrize("views", [(), ("--junit",), ("--html",)])
def test_a_forged_verdict_is_refused_whatever_is_asked(batch, tmp_path, views):
    out, _ = batch
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    failed = next(
        p for p in reports.glob("*.json") if load(p).get("summary", {}).get("status") == "failed"
    )
    good = load(failed)
    assert good["summary"]["disagreements"] > 0
    for change in FORGED:
        write_json(failed, {**good, "summary": {**good["summary"], **change}})
        args = [a for v in views for a in (v, tmp_path / ("j.xml" if v == "--junit" else "h"))]
        done = run_cli("merge", reports, "--out", tmp_path / "s.json", *args)
        assert done.returncode == 2, (change, done.stdout)
        lines = done.stderr.strip().splitlines()
        assert (
            len(lines) == 1 and f"{failed.name}: not a usable analytic-raycast report" in lines[0]
        ), (change, lines)
        assert not any((tmp_path / n).exists() for n in ("s.json", "j.xml", "h")), change


def _with(report: dict, path: tuple, value) -> dict:
    out = json.loads(json.dumps(report))
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@pytest.mark.parametrize("views", [(), ("--junit",), ("--html",)])
def test_every_field_merge_uses_is_checked_before_anything_is_written(batch, tmp_path, views):
    out, _ = batch
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    (reports / "summary.json").unlink()
    names = sorted(reports.glob("*.json"))
    good = {p: load(p) for p in names}
    failed = next(p for p in names if good[p]["summary"]["status"] == "failed")
    nan = float("nan")
    cases = [
        ("summary", "rays"),
        1e308,
        ("summary", "rays"),
        "many",
        ("summary", "rays"),
        [1],
        ("summary", "rays"),
        10**400,
        ("summary", "max_surface_error"),
        nan,
        ("summary", "max_normal_error_deg"),
        float("inf"),
        ("timings_s", "total"),
        "slow",
        ("rays", 0, "pixel"),
        5,
        ("source", "camera", "resolution"),
        [float("inf"), 48],
        ("images", "maps", "normal"),
        "normal.png",
        ("warnings",),
        [1],
    ]
    for path, value in zip(cases[::2], cases[1::2], strict=True):
        bad = path[0] == "rays" and failed or names[0]
        for p in names:  # the others as they were
            write_json(p, good[p])
        if path[0] == "rays":
            listed = good[bad]["rays"]
            k = next(i for i, r in enumerate(listed) if r["status"] == "disagree")
            path = ("rays", k, *path[2:])
        report = _with(good[bad], path, value)
        if value == 1e308:  # in two reports: their sum is no float
            write_json(names[1], _with(good[names[1]], path, value))
        bad.write_text(json.dumps(report, allow_nan=True))
        args = [a for v in views for a in (v, tmp_path / ("j.xml" if v == "--junit" else "h"))]
        done = run_cli("merge", reports, "--out", tmp_path / "s.json", *args)
        assert done.returncode == 2, (path, value, done.stdout)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "not a usable analytic-raycast report" in lines[0], lines
        assert "Traceback" not in done.stderr
        assert not any((tmp_path / n).exists() for n in ("s.json", "j.xml", "h")), path


def test_an_unreadable_files_report_says_its_line_in_merge(batch, tmp_path):
    out, _ = batch
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    write_json(
        reports / "gone.json",
        {
            "format": "analytic-raycast-report/4",
            "source": {"file": "/x/gone.blend", "scene": None},
            "error": "cannot open /x/gone.blend: Missing DNA block",
            "summary": {"passed": False, "status": "error"},
        },
    )
    done = run_cli("merge", reports, "--out", tmp_path / "s.json")
    assert done.returncode == 2
    assert (
        "analytic-raycast: reports/gone.json: cannot open /x/gone.blend: Missing DNA block"
        in done.stderr.splitlines()
    )


# Outputs: devices, pipes, modes, two runs, whole sets.

PRIMITIVES = {"objects": [{"name": "Ball", "kind": "sphere", "center": [0, 0, 5], "radius": 1}]}
RAYS = {"rays": [{"origin": [0, 0, 0], "direction": [0, 0, 1]}]}


@pytest.fixture
def cast_inputs(tmp_path):
    return (
        write_json(tmp_path / "prims.json", PRIMITIVES),
        write_json(tmp_path / "rays.json", RAYS),
    )


def test_standard_output_and_descriptor_links_are_written_into(cast_inputs):
    prims, rays = cast_inputs
    for target in ("-", "/dev/stdout"):
        done = run_cli("cast", prims, "--rays", rays, "--report", target)
        assert done.returncode == 0, done.stderr
        report = json.loads(done.stdout)  # the report alone: the summary line is on stderr
        assert report["rays"][0]["hits"][0]["t"] == 4.0
        assert "report: " in done.stderr
    assert stat.S_ISCHR(os.stat("/dev/stdout").st_mode) or os.path.islink("/dev/stdout")


def test_a_device_or_pipe_is_written_into_never_replaced(cast_inputs, tmp_path):
    prims, rays = cast_inputs
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    done = run_cli("cast", prims, "--rays", rays, "--report", fifo)
    reader.join(timeout=60)
    assert done.returncode == 0, done.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert json.loads(got[0])["summary"]["hits"] == 1
    if os.geteuid() == 0:  # a null device of our own: as root, the old code replaced it
        null = tmp_path / "null"
        os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        done = run_cli("cast", prims, "--rays", rays, "--report", null)
        assert done.returncode == 0, done.stderr
        assert stat.S_ISCHR(os.lstat(null).st_mode)
    for name, what in ((tmp_path, "folder"),):
        done = run_cli("cast", prims, "--rays", rays, "--report", name)
        assert done.returncode == 2 and what in done.stderr


def test_a_replaced_report_keeps_its_mode(cast_inputs, tmp_path):
    prims, rays = cast_inputs
    out = tmp_path / "r.json"
    out.write_text("{}")
    out.chmod(0o600)
    done = run_cli("cast", prims, "--rays", rays, "--report", out)
    assert done.returncode == 0, done.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o600 and load(out)["summary"]["hits"] == 1


def test_two_live_runs_never_write_one_summary(batch, tmp_path):
    from addon.outputs.atomic import Claim

    out, scenes = batch
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    before = (reports / "summary.json").read_bytes()
    with Claim(reports / "summary.json", "summary"):
        done = run_cli("merge", reports, "--out", reports / "summary.json")
        assert done.returncode == 2
        assert f"another run (process {os.getpid()}) is writing the summary" in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1
        done = run_cli("validate", *scenes[:2], "--report", f"{reports}/", "--quiet")
        assert done.returncode == 2 and "another run" in done.stderr
        assert (reports / "summary.json").read_bytes() == before
    # A run killed outright leaves its lock file: the lock itself went with the process.
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from addon.outputs.atomic "
            "import Claim; c = Claim(sys.argv[1], 'summary').__enter__(); "
            "print('held', flush=True); time.sleep(60)",
            reports / "summary.json",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    assert run_cli("merge", reports, "--out", reports / "summary.json").returncode == 2
    holder.kill()
    holder.wait()
    done = run_cli("merge", reports, "--out", reports / "summary.json")
    assert done.returncode == 1, done.stderr
    assert not (reports / ".summary.json.lock").exists()


def test_maps_no_report_claims_are_cleared_and_a_full_disk_leaves_no_page(batch, tmp_path):
    out, scenes = batch
    images = tmp_path / "maps" / scenes[0].stem  # validate --images DIR: DIR/<name>/
    stale = images / "surface_diff.png"  # an earlier run's, with --compare
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"\x89PNG\r\n\x1a\nstale")
    done = run_cli(
        "validate",
        scenes[0],
        "--report",
        tmp_path / "r.json",
        "--images",
        tmp_path / "maps",
        "--compare",
        "none",
        "--stride",
        "4",
    )
    assert done.returncode == 0, done.stderr
    report = load(tmp_path / "r.json")
    assert not stale.exists() and "surface_diff" not in report["images"]["maps"]
    names = {p.name for p in images.iterdir()}
    assert names == {f"{k}.png" for k in (*report["images"]["maps"], "snapshot")}
    for entry in report["images"]["maps"].values():  # named from the report's own folder
        assert not Path(entry["file"]).is_absolute()
        assert (tmp_path / entry["file"]).resolve().parent == images.resolve()

    # A disk that fills while the page is written: files may grow to 4 kB (RLIMIT_FSIZE,
    # its signal ignored so that a write fails as on a full disk).
    reports = tmp_path / "reports"
    shutil.copytree(out / "reports", reports)
    script = (
        "import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096)); "
        "from addon.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            script,
            "merge",
            reports,
            "--out",
            tmp_path / "s/summary.json",
            "--html",
            tmp_path / "page",
            "--images",
            out / "html",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "File too large" in done.stderr
    assert not (tmp_path / "page").exists()


def test_a_saved_copy_leaves_nothing_beside_it(batch, tmp_path):
    _, scenes = batch
    leftover = tmp_path / ".copy.blend.tmp.blend"  # what a run killed while saving left
    leftover.write_bytes(b"BLENDER-v500 half a file")
    done = run_cli(
        "validate",
        scenes[0],
        "--report",
        tmp_path / "r.json",
        "--save",
        tmp_path / "copy.blend",
        "--stride",
        "8",
        "--compare",
        "none",
    )
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [".copy.blend.tmp.blend", "copy.blend", "r.json"]
    )
