"""Command line: ``python -m addon demo | cast | validate | merge``, and the same as
``blender -b -c analytic_raycast ...`` when the extension is installed (one parser).

Exit status: 0 all rays agree with Blender's ray_cast (or ``cast`` ran, or there was
nothing to check: said on stderr), 1 some disagree, 2 bad input (one line on stderr
naming the problem, no output written), 3 a fault of this program (a bug: no verdict;
one line, then the traceback to report). ``--exit-zero`` (validate, merge): 0 once the
reports are written, whatever they say; still 2 when one could not be, 3 on a fault.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .analytic.inputs import InputError
from .analytic.kinds import BOUNDS_MODES
from .judge.coverage import COARSE_SHARE, coverage_words
from .outputs.atomic import Claim, blender_exit_on_stderr, check_writable, stream_kind
from .outputs.overlays import CATEGORIES, DEFAULT_CATEGORIES, parse_categories
from .outputs.request import COMPARE

PROG = "analytic-raycast"
# The engines of Blender's answer, as the last line names them.
ENGINE_NAMES = {"bvh": "Blender's BVH", "ray_cast": "Scene.ray_cast"}
OK, DISAGREE, BAD_INPUT, FAULT = 0, 1, 2, 3


class Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse's API
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> Parser:
    parser = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    demo = sub.add_parser("demo", help="the seed exercise, built in Blender and cast")
    demo.add_argument("--out", default="out", help="folder for report.json and seed.blend")
    demo.set_defaults(run=run_demo)

    cast = sub.add_parser("cast", help="the analytic module alone, on primitives in JSON")
    cast.add_argument("primitives", help="PRIMITIVES.json")
    cast.set_defaults(run=run_cast)

    cast.add_argument("--rays", required=True, help="RAYS.json")
    _bounds(cast)
    cast.add_argument("--precision", choices=("double", "single"), default="double")
    cast.add_argument("--report", required=True, help="OUT.json")

    v = sub.add_parser("validate", help=".blend scenes against Blender's ray_cast")
    v.add_argument("scenes", nargs="+", metavar="SCENE.blend", help="opened read-only")
    v.add_argument("--scene", help="which scene of each file (default: the file's own)")
    v.add_argument(
        "--view-layer",
        metavar="NAME",
        help="which view layer of the scene (default: the file's own): what it renders is "
        "what is checked",
    )
    frames = v.add_mutually_exclusive_group()
    frames.add_argument(
        "--frame", type=_frame, metavar="N", help="the frame to check (default: the file's own)"
    )
    frames.add_argument(
        "--frames",
        metavar="RANGES",
        help="frames to check, a report each (DIR/<file>/frame-0050.json), as Flamenco writes "
        "them: 47, 1-30, '3, 5-10, 47-327', every n-th: 1-100:10",
    )
    v.add_argument(
        "--camera",
        help="camera object (default: the scene camera, as camera markers switch it); auto: "
        "an orthographic view framing every visible object (default 960 x 540); "
        "auto-if-missing: the scene camera, or that view for a file without one",
    )
    v.add_argument(
        "--resolution",
        nargs=2,
        type=_pixels,
        metavar=("W", "H"),
        help=f"pixels (Blender renders {MIN_SIDE} to {MAX_SIDE:,} a side)",
    )
    v.add_argument("--stride", type=_stride, default=1, help="every k-th pixel")
    v.add_argument("--rays", help="RAYS.json instead of camera rays")
    _bounds(v)
    v.add_argument(
        "--compare",
        choices=COMPARE,
        default="bvh",
        help="Blender's answer: its BVH ray casting over all rays at once (default), "
        "Scene.ray_cast ray by ray (the API itself, slow), or none",
    )
    v.add_argument(
        "--cull-list",
        action="store_true",
        default=None,
        help="a listed ray names every object that culled it (default: only in scenes of "
        "at most 64 objects; beyond, it counts them by reason)",
    )
    v.add_argument(
        "--precision",
        choices=("double", "single"),
        default="double",
        help="of the analytic pass (single: faster, less exact; only if asked)",
    )
    v.add_argument(
        "--tolerance-surface",
        type=_tolerance,
        metavar="X",
        help="allowed distance from the exact surface (default: each mesh's own)",
    )
    v.add_argument(
        "--tolerance-normal-deg",
        type=_tolerance,
        metavar="Y",
        help="allowed normal angle (default: each mesh's own face-normal spread)",
    )
    v.add_argument(
        "--target-gap",
        type=_target,
        metavar="X",
        help="the mesh trade: each object's resolution for a gap of at most X (scene units)",
    )
    v.add_argument(
        "--target-normal-deg",
        type=_target,
        metavar="Y",
        help="the mesh trade: each object's resolution for face normals within Y degrees",
    )
    v.add_argument(
        "--min-coverage",
        type=_share_of,
        metavar="SHARE",
        help="fail a file that checks less than SHARE (0.9 or 90%%) of the rays Blender's "
        "ray casting stops on (default: no such failure; below half, a warning)",
    )
    v.add_argument(
        "--coarse-share",
        type=_share_of,
        metavar="SHARE",
        default=COARSE_SHARE,
        help="a mesh whose deepest gap is more than SHARE of its size is coarse: said, and "
        f"marked (default {COARSE_SHARE:g})",
    )
    v.add_argument(
        "--coarse-uncovered",
        action="store_true",
        help="count the rays on coarse meshes as not covered (for --min-coverage)",
    )
    v.add_argument("--report", required=True, help="OUT.json, or a folder for several scenes")
    v.add_argument(
        "--images",
        metavar="DIR",
        help="PNG maps per scene and its overlay snapshot: DIR/<scene>/*.png",
    )
    _view_options(v)
    v.add_argument("--save", metavar="OUT.blend|DIR", help="a copy with baked overlays")
    v.add_argument(
        "--overlays",
        type=_overlays,
        metavar="LIST",
        default=None,
        help="what --save bakes and the snapshot shows, comma-separated from "
        f"{', '.join(CATEGORIES)}, or all (default: {','.join(DEFAULT_CATEGORIES)})",
    )
    v.add_argument(
        "--snapshot-view",
        choices=("camera", "side"),
        default="camera",
        help="the snapshot's view: the rays' camera, or a side view framing the scene",
    )
    v.add_argument(
        "--root",
        metavar="PATH",
        help="outputs are named by each file's path under PATH (default: the folder the "
        "files share): DIR/a/scene.json for PATH/a/scene.blend",
    )
    v.add_argument("--jobs", type=_positive_int, default=1, help="worker processes")
    v.add_argument("--quiet", action="store_true", help="no progress on stderr")
    v.add_argument(
        "--summary",
        metavar="NAME.json",
        help="the summary's name in the report "
        "folder (default summary.json): one per task of a farm",
    )
    v.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run the files on a Dask cluster, given its scheduler's address (tcp://host:8786)",
    )
    _exit_zero(v)
    v.set_defaults(run=run_validate)

    merge = sub.add_parser("merge", help="merge per-file reports into a summary")
    merge.add_argument(
        "reports", nargs="+", metavar="REPORT.json|DIR", help="reports, or folders of them"
    )
    merge.add_argument("--out", required=True, help="SUMMARY.json")
    merge.add_argument(
        "--images",
        metavar="DIR",
        action="append",
        help="a folder the reports' maps were written to (validate --images), from which "
        "--html may take pictures besides each report's own folder (repeatable)",
    )
    _view_options(merge)
    _exit_zero(merge)
    merge.set_defaults(run=run_merge)
    return parser


def _bounds(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--bounds",
        choices=BOUNDS_MODES,
        default="tight",
        type=lambda text: "exercise" if text == "seed" else text,  # its former name
        help="each object's bounds: its exact extent (tight), or the exercise's rectangles "
        "(a box's vertices' min/max, a cylinder's end points +- r, a sphere's C +- r)",
    )


def _view_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--junit", metavar="FILE.xml", help="JUnit XML: a testcase per file")
    parser.add_argument(
        "--html", metavar="DIR", help="DIR/index.html with each file's maps (implies --images)"
    )


def _check_views(args, inputs: list) -> None:
    """--junit and --html outputs, checked before any work is done."""
    if args.junit:
        _output(args.junit, inputs, "JUnit file")
    if args.html:
        _output(str(Path(args.html) / "index.html"), inputs, "HTML report")


def _write_views(args, cases: list[dict]) -> None:
    if args.junit:
        from .outputs.ci.junit import write_junit

        write_junit(args.junit, cases)
    if args.html:
        from .outputs.ci.html import write_html

        _, missing = write_html(args.html, cases)
        for line in missing:  # what a report named and the page does not show
            print(f"{PROG}: {line}", file=sys.stderr)


def _exit_zero(parser: Parser) -> None:
    parser.add_argument(
        "--exit-zero",
        action="store_true",
        help="exit 0 once the reports are written (for farms: the verdicts are in them)",
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


MIN_SIDE, MAX_SIDE = 4, 65536  # Blender's render resolution, a side


def _pixels(text: str) -> int:
    value = _positive_int(text)
    if not MIN_SIDE <= value <= MAX_SIDE:
        raise argparse.ArgumentTypeError(
            f"Blender renders {MIN_SIDE} to {MAX_SIDE:,} pixels a side, not {value:,}"
        )
    return value


def _stride(text: str) -> int:
    value = _positive_int(text)
    if value > MAX_SIDE:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_SIDE:,} (a frame's largest side), not {value:,}"
        )
    return value


def _frame(text: str) -> int:
    from .farm.plan import FRAME_RANGE

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if abs(value) > FRAME_RANGE:
        raise argparse.ArgumentTypeError(f"Blender's frames are within +-{FRAME_RANGE:,}")
    return value


def _share_of(text: str) -> float:
    """A share in [0, 1], written 0.9 or 90%."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a share: {text!r} (0.9 or 90%)") from None
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1 (0% and 100%), not {text}")
    return value


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value >= 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, not {text}")
    return value


def _target(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, not {text}")
    return value


def _overlays(text: str) -> tuple[str, ...]:
    try:
        return parse_categories(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _output(path: str, inputs: list, what: str = "report") -> Path:
    out = Path(path)
    if any(out.resolve() == Path(i).resolve() for i in inputs):
        raise InputError(f"refusing to overwrite an input file: {out}")
    return check_writable(out, what)


def run_demo(args) -> int:
    from .blender.demo import run_demo as demo

    _, report = demo(args.out)
    written = ", ".join(
        str(Path(args.out) / f) for f in ("report.json", "seed.blend", "snapshot.png")
    )
    print(f"\nwrote {written}")
    return OK if report["summary"]["passed"] else DISAGREE


def run_cast(args) -> int:
    from .analytic.inputs import read_primitives, read_rays
    from .analytic.model import SceneObject
    from .analytic.tracer import trace
    from .judge.verdict import judge
    from .outputs.report import build_report, write_json

    out = _output(args.report, [args.primitives, args.rays])
    shapes = read_primitives(args.primitives)
    rays = read_rays(args.rays)
    result = trace(rays, shapes, args.bounds, precision=args.precision)
    objects = [SceneObject(s.name, s) for s in shapes]
    source = {"primitives": args.primitives, "rays": args.rays}
    report = build_report(judge(objects, result), source=source)
    if not shapes:
        report["warnings"].append("nothing to check: the primitives file lists no objects")
    write_json(out, report)
    _warn(report)
    _say(_summary_line(report, out), out)
    return OK


def run_validate(args) -> int:
    from .farm.plan import parse_frames, plan
    from .outputs.request import Options

    if args.jobs > 1 and args.inside_blender:
        raise InputError("--jobs needs the bpy module: run `python -m addon validate` for that")
    if args.dask is not None and args.inside_blender:
        raise InputError("--dask needs the command line's Python: run `python -m addon validate`")
    if args.dask is not None and args.jobs > 1:
        raise InputError("--dask runs the files on the cluster's workers: leave out --jobs")
    if args.rays:
        from .analytic.inputs import read_rays

        read_rays(args.rays)  # bad rays are bad input for every file: refuse them up front
        if args.images:
            raise InputError("--images draws the camera's pixel grid: leave out --rays")
        if args.camera or args.resolution or args.stride != 1:
            raise InputError("--camera, --resolution and --stride are for camera rays, not --rays")
    options = Options(
        rays=args.rays,
        camera=args.camera,
        scene=args.scene,
        view_layer=args.view_layer,
        resolution=tuple(args.resolution) if args.resolution else None,
        stride=args.stride,
        bounds=args.bounds,
        compare=args.compare,
        tolerance_surface=args.tolerance_surface,
        tolerance_normal_deg=args.tolerance_normal_deg,
        precision=args.precision,
        cull_list=args.cull_list,
        overlays=args.overlays or DEFAULT_CATEGORIES,
        snapshot_view=args.snapshot_view,
        target_gap=args.target_gap,
        target_normal_deg=args.target_normal_deg,
        min_coverage=args.min_coverage,
        coarse_share=args.coarse_share,
        coarse_uncovered=args.coarse_uncovered,
    )
    if args.target_normal_deg is not None and args.target_normal_deg >= 180:
        raise InputError(f"--target-normal-deg must be below 180, not {args.target_normal_deg:g}")
    _check_views(args, args.scenes + ([args.rays] if args.rays else []))
    images = args.images or (args.html if args.html and not args.rays else None)
    frames = parse_frames(args.frames) if args.frames else None
    if args.frame is not None:
        frames = [args.frame]
    tasks, summary_path = plan(
        args.scenes, args.report, images, args.save, options, args.root, args.summary, frames
    )
    with Claim(summary_path or tasks[0].report, "summary" if summary_path else "report"):
        return _validate_planned(args, tasks, summary_path)


def _validate_planned(args, tasks: list, summary_path: str | None) -> int:
    from .farm.local import run, stderr_progress
    from .outputs.ci.cases import file_case
    from .outputs.schema import entry_from_report, summarise

    progress = None if args.quiet else stderr_progress

    def case(report: dict, task, name: str) -> dict:
        return file_case(report, name, task.report, (task.images,) if task.images else ())

    if summary_path is None:  # one scene, one report: a bad file is bad input
        report = _validate_one(args, tasks[0])
        _warn(report)
        _write_views(args, [case(report, tasks[0], tasks[0].report)])
        if progress:
            _say(_summary_line(report, Path(tasks[0].report)), tasks[0].report)
        return _verdict(args, OK if report["summary"]["passed"] else DISAGREE)
    from .outputs.report import write_json

    if args.dask is not None:
        from .farm.on_dask import run_on_dask

        reports = run_on_dask(tasks, args.dask, progress)
    else:
        reports = run(tasks, args.jobs, progress, _share(args))
    base = Path(summary_path).parent
    entries, cases = [], []
    for task, report in zip(tasks, reports, strict=True):
        if report.get("error"):
            write_json(task.report, report)  # so that merge sees every file
            print(f"{PROG}: {report['error']}", file=sys.stderr)
        _warn(report)
        name = str(Path(task.report).relative_to(base))
        entries.append(entry_from_report(report, name))
        cases.append(case(report, task, name))
    summary = summarise(entries)
    write_json(summary_path, summary, "summary")
    _write_views(args, cases)
    t = summary["totals"]
    if progress:
        print(
            f"{t['files']} files: {t['passed']} passed, {t['failed']} failed, "
            f"{t['skipped']} with nothing to check, {t['errors']} unreadable"
            f"{_totals_coverage(t)}; summary: {summary_path}"
        )
    if t["errors"]:
        return _verdict(args, BAD_INPUT)
    return _verdict(args, OK if summary["passed"] else DISAGREE)


def _validate_one(args, task) -> dict:
    """A single file's report, here or on the Dask cluster; InputError for a bad file."""
    if args.dask is None:
        from .blender.validate import validate_file

        return validate_file(task, _share(args))
    from .farm.on_dask import run_on_dask

    report = run_on_dask([task], args.dask)[0]
    if report.get("error"):
        raise InputError(report["error"])
    return report


def _share(args):
    """How this process shares recognition out: over every core, in forked processes (none
    inside Blender, whose process they would copy)."""
    if args.inside_blender:
        return None
    from .farm.pool import forked

    return forked(os.cpu_count() or 1)


def _verdict(args, status: int) -> int:
    """The exit status of a run whose reports are written: the verdict's, or 0 with
    --exit-zero (a report that could not be written raised InputError before this)."""
    return OK if args.exit_zero else status


# Warnings said on stderr too (with --quiet as well): what a pipeline must not miss.
ALWAYS_SAID = (
    "nothing to check",
    "--camera auto",
    "snapshot:",
    "viewport and render differ:",
    "coverage:",
    "coarse meshes:",
    "file written by a newer Blender",
)


def _warn(report: dict) -> None:
    """One line on stderr for each such warning: nothing to check, "auto" a camera's name."""
    name = report["source"].get("file") or report["source"].get("primitives")
    for warning in report.get("warnings", []):
        if warning.startswith(ALWAYS_SAID):
            print(f"{PROG}: {name}: {warning}", file=sys.stderr)


def run_merge(args) -> int:
    out = _output(args.out, [], "summary")
    _check_views(args, [])
    with Claim(out, "summary"):
        return _merge_claimed(args, out)


def _merge_claimed(args, out: Path) -> int:
    from .farm.merge import merge
    from .outputs.ci.cases import file_case
    from .outputs.report import write_json

    cases: list[dict] = []
    images = tuple(args.images or ())
    for folder in images:
        if not Path(folder).is_dir():
            raise InputError(f"--images {folder}: not a folder")

    def keep(report: dict, name: str, path: Path, tree: Path) -> None:
        cases.append(file_case(report, name, path, (tree, *images)))  # not whole reports

    summary, read = merge(args.reports, out, keep)
    out = _output(args.out, read, "summary")  # a summary among the inputs may be replaced
    _check_views(args, read)
    write_json(out, summary, "summary")
    _write_views(args, cases)
    for entry in summary["files"]:
        if entry["status"] == "error":
            print(f"{PROG}: {entry['report']}: {entry['reason']}", file=sys.stderr)
    t = summary["totals"]
    print(
        f"{t['files']} reports merged: {t['passed']} passed, {t['failed']} failed, "
        f"{t['skipped']} with nothing to check, {t['errors']} unreadable"
        f"{_totals_coverage(t)}; summary: {out}",
        file=_line_stream(out),
    )
    return _verdict(args, OK if summary["passed"] else (BAD_INPUT if t["errors"] else DISAGREE))


def _totals_coverage(totals: dict) -> str:
    """ ", 97.1% of Blender's hits checked" across the files compared, or nothing."""
    if totals.get("coverage") is None:
        return ""
    return f", {totals['coverage']:.1%} of Blender's {totals['ray_cast_hits']:,} hits checked"


def _line_stream(output: str | Path):
    """Where a run's last line goes: standard output, unless its output went into a stream
    (``-``, /dev/stdout, a pipe): then standard error, so the stream holds the output alone."""
    return sys.stderr if stream_kind(output) is not None else sys.stdout


def _say(line: str, output: str | Path) -> None:
    print(line, file=_line_stream(output))


def _summary_line(report: dict, out: Path) -> str:
    """The run's last line: what was cast and hit, the verdict against the engine that
    gave Blender's answer, what share of Blender's hits it checked, and any failure."""
    s = report["summary"]
    line = (
        f"{s['rays']:,} rays, {s['hits']:,} hit, {s['pairs_culled']:,}/{s['pairs']:,} pairs culled"
    )
    if s.get("disagreements") is not None:
        engine = ENGINE_NAMES.get(report.get("compare"), report.get("compare"))
        line += f", {s['disagreements']:,} disagree with {engine}"
    words = coverage_words(s.get("coverage"))
    if words:
        line += f"; {words}"
    failures = s.get("failures") or []
    if failures:
        line += f"; FAILED: {failures[0]}" + (
            f" (and {len(failures) - 1} more)" if failures[1:] else ""
        )
    return f"{line}; report: {out}"


def main(argv: list[str] | None = None, inside_blender: bool = False) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        args.inside_blender = inside_blender
        from .analytic.memory import our_work, own_process

        if inside_blender:  # Blender's process: our conditions only while the command runs
            with our_work():
                return args.run(args)
        # Our own process: small pages and freed arrays' pages kept for reuse, for good
        # (recognition may fork onto every core: ``_share``).
        own_process()
        blender_exit_on_stderr()
        return args.run(args)
    except InputError as err:
        print(f"{PROG}: {err}" if not str(err).startswith(PROG) else str(err), file=sys.stderr)
        return BAD_INPUT
    except OSError as err:  # a path the checks above let through: still one line
        print(f"{PROG}: {err}", file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; nothing more written", file=sys.stderr)
        return 130
    except Exception as err:  # a bug, not a verdict: never the exit status of a FAIL
        import traceback

        print(f"{PROG}: internal error (a bug, no verdict): {type(err).__name__}: {err}",
              file=sys.stderr)  # fmt: skip
        traceback.print_exc()
        return FAULT


if __name__ == "__main__":
    sys.exit(main())
