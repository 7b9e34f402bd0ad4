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
from multiprocessing import get_context
from pathlib import Path

from .atomic import STDOUT, check_writable
from .inputs import InputError
from .memory import own_process
from .schema import (
    SUMMARY_PREFIX,
    ReportError,
    check_report,
    entry_from_report,
    error_report,
    summarise,
)
from .tasks import Options, Task


def _is_dir(path: str) -> bool:
    """Path.is_dir, False where the path cannot even be looked at (a name too long):
    check_writable then says why."""
    try:
        return Path(path).is_dir()
    except OSError:
        return False


def _is_dir_arg(path: str) -> bool:
    return path.endswith(("/", os.sep)) or _is_dir(path)


def shared_root(files: list[str]) -> Path:
    """The folder the files share (the deepest folder holding all of them)."""
    return Path(os.path.commonpath([str(Path(f).resolve().parent) for f in files]))


def output_names(files: list[str], root: str | None = None) -> list[Path]:
    """Each file's output name: its path relative to ``root`` (by default the folder the
    files share) without its suffix, folders kept as folders. The same however the files
    are split into runs, so reports of a farm's tasks never collide."""
    base = Path(root).resolve() if root else shared_root(files)
    names, seen = [], {}
    for f in files:
        path = Path(f).resolve()
        try:
            rel = path.relative_to(base)
        except ValueError:
            raise InputError(f"{f} is not under --root {base}") from None
        name = rel.with_suffix("") if rel.suffix else rel
        if name in seen:
            raise InputError(f"{f} and {seen[name]} would share the outputs {name}.*")
        seen[name] = f
        names.append(name)
    return names


def plan(
    files: list[str],
    report: str,
    images: str | None,
    save: str | None,
    options: Options,
    root: str | None = None,
    summary_name: str | None = None,
) -> tuple[list[Task], str | None]:
    """Tasks for every file, and the summary's path (None for a single report file):
    ``summary_name`` in the report folder (default summary.json; a farm's tasks writing
    into one folder give each its own).

    Refuses (InputError) outputs that would overwrite an input, collide, or cannot be
    written, before any file is opened.
    """
    many = len(files) > 1 or _is_dir_arg(report)
    if many and report == STDOUT:
        raise InputError(f"--report - prints one file's report, not {len(files)}: give a folder")
    if summary_name is not None:
        if not many:
            raise InputError("--summary names the summary of a --report folder: end it with /")
        if Path(summary_name).name != summary_name or not summary_name.endswith(".json"):
            raise InputError(f"--summary is a file name ending in .json, not {summary_name}")
    if many and Path(report).suffix.lower() == ".json" and not _is_dir(report):
        raise InputError(f"with {len(files)} scenes --report must be a folder, not {report}")
    if save and len(files) > 1 and Path(save).suffix.lower() == ".blend":
        raise InputError(f"with {len(files)} scenes --save must be a folder, not {save}")
    names = output_names(files, root)
    save_dir = save and (_is_dir_arg(save) or Path(save).suffix.lower() != ".blend")
    tasks = []
    for f, name in zip(files, names, strict=True):
        tasks.append(
            Task(
                file=f,
                report=str(Path(report) / f"{name}.json") if many else report,
                images=str(Path(images) / name) if images else None,
                save=str(Path(save) / f"{name}.blend") if save_dir else save,
                options=options,
            )
        )
    summary = str(Path(report) / (summary_name or "summary.json")) if many else None
    inputs = {Path(f).resolve() for f in files} | (
        {Path(options.rays).resolve()} if options.rays else set()
    )
    outputs = [t.report for t in tasks] + [t.save for t in tasks if t.save]
    for out in filter(None, outputs + [summary]):
        if Path(out).resolve() in inputs:
            raise InputError(f"refusing to overwrite an input file: {out}")
        check_writable(out, "summary" if out == summary else "output")
    if summary is not None and Path(summary).resolve() in {Path(o).resolve() for o in outputs}:
        raise InputError(
            f"a file's report would be the run's summary {summary}: use --root or --summary"
        )
    for t in tasks:
        if t.images:
            if any(Path(t.images).resolve() in p.parents for p in inputs):
                raise InputError(f"refusing to write images among the input files: {t.images}")
            check_writable(Path(t.images) / "hit_mask.png", "images")
    return tasks, summary


def run_task(task: Task) -> tuple[dict, float]:
    """Validate one file (in whatever process this runs); its report and the seconds taken.

    A bad file gives an error report instead of raising.
    """
    start = time.perf_counter()
    try:
        from .blender.validate import validate_file

        report = validate_file(task)
    except InputError as err:
        report = error_report(task.file, str(err))
    return report, time.perf_counter() - start


class Progress:
    """What a run says as its files finish, in whatever order: a line per file with the
    count done and the time left (``say`` None: nothing)."""

    def __init__(self, tasks: list[Task], say: Callable[[str], None] | None) -> None:
        self.tasks, self.say = tasks, say
        self.reports: list[dict | None] = [None] * len(tasks)
        self.start = time.perf_counter()

    def finished(self, i: int, report: dict, seconds: float) -> None:
        self.reports[i] = report
        if self.say is None:
            return
        done, count = sum(r is not None for r in self.reports), len(self.tasks)
        left = (time.perf_counter() - self.start) / done * (count - done)
        entry = entry_from_report(report, None)
        what = entry["status"]
        if what == "error":
            what += f": {entry['reason']}"
        elif what == "skipped":
            what += ": nothing to check"
        else:
            what += f", {entry['rays']:,} rays, {entry['disagreements'] or 0} disagree"
        self.say(
            f"[{done}/{count}] {self.tasks[i].file}: {what} ({seconds:.1f} s"
            + (f", about {left:.0f} s left)" if done < count else ")")
        )


def crashed(file: str) -> dict:
    """The report of a file whose worker died on it."""
    return error_report(
        file,
        f"Blender crashed on {file} (its process died while the file "
        "was opened, analysed or rendered)",
    )


def run(
    tasks: list[Task], jobs: int = 1, progress: Callable[[str], None] | None = None
) -> list[dict]:
    """Every task's report, in the tasks' order, from ``jobs`` worker processes; one file
    alone runs in this process. Several run in a worker even with one job, so that a
    file Blender crashes on (a segfault no Python code can catch: an empty point cloud
    in a Workbench render, say) is an error entry, not the end of the run."""
    state = Progress(tasks, progress)
    finished = state.finished
    if len(tasks) <= 1:
        for i, task in enumerate(tasks):
            finished(i, *run_task(task))
        return state.reports
    jobs = max(jobs, 1)
    pending = list(range(len(tasks)))
    while pending:  # a worker that dies takes its file with it; the others go on
        with ProcessPoolExecutor(
            max_workers=jobs, mp_context=get_context("spawn"), initializer=own_process
        ) as pool:
            futures = {i: pool.submit(run_task, tasks[i]) for i in pending}
            pending = []
            for i, future in futures.items():
                try:
                    finished(i, *future.result())
                except BrokenProcessPool:
                    pending.append(i)
        if pending:  # run the survivors of a crash one by one to find the culprit
            i = pending.pop(0)
            with ProcessPoolExecutor(
                max_workers=1, mp_context=get_context("spawn"), initializer=own_process
            ) as pool:
                try:
                    finished(i, *pool.submit(run_task, tasks[i]).result())
                except BrokenProcessPool:
                    finished(i, crashed(tasks[i].file), 0.0)
    return state.reports


def report_files(paths: list[str]) -> list[tuple[Path, Path]]:
    """The JSON files given, and every JSON file under the folders given (recursively),
    in a stable order; each with its folder tree (the folder given, or the file's own
    folder), the only place its pictures may be taken from."""
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            out += [(q, p) for q in sorted(p.rglob("*.json")) if q.is_file()]
        else:
            out.append((p, p.parent))
    return out


def merge(
    paths: list[str],
    out: str | os.PathLike | None = None,
    each: Callable[[dict, str, Path, Path], None] | None = None,
) -> tuple[dict, list[Path]]:
    """The summary of per-file reports, as ``validate`` writes it for a multi-file run,
    and the reports read. Folders are searched for reports; summaries among the inputs
    (a former merge or a multi-file run's) are recognised by their format and skipped.
    Every report is checked (``schema.check_report``) before anything is made of it.
    Report names are relative to ``out``'s folder where they lie under it. ``each`` is
    called with every report, its name, its path and its folder tree (the reports
    themselves are not kept)."""
    from .inputs import load_json

    entries, read = [], []
    base = Path(out).resolve().parent if out is not None else None
    for path, tree in report_files(paths):
        report = load_json(path, "report")
        kind = report.get("format", "") if isinstance(report, dict) else ""
        if isinstance(kind, str) and kind.startswith(SUMMARY_PREFIX):
            continue
        try:
            check_report(report)
        except ReportError as err:
            raise InputError(f"{path}: not a usable analytic-raycast report: {err}") from None
        name = path.name
        if base is not None and base in path.resolve().parents:
            name = str(path.resolve().relative_to(base))
        entries.append(entry_from_report(report, name))
        if each is not None:
            each(report, name, path, tree)
        read.append(path)
    if not entries:
        raise InputError("no reports to merge among " + ", ".join(map(str, paths)))
    return summarise(entries), read


def stderr_progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
