"""Reports for ``merge``, fuzzed: real reports with any value put anywhere in them (numbers
no double holds, NaN, the wrong types, paths out of their folder), merged with and
without --junit and --html. No traceback, exit 0, 1 or 2 only, a refusal in one line
with nothing written, no file outside the output touched, no byte of a file outside the
reports' folder in any output.

A fixed seed and a bounded number of examples; ``FUZZ_EXAMPLES=N`` asks for more."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers.cli import run_cli
from helpers.scenes import make_scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from addon.cli import main

SECRET = b"\x89PNG\r\n\x1a\nFUZZ-SECRET-" + os.urandom(8).hex().encode()
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "0"))


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """A passing and a failing file's reports, their maps beside them: (their folder, the
    secret file beside it, the reports read)."""
    tmp = tmp_path_factory.mktemp("fuzz")
    scenes = [
        make_scene(tmp / f"scenes/{name}.blend", "ORTHO", i, flipped=i == 1)
        for i, name in enumerate(("good", "flipped"))
    ]
    done = run_cli(
        "validate",
        *scenes,
        "--report",
        f"{tmp}/job/reports/",
        "--images",
        tmp / "job/reports/maps",
        "--stride",
        "6",
        "--quiet",
    )
    assert done.returncode == 1, done.stderr
    secret = tmp / "secret.png"  # outside the reports' folder: never to be read
    secret.write_bytes(SECRET)
    folder = tmp / "job/reports"
    (folder / "summary.json").unlink()
    (folder / "link.png").symlink_to(secret)
    templates = {p.name: json.loads(p.read_text()) for p in folder.glob("*.json")}
    return folder, secret, templates


def paths(value, prefix=()):
    """Every path into a JSON value, to depth 4 (lists: their first three entries)."""
    yield prefix
    if len(prefix) >= 4:
        return
    if isinstance(value, dict):
        for key, child in value.items():
            yield from paths(child, (*prefix, key))
    elif isinstance(value, list):
        for i, child in enumerate(value[:3]):
            yield from paths(child, (*prefix, i))


def pictures(secret: Path):
    return st.sampled_from(
        [
            str(secret),
            "../../secret.png",
            "/etc/passwd",
            "link.png",
            "maps/good/normal.png",
            "/dev/zero",
            "",
            ".",
            "/",
            "a\x00b",
            "../" * 40 + "etc/shadow",
            "maps",
        ]
    )


def values(secret: Path):
    leaves = (
        st.none()
        | st.booleans()
        | st.integers(-(10**400), 10**400)
        | st.integers(-3, 3)
        | st.floats(allow_nan=True, allow_infinity=True)
        | st.text(max_size=12)
        | st.sampled_from(["passed", "failed", "skipped", "error", "ok", "disagree"])
        | pictures(secret)
    )
    return st.recursive(
        leaves,
        lambda kids: (
            st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=6), kids, max_size=3)
        ),
        max_leaves=6,
    )


# Where the summary, JUnit and the page read: drawn as often as all other places together.
READ = [
    ("format",),
    ("error",),
    ("compare",),
    ("source", "frame"),
    ("summary",),
    ("summary", "status"),
    ("summary", "passed"),
    ("summary", "rays"),
    ("summary", "hits"),
    ("summary", "disagreements"),
    ("summary", "max_surface_error"),
    ("summary", "max_normal_error_deg"),
    ("timings_s", "total"),
    ("warnings",),
    ("source", "file"),
    ("source", "camera"),
    ("images", "snapshot"),
    ("images", "maps", "normal", "file"),
    ("images", "maps", "depth", "near"),
    ("images", "maps", "object_id", "palette"),
    ("images", "maps"),
    ("objects",),
    ("rays",),
]


def mutate(report: dict, data, secret: Path) -> dict:
    report = json.loads(json.dumps(report))
    for _ in range(data.draw(st.integers(1, 3))):
        everywhere = list(paths(report))[1:]
        chosen = [p for p in READ if p in everywhere] + [
            p
            for p in everywhere
            if len(p) > 1
            and p[0] == "rays"
            and p[-1] in ("pixel", "index", "status", "hits", "ray_cast", "surface_error", "reason")
        ]
        where = data.draw(st.sampled_from(chosen if data.draw(st.booleans()) else everywhere))
        node = report
        for key in where[:-1]:
            node = node[key]
        if data.draw(st.booleans()) and isinstance(node, dict):
            node.pop(where[-1], None)
        else:
            node[where[-1]] = data.draw(values(secret))
    return report


def snapshot(folder: Path) -> dict:
    return {p: (p.stat().st_size if p.is_file() else None) for p in folder.rglob("*")}


def merge_fuzzed(reports, data) -> None:
    folder, secret, templates = reports
    work = Path(tempfile.mkdtemp(dir=folder.parent.parent, prefix="ex-"))
    try:
        mine = work / "reports"
        shutil.copytree(folder, mine, symlinks=True)
        target = data.draw(st.sampled_from(sorted(mine.glob("*.json"))))
        text = json.dumps(mutate(templates[target.name], data, secret), allow_nan=True)
        target.write_text(text)
        before = snapshot(mine)
        out = work / "out"
        views = data.draw(st.sampled_from([(), ("--junit",), ("--html",), ("--junit", "--html")]))
        args = ["merge", str(mine), "--out", str(out / "summary.json")]
        for view in views:
            args += [view, str(out / ("junit.xml" if view == "--junit" else "html"))]
        if data.draw(st.booleans()):
            args += ["--images", str(mine / "maps")]
        err, said = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(said):
            status = main(args)  # an exception here is a traceback for a user
        assert status in (0, 1, 2), status
        lines = err.getvalue().strip().splitlines()
        if not (out / "summary.json").exists():
            assert status == 2
            assert len(lines) == 1 and lines[0].startswith("analytic-raycast: "), lines
            assert not out.exists() or not any(p.is_file() for p in out.rglob("*"))
        else:
            json.loads((out / "summary.json").read_text())  # whole, and JSON
            for p in out.rglob("*"):
                assert not p.is_file() or SECRET not in p.read_bytes(), p
        assert snapshot(mine) == before  # the reports' folder untouched
        assert all(line.startswith("analytic-raycast: ") for line in lines), lines
    finally:
        shutil.rmtree(work)


FAST = settings(
    max_examples=120,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@FAST
@given(data=st.data())
def test_fuzzed_reports_never_make_merge_crash_or_leak(reports, data):
    merge_fuzzed(reports, data)


@pytest.mark.main_only
@settings(FAST, max_examples=EXAMPLES or 1500)
@given(data=st.data())
def test_many_fuzzed_reports(reports, data):
    merge_fuzzed(reports, data)
