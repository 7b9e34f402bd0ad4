"""Running files on this machine: one alone in this process, several in worker processes
(spawned, each with its own bpy), with a line of progress per file as files finish.

Nothing here imports bpy at module level: the per-file work (``blender.validate``) is
imported in the process that runs it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path

from ..analytic.inputs import InputError, NoCamera
from ..analytic.memory import own_process
from ..analytic.recognise.meshes import Share
from ..outputs.atomic import blender_exit_on_stderr
from ..outputs.request import Task
from ..outputs.schema import entry_from_report, error_report, skipped_report

# The file this process last checked, as (path, its modification time) while it is open
# unchanged: another frame of it needs no second opening.
_OPEN: list = [None]


def run_task(task: Task, share: Share | None = None) -> tuple[dict, float]:
    """Validate one file (in whatever process this runs); its report and the seconds taken.
    The file the last task left open is used again for another of its frames (a --save
    bakes overlays into it: opened anew after that).

    A bad file gives an error report instead of raising; a scene without a camera a
    skipped one (nothing to check there without one).
    """
    start = time.perf_counter()
    key = (str(Path(task.file).resolve()), _mtime(task.file), task.options.scene)
    reopen = _OPEN[0] != key
    _OPEN[0] = None
    try:
        from ..blender.validate import validate_file

        report = validate_file(task, share, reopen)
        _OPEN[0] = key if not task.save else None
    except NoCamera as err:
        report = skipped_report(task.file, str(err), task.frame)
    except InputError as err:
        report = error_report(task.file, str(err), task.frame)
    return report, time.perf_counter() - start


def _worker_start() -> None:
    """A worker's conditions: the command line's own (``own_process``), and Blender's
    exit-time messages on stderr."""
    own_process()
    blender_exit_on_stderr()


def _mtime(path: str) -> float | None:
    try:
        return Path(path).stat().st_mtime
    except OSError:
        return None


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
            if entry.get("coverage") is not None:
                what += f", {entry['coverage']:.1%} of Blender's hits checked"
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
    tasks: list[Task],
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
    share: Share | None = None,
) -> list[dict]:
    """Every task's report, in the tasks' order, from ``jobs`` worker processes; one file
    alone runs in this process (its recognition shared out by ``share``; a worker's stays
    in the worker). Several run in a worker even with one job, so that a
    file Blender crashes on (a segfault no Python code can catch: an empty point cloud
    in a Workbench render, say) is an error entry, not the end of the run."""
    state = Progress(tasks, progress)
    finished = state.finished
    if len(tasks) <= 1:
        for i, task in enumerate(tasks):
            finished(i, *run_task(task, share))
        return state.reports
    jobs = max(jobs, 1)
    pending = list(range(len(tasks)))
    while pending:  # a worker that dies takes its file with it; the others go on
        with ProcessPoolExecutor(
            max_workers=jobs, mp_context=get_context("spawn"), initializer=_worker_start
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
                max_workers=1, mp_context=get_context("spawn"), initializer=_worker_start
            ) as pool:
                try:
                    finished(i, *pool.submit(run_task, tasks[i]).result())
                except BrokenProcessPool:
                    finished(i, crashed(tasks[i].file), 0.0)
    return state.reports


def stderr_progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
