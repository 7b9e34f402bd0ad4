"""Command line: ``python -m addon demo | cast | validate``.

Exit status: 0 all rays agree with Blender's ray_cast (or ``cast`` ran), 1 some
disagree, 2 bad input (one line on stderr naming the problem, no output written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .analytic.shapes import BOUNDS_MODES
from .inputs import InputError

PROG = "analytic-raycast"
OK, DISAGREE, BAD_INPUT = 0, 1, 2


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

    validate = sub.add_parser("validate", help="a .blend scene against Blender's ray_cast")
    validate.add_argument("scene", help="SCENE.blend (opened read-only)")
    validate.set_defaults(run=run_validate)

    for p in (cast, validate):
        p.add_argument("--rays", required=True, help="RAYS.json")
        p.add_argument("--bounds", choices=BOUNDS_MODES, default="tight")
        p.add_argument("--report", required=True, help="OUT.json")
    return parser


def _output(path: str, inputs: list[str]) -> Path:
    out = Path(path)
    if any(out.resolve() == Path(i).resolve() for i in inputs):
        raise InputError(f"refusing to overwrite an input file: {out}")
    if out.is_dir():
        raise InputError(f"report path is a folder: {out}")
    return out


def run_demo(args) -> int:
    from .blender.demo import run_demo as demo

    _, report = demo(args.out)
    written = ", ".join(
        str(Path(args.out) / f) for f in ("report.json", "seed.blend", "snapshot.png")
    )
    print(f"\nwrote {written}")
    return OK if report["summary"]["passed"] else DISAGREE


def run_cast(args) -> int:
    from .analytic.trace import trace
    from .inputs import read_primitives, read_rays
    from .model import SceneObject
    from .report import build_report, write_json

    out = _output(args.report, [args.primitives, args.rays])
    shapes = read_primitives(args.primitives)
    rays = read_rays(args.rays)
    result = trace(rays, shapes, args.bounds)
    objects = [SceneObject(s.name, s) for s in shapes]
    source = {"primitives": args.primitives, "rays": args.rays}
    write_json(out, build_report(objects, result, source=source))
    print(_summary_line(result, None, out))
    return OK


def run_validate(args) -> int:
    from .inputs import read_rays
    from .report import build_report, write_json

    out = _output(args.report, [args.scene, args.rays])
    rays = read_rays(args.rays)
    import bpy  # the Blender part is only needed from here on

    from .blender.analyse import analyse_scene
    from .blender.files import open_blend

    path = open_blend(args.scene)
    analysis = analyse_scene(bpy.context.scene, rays, args.bounds)
    report = build_report(
        analysis.objects,
        analysis.trace,
        analysis.comparison,
        analysis.blender,
        analysis.timings,
        source={"scene": str(path), "rays": args.rays},
    )
    write_json(out, report)
    print(_summary_line(analysis.trace, report["summary"], out))
    return OK if report["summary"]["passed"] else DISAGREE


def _summary_line(result, summary: dict | None, out: Path) -> str:
    hits = int((result.nearest >= 0).sum())
    line = f"{len(result.rays)} rays, {hits} hit, {result.pairs_culled}/{result.pairs} pairs culled"
    if summary is not None:
        line += f", {summary['disagreements']} disagree with ray_cast"
    return f"{line}; report: {out}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except InputError as err:
        print(f"{PROG}: {err}" if not str(err).startswith(PROG) else str(err), file=sys.stderr)
        return BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
