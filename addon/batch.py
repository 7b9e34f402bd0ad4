"""Validating many .blend files: planning the outputs, running files (in worker processes,
each with its own bpy), the summary across files, and merging per-file reports.

Nothing here imports bpy: the per-file work (``blender.validate``) is imported in the
process that runs it.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from .inputs import InputError

SUMMARY_FORMAT = "analytic-raycast-summary/1"
SUMMARY_KEYS = (
    "rays", "hits", "ray_cast_hits", "disagreements", "silhouette", "occluded", "flipped",
    "max_surface_error", "max_normal_error_deg",
)  # fmt: skip


@dataclass(frozen=True)
class Options:
    """How every file is validated (the same for all files of a run)."""

    rays: str | None = None
    camera: str | None = None
    resolution: tuple[int, int] | None = None
    stride: int = 1
    bounds: str = "tight"
    compare: bool = True
    tolerance_surface: float | None = None
    tolerance_normal_deg: float | None = None
    precision: str = "double"


@dataclass(frozen=True)
class Task:
    """One file to validate and where its outputs go (None: not asked for)."""

    scene: str
    report: str | None
    images: str | None
    save: str | None
    options: Options


def _is_dir_arg(path: str) -> bool:
    return path.endswith(("/", os.sep)) or Path(path).is_dir()


def _stems(scenes: list[str]) -> list[str]:
    """A distinct output name per scene: its file stem, numbered where stems repeat."""
    seen: dict[str, int] = {"summary": 1}  # summary.json is the run's own
    out = []
    for scene in scenes:
        stem = Path(scene).stem or "scene"
        seen[stem] = seen.get(stem, 0) + 1
        out.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return out


def plan(
    scenes: list[str], report: str, images: str | None, save: str | None, options: Options
) -> tuple[list[Task], str | None]:
    """Tasks for every scene, and the summary's path (None for a single report file).

    Refuses (InputError) any output that would overwrite an input.
    """
    many = len(scenes) > 1 or _is_dir_arg(report)
    stems = _stems(scenes)
    if many and Path(report).suffix.lower() == ".json" and not Path(report).is_dir():
        raise InputError(f"with {len(scenes)} scenes --report must be a folder, not {report}")
    if save and len(scenes) > 1 and Path(save).suffix.lower() == ".blend":
        raise InputError(f"with {len(scenes)} scenes --save must be a folder, not {save}")
    tasks = []
    for scene, stem in zip(scenes, stems, strict=True):
        tasks.append(
            Task(
                scene=scene,
                report=str(Path(report) / f"{stem}.json") if many else report,
                images=str(Path(images) / stem) if images else None,
                save=(
                    str(Path(save) / f"{stem}.blend")
                    if save and (_is_dir_arg(save) or Path(save).suffix.lower() != ".blend")
                    else save
                ),
                options=options,
            )
        )
    summary = str(Path(report) / "summary.json") if many else None
    inputs = {Path(s).resolve() for s in scenes} | (
        {Path(options.rays).resolve()} if options.rays else set()
    )
    outputs = [t.report for t in tasks] + [t.save for t in tasks if t.save] + [summary]
    for out in filter(None, outputs):
        if Path(out).resolve() in inputs:
            raise InputError(f"refusing to overwrite an input file: {out}")
    for t in tasks:
        if t.images and any(Path(t.images).resolve() in p.parents for p in inputs):
            raise InputError(f"refusing to write images among the input files: {t.images}")
    return tasks, summary


def entry_from_report(report: dict, report_name: str | None) -> dict:
    """A file's line in the summary, from its report alone (so merge gives the same)."""
    entry = {"scene": report.get("source", {}).get("scene"), "report": report_name}
    if report.get("error"):
        entry.update(status="error", reason=report["error"])
        return entry
    s = report["summary"]
    entry["status"] = "passed" if s["passed"] else "failed"
    entry.update({k: s.get(k) for k in SUMMARY_KEYS})
    return entry


def summarise(entries: list[dict]) -> dict:
    """The summary across files: each file's line and the totals."""
    done = [e for e in entries if e["status"] != "error"]

    def total(key):
        values = [e[key] for e in done if e.get(key) is not None]
        return sum(values) if values else None

    def worst(key):
        values = [e[key] for e in done if e.get(key) is not None]
        return max(values) if values else None

    totals = {
        "files": len(entries),
        "passed": sum(e["status"] == "passed" for e in entries),
        "failed": sum(e["status"] == "failed" for e in entries),
        "errors": sum(e["status"] == "error" for e in entries),
    }
    totals |= {k: total(k) for k in SUMMARY_KEYS[:7]}
    totals |= {k: worst(k) for k in SUMMARY_KEYS[7:]}
    return {
        "format": SUMMARY_FORMAT,
        "files": entries,
        "totals": totals,
        "passed": totals["passed"] == len(entries),
    }


def error_report(scene: str, reason: str) -> dict:
    from .report import FORMAT

    return {
        "format": FORMAT,
        "source": {"scene": str(scene)},
        "error": reason,
        "summary": {"passed": False},
    }


def run_task(task: Task) -> tuple[dict, float]:
    """Validate one file (in whatever process this runs); its report and the seconds taken.

    A bad file gives an error report instead of raising.
    """
    start = time.perf_counter()
    try:
        from .blender.validate import validate_file

        report = validate_file(task)
    except InputError as err:
        report = error_report(task.scene, str(err))
    return report, time.perf_counter() - start


def _say(progress: Callable[[str], None] | None, text: str) -> None:
    if progress is not None:
        progress(text)


def run(
    tasks: list[Task], jobs: int = 1, progress: Callable[[str], None] | None = None
) -> list[dict]:
    """Every task's report, in the tasks' order; ``jobs`` > 1 uses that many processes."""
    reports: list[dict | None] = [None] * len(tasks)
    start = time.perf_counter()

    def finished(i: int, report: dict, seconds: float) -> None:
        reports[i] = report
        done = sum(r is not None for r in reports)
        elapsed = time.perf_counter() - start
        left = elapsed / done * (len(tasks) - done)
        entry = entry_from_report(report, None)
        what = entry["status"]
        if what == "error":
            what += f": {entry['reason']}"
        else:
            what += f", {entry['rays']:,} rays, {entry['disagreements'] or 0} disagree"
        _say(
            progress,
            f"[{done}/{len(tasks)}] {tasks[i].scene}: {what} ({seconds:.1f} s"
            + (f", about {left:.0f} s left)" if done < len(tasks) else ")"),
        )

    if jobs <= 1:
        for i, task in enumerate(tasks):
            finished(i, *run_task(task))
        return reports
    pending = list(range(len(tasks)))
    while pending:  # a worker that dies takes its file with it; the others go on
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futures = {i: pool.submit(run_task, tasks[i]) for i in pending}
            pending = []
            for i, future in futures.items():
                try:
                    finished(i, *future.result())
                except BrokenProcessPool:
                    pending.append(i)
        if pending:  # run the survivors of a crash one by one to find the culprit
            i = pending.pop(0)
            with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
                try:
                    finished(i, *pool.submit(run_task, tasks[i]).result())
                except BrokenProcessPool:
                    finished(i, error_report(tasks[i].scene, "Blender crashed reading it"), 0.0)
    return reports


def merge(paths: list[str]) -> dict:
    """The summary of per-file reports, as ``validate`` writes it for a multi-file run."""
    from .inputs import load_json

    entries = []
    for path in paths:
        report = load_json(path, "report")
        if not isinstance(report, dict) or "format" not in report:
            raise InputError(f"{path}: not an analytic-raycast report")
        entries.append(entry_from_report(report, Path(path).name))
    return summarise(entries)


def stderr_progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
