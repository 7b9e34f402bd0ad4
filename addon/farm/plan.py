"""Where each file's outputs go: its name under the root, the same however the files are
split into runs (so a farm's tasks never collide), and every output checked writable,
and never an input, before any file is opened."""

from __future__ import annotations

import os
from pathlib import Path

from ..analytic.inputs import InputError
from ..outputs.atomic import STDOUT, check_writable
from ..outputs.request import Options, Task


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
