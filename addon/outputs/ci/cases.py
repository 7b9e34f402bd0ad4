"""What a CI reporter or a person looks at first, per file, from its report alone: the
summary's line, the worst disagreeing ray, the disagreeing rays, the pictures.

The JUnit file and the HTML page are both made from these cases, so that ``validate``
and ``merge`` of the same reports give the same files. Nothing here imports bpy.
"""

from __future__ import annotations

import math
import os
from pathlib import Path, PurePath

from ...analytic.inputs import InputError
from ..schema import ReportError, check_report, entry_from_report

# What a case says its comparison was with (the report's "compare").
ENGINE_WORDS = {"bvh": "Blender's BVH", "ray_cast": "Scene.ray_cast"}
RAYS_SHOWN = 100  # disagreeing rays kept per file (the report lists up to 1,000)
STATUS_ORDER = {"failed": 0, "error": 1, "passed": 2, "skipped": 3}  # failures first


def ray_line(ray: dict) -> dict:
    """A disagreeing ray as the JUnit message and the page show it."""
    cast = ray.get("ray_cast") or {}
    hits = ray.get("hits") or []
    return {
        "index": ray.get("index"),
        "pixel": ray.get("pixel"),
        "analytic": hits[0]["object"] if hits else None,
        "ray_cast": cast.get("object"),
        "surface_error": ray.get("surface_error"),
        "normal_error_deg": ray.get("normal_error_deg"),
        "reason": ray.get("reason"),
    }


def _badness(ray: dict) -> tuple[float, float]:
    """Larger is worse: the distance of Blender's hit from the exact surface (a hit no
    exact surface explains at all is the worst), then the normal's angle."""

    def value(key: str) -> float:
        v = ray.get(key)
        return math.inf if v is None else float(v)

    return value("surface_error"), value("normal_error_deg")


def disagreeing(report: dict) -> list[dict]:
    """The report's listed disagreeing rays, worst first."""
    bad = [r for r in report.get("rays") or [] if r.get("status") == "disagree"]
    return [ray_line(r) for r in sorted(bad, key=_badness, reverse=True)]


def where(ray: dict) -> str:
    """Where a ray is: its pixel [row, column] for a camera ray, else its index."""
    if ray.get("pixel") is not None:
        return f"pixel [{ray['pixel'][0]}, {ray['pixel'][1]}] (ray {ray['index']})"
    return f"ray {ray['index']}"


def describe(ray: dict) -> str:
    """One line for a disagreeing ray: where, both answers, why."""
    return (
        f"{where(ray)}: analytic {ray['analytic'] or 'nothing'}, ray_cast "
        f"{ray['ray_cast'] or 'nothing'}: {ray['reason']}"
    )


def file_case(
    report: dict,
    report_name: str | None,
    report_path: str | os.PathLike | None = None,
    trees: tuple[str | os.PathLike, ...] = (),
) -> dict:
    """A file's case: its summary line (as in summary.json) and what the views need.
    ``report_path`` is where the report lies (its pictures' paths are relative to its
    folder) and ``trees`` the folders its pictures may be taken from. InputError (one
    line) for a report that does not hold what a report holds (``schema.check_report``)."""
    try:
        check_report(report)
    except ReportError as err:
        raise InputError(f"{report_name}: not a usable analytic-raycast report: {err}") from None
    case = entry_from_report(report, report_name)
    rays = disagreeing(report) if case["status"] == "failed" else []
    source = report.get("source") or {}
    objects = report.get("objects") or []
    instances = report.get("instances") or []
    case.update(
        seconds=(report.get("timings_s") or {}).get("total"),
        worst=rays[0] if rays else None,
        rays_shown=rays[:RAYS_SHOWN],
        disagreements_listed=len(rays),
        warnings=list(report.get("warnings") or []),
        camera=_view(source.get("camera")),
        compare=report.get("compare"),
        images=report.get("images"),
        objects=len(objects) + sum(g.get("count") or 0 for g in instances),
        modelled=sum(o.get("params") is not None for o in objects)
        + sum(
            sum(n for k, n in (g.get("kinds") or {}).items() if k != "unsupported")
            for g in instances
        ),
        report_dir=str(Path(report_path).resolve().parent) if report_path else None,
        trees=[str(Path(t).resolve()) for t in trees],
    )
    return case


def _view(camera: object) -> dict | None:
    """What the page says of the view: camera, projection, resolution, stride, auto."""
    if not isinstance(camera, dict):
        return None
    out = {k: camera.get(k) for k in ("camera", "projection", "stride")}
    if isinstance(camera.get("resolution"), list):
        out["resolution"] = [int(v) for v in camera["resolution"]]
    if isinstance(camera.get("auto"), dict) and camera["auto"].get("ortho_scale") is not None:
        out["auto"] = {"ortho_scale": camera["auto"]["ortho_scale"]}
    return out


def case_order(cases: list[dict]) -> list[dict]:
    """The cases in summary.json's order (by file path, frame, then report name)."""
    return sorted(
        cases, key=lambda c: (str(c.get("file")), c.get("frame") or 0, str(c.get("report")))
    )


def folder_and_name(file: str | None) -> tuple[str, str]:
    """A file's folder and its name (the JUnit classname and name)."""
    if not file:
        return "", "unknown"
    path = PurePath(file)
    return str(path.parent), path.name


def failure_message(case: dict) -> str:
    """Why the file failed, in one line: its failures (coverage below the minimum, a mesh
    defect), the counts, the largest errors, the worst ray and the coverage."""
    n, bad = case.get("rays") or 0, case.get("disagreements") or 0
    parts = list(case.get("failures") or [])
    if bad or not parts:
        engine = ENGINE_WORDS.get(case.get("compare"), "Blender's ray casting")
        parts.append(f"{bad:,} of {n:,} rays disagree with {engine}")
        extra = [f"{case[k]:,} {k}" for k in ("flipped", "silhouette", "occluded") if case.get(k)]
        if extra:
            parts[-1] += f" ({', '.join(extra)})"
    if case.get("max_surface_error") is not None:
        parts.append(f"max surface error {case['max_surface_error']:.3g}")
    if case.get("max_normal_error_deg") is not None:
        parts.append(f"max normal error {case['max_normal_error_deg']:.3g} deg")
    if case.get("worst"):
        parts.append(f"worst: {describe(case['worst'])}")
    if case.get("coverage") is not None:
        parts.append(coverage_line(case))
    return "; ".join(parts)


def coverage_line(case: dict) -> str:
    """ "checked 98.2% of the 14,274 rays Blender stops on" for a case compared."""
    if case.get("coverage") is None:
        return "not compared: no coverage"
    return (
        f"checked {case['coverage']:.1%} of the {case.get('ray_cast_hits') or 0:,} rays "
        "Blender stops on"
    )


def skipped_message(case: dict) -> str:
    return next(
        (w for w in case.get("warnings", []) if w.startswith("nothing to check")),
        "nothing to check",
    )
