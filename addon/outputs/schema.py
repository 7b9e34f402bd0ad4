"""The report's and the summary's formats side by side: what each holds, and the one check
every report read back passes before anything is made of it.

A report ``merge`` reads is input like any other: a tampered status, a count that is not
a count, a picture path pointing out of its folder. ``check_report`` refuses, in one line,
everything the summary, JUnit and the HTML page would take from a report and could not
use, and a verdict that its own counts contradict; it runs once per report, whatever is
asked of it, before anything is written. Nothing here imports bpy.
"""

from __future__ import annotations

import math
from pathlib import Path

REPORT_FORMAT = "analytic-raycast-report/4"
SUMMARY_FORMAT = "analytic-raycast-summary/3"
# What merge reads: /4 names its pictures relative to the report's own folder.
READS = tuple(f"analytic-raycast-report/{n}" for n in (1, 2, 3, 4))
SUMMARY_PREFIX = "analytic-raycast-summary/"
COUNT_KEYS = ("rays", "hits", "ray_cast_hits", "disagreements", "silhouette", "occluded", "flipped")
ERROR_KEYS = ("max_surface_error", "max_normal_error_deg")
SUMMARY_KEYS = COUNT_KEYS + ERROR_KEYS  # a file's line in the summary, beside its status
STATUSES = ("passed", "failed", "skipped", "error")
# A count above this is no count of rays (and would lose exactness summed as a float).
MAX_COUNT = 2**53
MAX_SIDE = 2**31  # of a resolution


class ReportError(ValueError):
    """What is wrong with a report, in a few words (the caller names the file)."""


def _is_int(value: object) -> bool:
    return type(value) is int


def _is_number(value: object) -> bool:
    if type(value) is int:
        return abs(value) <= MAX_COUNT  # a longer integer is no double (nor any figure)
    return type(value) is float and math.isfinite(value)


def _count(value: object, what: str, optional: bool = True) -> None:
    if value is None and optional:
        return
    if not _is_int(value) or not 0 <= value <= MAX_COUNT:
        raise ReportError(f"its {what} is {_show(value)}, not a count")


def _real(value: object, what: str, low: float = 0.0, high: float = math.inf) -> None:
    if value is None:
        return
    if not _is_number(value) or not low <= value <= high:
        raise ReportError(f"its {what} is {_show(value)}, not a number in [{low:g}, {high:g}]")


def _text(value: object, what: str, optional: bool = True) -> None:
    if value is None and optional:
        return
    if type(value) is not str:
        raise ReportError(f"its {what} is {_show(value)}, not text")


def _dict(value: object, what: str, optional: bool = True) -> dict:
    if value is None and optional:
        return {}
    if type(value) is not dict:
        raise ReportError(f"its {what} is {_show(value)}, not an object")
    return value


def _list(value: object, what: str, optional: bool = True) -> list:
    if value is None and optional:
        return []
    if type(value) is not list:
        raise ReportError(f"its {what} is {_show(value)}, not a list")
    return value


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def status_of(report: dict) -> str:
    """A checked report's status: passed, failed, skipped or error."""
    if report.get("error") is not None:
        return "error"
    summary = report["summary"]
    return summary.get("status") or ("passed" if summary["passed"] else "failed")


def check_report(report: object) -> dict:
    """The report, if everything a summary, JUnit file or HTML page takes from it is usable
    and its verdict agrees with its counts; else ReportError saying what is not."""
    if type(report) is not dict or report.get("format") not in READS:
        given = report.get("format") if type(report) is dict else report
        raise ReportError(f"not an analytic-raycast report (its format is {_show(given)})")
    _text(report.get("compare"), "compare")  # the engine a failure message names
    source = _dict(report.get("source"), "source")
    for key in ("file", "scene", "rays", "view_layer"):
        _text(source.get(key), f"source.{key}")
    frame = source.get("frame")
    if frame is not None and not (_is_int(frame) and abs(frame) <= 2**31):
        raise ReportError(f"its source.frame is {_show(frame)}, not a frame")
    if not isinstance(source.get("frame_asked", False), bool):
        raise ReportError(
            f"its source.frame_asked is {_show(source['frame_asked'])}, not true or false"
        )
    if "error" in report and report["error"] is not None:
        _text(report["error"], "error")
        summary = _dict(report.get("summary"), "summary")
        if summary.get("passed", False) is not False or summary.get("status", "error") != "error":
            raise ReportError("its error says it was not checked, its summary says otherwise")
        return report
    summary = _dict(report.get("summary"), "summary", optional=False)
    passed, status = summary.get("passed"), summary.get("status")
    if type(passed) is not bool:
        raise ReportError(f"its summary.passed is {_show(passed)}, not true or false")
    if status is not None and status not in STATUSES[:3]:
        raise ReportError(
            f"its summary.status is {_show(status)}, not one of {', '.join(STATUSES[:3])}"
        )
    for key in COUNT_KEYS:
        _count(summary.get(key), f"summary.{key}")
    _real(summary.get("max_surface_error"), "summary.max_surface_error")
    _real(summary.get("max_normal_error_deg"), "summary.max_normal_error_deg", high=180 + 1e-6)
    for i, failure in enumerate(_list(summary.get("failures"), "summary.failures")):
        _text(failure, f"summary.failures[{i}]", optional=False)
    for i, name in enumerate(_list(summary.get("coarse"), "summary.coarse")):
        _text(name, f"summary.coarse[{i}]", optional=False)
    _check_coverage(_dict(summary.get("coverage"), "summary.coverage"))
    _check_verdict(summary, passed, status or ("passed" if passed else "failed"))
    timings = _dict(report.get("timings_s"), "timings_s")
    _real(timings.get("total"), "timings_s.total")
    for i, warning in enumerate(_list(report.get("warnings"), "warnings")):
        _text(warning, f"warnings[{i}]", optional=False)
    for i, obj in enumerate(_list(report.get("objects"), "objects")):
        _dict(obj, f"objects[{i}]", optional=False)
    for i, group in enumerate(_list(report.get("instances"), "instances")):
        group = _dict(group, f"instances[{i}]", optional=False)
        _count(group.get("count"), f"instances[{i}].count", optional=False)
        for kind, n in _dict(group.get("kinds"), f"instances[{i}].kinds").items():
            _count(n, f"instances[{i}].kinds[{kind!r}]", optional=False)
        for k, entry in enumerate(_list(group.get("named"), f"instances[{i}].named")):
            _dict(entry, f"instances[{i}].named[{k}]", optional=False)
    for i, ray in enumerate(_list(report.get("rays"), "rays")):
        _check_ray(_dict(ray, f"rays[{i}]", optional=False), f"rays[{i}]")
    _check_camera(_dict(source.get("camera"), "source.camera"))
    _check_images(_dict(report.get("images"), "images"))
    return report


def _check_verdict(summary: dict, passed: bool, status: str) -> None:
    """The status, ``passed`` and the counts must tell one story."""
    rays = summary.get("rays")
    bad = summary.get("disagreements")
    if (status == "failed") == passed:
        raise ReportError(f"its summary says status {status} and passed {str(passed).lower()}")
    if status in ("passed", "skipped") and bad:
        raise ReportError(f"its summary says {status} with {bad:,} disagreements")
    failures = summary.get("failures") or []
    if status == "failed" and not bad and not failures:
        raise ReportError("its summary says failed with no disagreement and no failure")
    if status in ("passed", "skipped") and failures:
        raise ReportError(f"its summary says {status} with {len(failures)} failures")
    if rays is not None:
        for key in COUNT_KEYS[1:]:
            if (summary.get(key) or 0) > rays:
                raise ReportError(f"its summary counts {summary[key]:,} {key} of {rays:,} rays")


def _check_coverage(cov: dict) -> None:
    """The share of what Blender stops on that was checked, consistent with its counts."""
    if not cov:
        return
    for key in ("ray_cast_hits", "checked", "not_checked"):
        _count(cov.get(key), f"summary.coverage.{key}", optional=False)
    hits, checked = cov["ray_cast_hits"], cov["checked"]
    if checked > hits or checked + cov["not_checked"] != hits:
        raise ReportError(f"its coverage counts {checked:,} checked of {hits:,} rays")
    share = cov.get("share")
    _real(share, "summary.coverage.share", high=1.0)
    if (share is None) != (hits == 0) or (hits and abs(share - checked / hits) > 1e-9):
        raise ReportError(f"its coverage share {_show(share)} is not {checked:,} of {hits:,}")
    for i, cause in enumerate(_list(cov.get("causes"), "summary.coverage.causes")):
        cause = _dict(cause, f"summary.coverage.causes[{i}]", optional=False)
        _text(cause.get("object"), f"summary.coverage.causes[{i}].object")
        _text(cause.get("reason"), f"summary.coverage.causes[{i}].reason")
        _count(cause.get("rays"), f"summary.coverage.causes[{i}].rays", optional=False)


def _check_ray(ray: dict, where: str) -> None:
    _text(ray.get("status"), f"{where}.status")
    _count(ray.get("index"), f"{where}.index")
    pixel = ray.get("pixel")
    if pixel is not None and not (
        type(pixel) is list and len(pixel) == 2 and all(_is_int(p) and p >= 0 for p in pixel)
    ):
        raise ReportError(f"its {where}.pixel is {_show(pixel)}, not [row, column]")
    for i, hit in enumerate(_list(ray.get("hits"), f"{where}.hits")):
        _text(
            _dict(hit, f"{where}.hits[{i}]", optional=False).get("object"),
            f"{where}.hits[{i}].object",
        )
    _text(_dict(ray.get("ray_cast"), f"{where}.ray_cast").get("object"), f"{where}.ray_cast.object")
    _real(ray.get("surface_error"), f"{where}.surface_error")
    _real(ray.get("normal_error_deg"), f"{where}.normal_error_deg", high=180 + 1e-6)
    _text(ray.get("reason"), f"{where}.reason")


def _check_camera(camera: dict) -> None:
    for key in ("camera", "projection"):
        _text(camera.get(key), f"source.camera.{key}")
    _count(camera.get("stride"), "source.camera.stride")
    size = camera.get("resolution")
    sides = type(size) is list and len(size) == 2
    if size is not None and not (sides and all(_is_int(v) and 0 < v <= MAX_SIDE for v in size)):
        raise ReportError(f"its source.camera.resolution is {_show(size)}, not [width, height]")
    auto = _dict(camera.get("auto"), "source.camera.auto")
    _real(auto.get("ortho_scale"), "source.camera.auto.ortho_scale")


def _check_images(images: dict) -> None:
    snapshot = images.get("snapshot")
    if type(snapshot) is dict:
        snapshot = snapshot.get("file")
    _text(snapshot, "images.snapshot")
    for key, entry in _dict(images.get("maps"), "images.maps").items():
        entry = _dict(entry, f"images.maps.{key}", optional=False)
        _text(entry.get("file"), f"images.maps.{key}.file")
        _text(entry.get("encoding"), f"images.maps.{key}.encoding")
        for end in ("near", "far", "max"):
            _real(entry.get(end), f"images.maps.{key}.{end}", low=-math.inf)
        for name, rgb in _dict(entry.get("palette"), f"images.maps.{key}.palette").items():
            if not (
                type(rgb) is list
                and len(rgb) == 3
                and all(_is_number(c) and 0 <= c <= 1 for c in rgb)
            ):
                raise ReportError(f"its palette colour of {_show(name)} is {_show(rgb)}")


def entry_from_report(report: dict, report_name: str | None) -> dict:
    """A checked report's line in the summary, from the report alone (so merge gives what
    validate gave)."""
    source = report.get("source") or {}
    if report.get("format") == READS[0]:  # /1 named the file "scene"
        entry = {"file": source.get("scene"), "scene": None, "report": report_name}
    else:
        entry = {"file": source.get("file"), "scene": source.get("scene"), "report": report_name}
    entry["frame"] = source.get("frame")
    if source.get("frame_asked"):
        entry["frame_asked"] = True
    if report.get("error") is not None:
        entry.update(status="error", reason=report["error"])
        return entry
    s = report["summary"]
    entry["status"] = status_of(report)
    if entry["status"] == "skipped" and s.get("reason"):
        entry["reason"] = s["reason"]
    entry.update({k: s.get(k) for k in SUMMARY_KEYS})
    cov = s.get("coverage") or {}
    entry.update(
        checked_rays=cov.get("checked"),
        coverage=cov.get("share"),
        failures=list(s.get("failures") or []),
        coarse=len(s.get("coarse") or []),
    )
    return entry


def summarise(entries: list[dict]) -> dict:
    """The summary across files: each file's line (in the order of their paths) and the
    totals.

    ``checked`` counts the files that had something to check (passed or failed), apart
    from the skipped ones (nothing to check) and the unreadable ones (errors): "passed"
    is true when none failed and none was unreadable."""
    # One order whatever order the files came in, or however they were split into runs.
    entries = sorted(
        entries, key=lambda e: (str(e.get("file")), e.get("frame") or 0, str(e.get("report")))
    )
    done = [e for e in entries if e["status"] in ("passed", "failed")]

    def total(key):
        values = [e[key] for e in done if e.get(key) is not None]
        return sum(values) if values else None

    def worst(key):
        values = [e[key] for e in done if e.get(key) is not None]
        return max(values) if values else None

    count = {s: sum(e["status"] == s for e in entries) for s in STATUSES}
    totals = {
        "files": len(entries),
        "checked": count["passed"] + count["failed"],
        "passed": count["passed"],
        "failed": count["failed"],
        "skipped": count["skipped"],
        "errors": count["error"],
    }
    totals |= {k: total(k) for k in COUNT_KEYS}
    totals |= {k: worst(k) for k in ERROR_KEYS}
    # Coverage over the files compared: their checked rays of all Blender stopped on.
    compared = [e for e in done if e.get("checked_rays") is not None]
    hits = sum(e["ray_cast_hits"] or 0 for e in compared)
    totals["checked_rays"] = sum(e["checked_rays"] for e in compared) if compared else None
    totals["coverage"] = totals["checked_rays"] / hits if compared and hits else None
    return {
        "format": SUMMARY_FORMAT,
        "files": entries,
        "totals": totals,
        "passed": count["failed"] == 0 and count["error"] == 0,
    }


def skipped_report(file: str, reason: str, frame: int | None = None) -> dict:
    """The report of a file with nothing to check at all (no camera to cast rays from)."""
    return {
        "format": REPORT_FORMAT,
        "source": {"file": str(Path(file).resolve()), "scene": None, "frame": frame}
        | ({"frame_asked": True} if frame is not None else {}),
        "warnings": [f"nothing to check: {reason}"],
        "summary": {"passed": True, "status": "skipped", "checked": False, "reason": reason},
    }


def error_report(file: str, reason: str, frame: int | None = None) -> dict:
    """The report of a file (or a frame of it) that could not be checked."""
    return {
        "format": REPORT_FORMAT,
        "source": {"file": str(Path(file).resolve()), "scene": None}  # as a read file's
        | ({"frame": frame, "frame_asked": True} if frame is not None else {}),
        "error": reason,
        "summary": {"passed": False, "status": "error"},
    }
