"""``merge``: the summary a multi-file run would have written, from per-file reports
found in files and folders, each report checked before anything is made of it."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ..analytic.inputs import InputError
from ..outputs.schema import (
    SUMMARY_PREFIX,
    ReportError,
    check_report,
    entry_from_report,
    summarise,
)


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
    from ..analytic.inputs import load_json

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
