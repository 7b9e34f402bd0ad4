"""Where each file's outputs go: its name under the root, the same however the files are
split into runs (so a farm's tasks never collide), and every output checked writable,
and never an input, before any file is opened."""

from __future__ import annotations

import os
import re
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


# Blender's frames run from -1,048,574 to 1,048,574; a run takes at most this many.
FRAME_RANGE, MOST_FRAMES = 1_048_574, 100_000


RANGE = re.compile(r"(-?\d+)(?:\s*-\s*(-?\d+))?(?:\s*:\s*(\d+))?")


def frame_name(frame: int) -> str:
    """A frame's report name: frame-0050, frame-1048574, frame-m0012 for frame -12 (the
    zero-padding keeps a file's frames in order)."""
    return f"frame-{frame:04d}" if frame >= 0 else f"frame-m{-frame:04d}"


def parse_frames(text: str) -> list[int]:
    """The frames of a range text as Flamenco's render job type writes them ("47",
    "1-30", "3, 5-10, 47-327"), each range optionally every n-th ("1-100:10"), in order,
    none twice; InputError naming what is wrong."""
    out: list[int] = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            raise InputError(f"--frames {text!r}: an empty item (write 1-30 or 3, 5-10)")
        match = RANGE.fullmatch(item)
        if match is None:
            raise InputError(f"--frames {text!r}: {item!r} is not a frame, a range A-B or A-B:STEP")
        first = int(match[1])
        last = int(match[2]) if match[2] else first
        every = int(match[3]) if match[3] else 1
        if last < first or every < 1:
            raise InputError(f"--frames {text!r}: {item!r} runs backwards or by a step below 1")
        if max(abs(first), abs(last)) > FRAME_RANGE:
            raise InputError(f"--frames {text!r}: Blender's frames are within +-{FRAME_RANGE:,}")
        if len(out) + (last - first) // every + 1 > MOST_FRAMES:
            raise InputError(f"--frames {text!r}: more than {MOST_FRAMES:,} frames")
        out += range(first, last + 1, every)
    return sorted(set(out))


def plan(
    files: list[str],
    report: str,
    images: str | None,
    save: str | None,
    options: Options,
    root: str | None = None,
    summary_name: str | None = None,
    frames: list[int] | None = None,
) -> tuple[list[Task], str | None]:
    """Tasks for every file (and every one of ``frames``: None, the file's current frame),
    and the summary's path (None for a single report file): ``summary_name`` in the report
    folder (default summary.json; a farm's tasks writing into one folder give each its
    own). A file's frames report to DIR/<name>/frame-0050.json, so that they sit together
    and sort in order, however a farm splits them.

    Refuses (InputError) outputs that would overwrite an input, collide, or cannot be
    written, before any file is opened.
    """
    count = len(files) * (len(frames) if frames else 1)
    many = count > 1 or _is_dir_arg(report)
    if many and report == STDOUT:
        raise InputError(f"--report - prints one file's report, not {len(files)}: give a folder")
    if summary_name is not None:
        if not many:
            raise InputError("--summary names the summary of a --report folder: end it with /")
        if Path(summary_name).name != summary_name or not summary_name.endswith(".json"):
            raise InputError(f"--summary is a file name ending in .json, not {summary_name}")
    what = f"{len(files)} scenes" if len(files) > 1 else f"{count} frames"
    if many and Path(report).suffix.lower() == ".json" and not _is_dir(report):
        raise InputError(f"with {what} --report must be a folder, not {report}")
    if save and count > 1 and Path(save).suffix.lower() == ".blend":
        raise InputError(f"with {what} --save must be a folder, not {save}")
    names = output_names(files, root)
    save_dir = save and (_is_dir_arg(save) or Path(save).suffix.lower() != ".blend")
    tasks = []
    for f, name in zip(files, names, strict=True):
        for frame in frames or [None]:
            at = name if frame is None else name / frame_name(frame)
            tasks.append(
                Task(
                    file=f,
                    report=str(Path(report) / f"{at}.json") if many else report,
                    images=str(Path(images) / at) if images else None,
                    save=str(Path(save) / f"{at}.blend") if save_dir else save,
                    options=options,
                    frame=frame,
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
