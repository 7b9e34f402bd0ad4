"""The generated parts of the reference pages, made from the code so that they cannot drift:

- ``cli:synopsis`` and ``cli:<command>``: every subcommand and option of the one parser
  (``addon.cli.build_parser``), with its argument, choices, default and help;
- ``report:formats``: the report's and the summary's format names, and what ``merge``
  reads (``addon.outputs.schema``);
- ``report:keys`` and ``report:summary-keys``: the keys of the report ``cast`` writes
  for the worked exercise (run here, in this process) and of a summary of it;
- ``report:words``: the cull reasons and ray statuses a report writes
  (``addon.analytic.cull.REASONS``, ``addon.judge.compare.STATUS``);
- ``report:kinds``: each kind's JSON forms, field by field (the ``JSON`` attribute of
  each class in ``addon.analytic.kinds.READERS``);
- ``farm:flamenco``: the Flamenco job type's settings (``farm/flamenco/*.js``);
- ``layout:modules``: every module of ``addon/`` with the first paragraph of its
  docstring (read with ``ast``: nothing is imported).

A page holds hand-written prose and, between a pair of markers,

    <!-- BEGIN tools/docs.py NAME -->
    ...
    <!-- END tools/docs.py NAME -->

the block this script writes. Every Markdown page under docs/ and README.md is scanned;
a page without markers is left alone (the bench pages are written by their own tools).

    .venv/bin/python tools/docs.py              rewrite the blocks in place (make docs)
    .venv/bin/python tools/docs.py --out DIR    write the pages to DIR instead
    .venv/bin/python tools/docs.py --check      exit 1 if a page is not what this makes

Needs numpy and the repository on the path, not Blender.
"""

from __future__ import annotations

import argparse
import ast
import copy
import functools
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MARKER = re.compile(
    r"(?P<begin><!-- BEGIN tools/docs\.py (?P<name>[\w:-]+) -->\n)"
    r"(?P<body>.*?)"
    r"(?P<end><!-- END tools/docs\.py (?P=name) -->)",
    re.S,
)
ANY_MARKER = re.compile(r"<!-- (BEGIN|END) tools/docs\.py ([\w:-]+) -->")
COMMAND = ".venv/bin/python -m addon"
WIDTH = 88  # of a synopsis line


class DocsError(Exception):
    """A page whose markers cannot be read, or a block this script does not know."""


# -- the command line ---------------------------------------------------------------------


def _parser():
    from addon.cli import build_parser

    return build_parser()


def _subcommands() -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(name, help, parser) of each subcommand, in the parser's order."""
    parser = _parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {a.dest: a.help or "" for a in sub._choices_actions}
    return [(name, helps.get(name, ""), p) for name, p in sub.choices.items()]


def _options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]


def _metavar(action: argparse.Action) -> str:
    """What follows the option (or stands for the positional), as --help writes it."""
    if action.nargs == 0:
        return ""
    if action.metavar is not None:
        parts = action.metavar if isinstance(action.metavar, tuple) else (action.metavar,)
    elif action.choices is not None:
        parts = ("{" + ",".join(map(str, action.choices)) + "}",)
    elif action.option_strings:
        parts = (action.dest.upper(),)
    else:
        parts = (action.dest,)
    if action.nargs in ("+", "*"):
        return f"{parts[0]} [{parts[0]} …]" if action.nargs == "+" else f"[{parts[0]} …]"
    if isinstance(action.nargs, int) and len(parts) == 1:
        parts = parts * action.nargs
    return " ".join(parts)


def _usage(name: str, parser: argparse.ArgumentParser) -> str:
    """A subcommand's synopsis: positionals and required options first, then the others in
    brackets, wrapped here (argparse's own usage wraps by the terminal's width)."""
    first, rest = [], []
    for action in _options(parser):
        flag = action.option_strings[-1] if action.option_strings else ""
        word = " ".join(w for w in (flag, _metavar(action)) if w)
        if not action.option_strings or action.required:
            first.append(word)
        else:
            rest.append(f"[{word}]")
    return _wrapped([f"{COMMAND} {name}", *first, *rest])


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _code(text: str) -> str:
    return f"`{text}`" if text else ""


def _default(action: argparse.Action) -> str:
    if action.required:
        return "required"
    if action.nargs == 0:
        return "off" if action.default is False else ""
    if action.default is None or action.default == argparse.SUPPRESS:
        return ""
    return _code(str(action.default))


def _argument(action: argparse.Action) -> str:
    if action.choices is not None:
        return " \\| ".join(_code(str(c)) for c in action.choices)
    if not action.option_strings:
        return {"+": "one or more", "*": "any number", "?": "optional"}.get(action.nargs, "")
    text = _code(_cell(_metavar(action)))
    if isinstance(action, argparse._AppendAction):
        text += " (repeatable)"
    return text


def _help(action: argparse.Action, prog: str) -> str:
    """The help string as --help shows it: argparse's %-formatting applied (%% is %)."""
    text = action.help or ""
    if "%" not in text:
        return text
    params = {k: v for k, v in vars(action).items() if v is not argparse.SUPPRESS}
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    return text % dict(params, prog=prog)


def _wrapped(words: list[str], width: int = WIDTH, indent: str = "    ") -> str:
    """Words (an option and its argument stay one word) in lines of at most ``width``."""
    lines, line = [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = indent + word
        else:
            line = f"{line} {word}" if line else word
    return "\n".join([*lines, line])


def cli_synopsis() -> str:
    lines = ["```text"]
    lines += [_usage(name, parser) for name, _, parser in _subcommands()]
    lines.append("```")
    return "\n".join(lines)


def cli_command(wanted: str) -> str:
    found = [(n, s, p) for n, s, p in _subcommands() if n == wanted]
    if not found:
        raise DocsError(f"the parser has no subcommand {wanted!r}")
    ((name, summary, parser),) = found
    lines = [
        f"`{name}`: {summary}.",
        "",
        "```text",
        _usage(name, parser),
        "```",
        "",
        "| option | argument | default | what it does |",
        "| --- | --- | --- | --- |",
    ]
    for action in _options(parser):
        if action.option_strings:
            option = ", ".join(_code(s) for s in action.option_strings)
        else:
            option = _code(_metavar(action))
        help_text = _help(action, parser.prog)
        row = (option, _argument(action), _default(action), _cell(help_text))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


# -- the report ---------------------------------------------------------------------------


def report_formats() -> str:
    from addon.outputs.schema import READS, REPORT_FORMAT, SUMMARY_FORMAT

    reads = ", ".join(_code(f) for f in READS)
    return "\n".join(
        [
            "| | format |",
            "| --- | --- |",
            f"| a report's `format` | {_code(REPORT_FORMAT)} |",
            f"| a summary's `format` | {_code(SUMMARY_FORMAT)} |",
            f"| the reports `merge` reads | {reads} |",
        ]
    )


def report_kinds() -> str:
    from addon.analytic.kinds import READERS

    lines = []
    for name, cls in READERS.items():
        forms = getattr(cls, "JSON", ())
        if not forms:
            raise DocsError(f"kind {name!r} ({cls.__name__}) declares no JSON forms")
        for i, form in enumerate(forms):
            fields = ", ".join(f'"{key}": …' for key in form)
            title = f"`{name}`" + (f", form {i + 1} of {len(forms)}" if len(forms) > 1 else "")
            lines += [
                f'**{title}**: `{{"name": …, "kind": "{name}", {fields}}}`',
                "",
                "| field | what it holds |",
                "| --- | --- |",
            ]
            lines += [f"| `{key}` | {_cell(what)} |" for key, what in form.items()]
            lines.append("")
    return "\n".join(lines).rstrip("\n")


def exercise_report() -> dict:
    """The report ``cast`` writes for the worked exercise, made by running the command
    (its parser and ``run``, in this process, into a temporary folder)."""
    return copy.deepcopy(_exercise_report())


@functools.cache
def _exercise_report() -> dict:
    import contextlib
    import io
    import json
    import tempfile

    from addon.analytic.seed import RAY_DIRECTION, RAY_ORIGINS, seed_shapes

    objects = [{"name": s.name, "kind": s.kind, **s.params()} for s in seed_shapes()]
    rays = [{"origin": o.tolist(), "direction": RAY_DIRECTION.tolist()} for o in RAY_ORIGINS]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "primitives.json").write_text(json.dumps({"objects": objects}))
        (folder / "rays.json").write_text(json.dumps({"rays": rays}))
        argv = ["cast", str(folder / "primitives.json"), "--rays", str(folder / "rays.json")]
        args = _parser().parse_args([*argv, "--report", str(folder / "report.json")])
        args.inside_blender = False
        with contextlib.redirect_stdout(io.StringIO()):
            status = args.run(args)
        if status != 0:
            raise DocsError(f"cast of the worked exercise exited {status}")
        return json.loads((folder / "report.json").read_text())


def _keys(entries) -> str:
    """The keys of a dict, or of every dict in a list, in order of first appearance."""
    if isinstance(entries, dict):
        entries = [entries]
    seen: dict[str, None] = {}
    for entry in entries:
        seen |= dict.fromkeys(entry)
    return ", ".join(_code(k) for k in seen)


def report_keys() -> str:
    report = exercise_report()
    return "\n".join(
        [
            f"- the report: {_keys(report)};",
            f"- each of `objects`: {_keys(report['objects'])};",
            f"- each of `rays`: {_keys(report['rays'])};",
            f"- `summary`: {_keys(report['summary'])}.",
        ]
    )


def summary_keys() -> str:
    from addon.outputs.schema import entry_from_report, error_report, summarise

    report = exercise_report()
    entries = [
        entry_from_report(report, "exercise.json"),
        entry_from_report(error_report("unreadable.blend", "why"), "unreadable.json"),
    ]
    summary = summarise(entries)
    return "\n".join(
        [
            f"- the summary: {_keys(summary)};",
            f"- each of `files`: {_keys(summary['files'])};",
            f"- `totals`: {_keys(summary['totals'])}.",
        ]
    )


def report_words() -> str:
    from addon.analytic.cull import CANDIDATE, REASONS
    from addon.judge.compare import STATUS

    culled = ", ".join(_code(why) for code, why in REASONS.items() if code != CANDIDATE)
    statuses = ", ".join(_code(status) for status in STATUS.values())
    return "\n".join(
        [
            f"- The reasons a listed ray's `culled_by` counts and its `culled` names: {culled}.",
            f"- A compared ray's `status`: {statuses} (without a comparison, `not compared`).",
        ]
    )


# -- the farm -----------------------------------------------------------------------------

SETTING = re.compile(
    r"\{\s*key:\s*\"(?P<key>\w+)\"(?P<body>.*?)description:\s*\"(?P<what>(?:[^\"\\]|\\.)*)\"\s*\}",
    re.S,
)


def farm_flamenco() -> str:
    (script,) = sorted((ROOT / "farm" / "flamenco").glob("*.js"))
    settings = list(SETTING.finditer(script.read_text(encoding="utf-8")))
    if not settings:
        raise DocsError(f"{script.relative_to(ROOT)}: no settings found")
    lines = [
        f"From `{script.relative_to(ROOT)}`:",
        "",
        "| setting | type | default | what it holds |",
        "| --- | --- | --- | --- |",
    ]
    for match in settings:
        body = match["body"]
        kind = re.search(r"type:\s*\"(\w+)\"", body)
        default = re.search(r"default:\s*(\"(?:[^\"\\]|\\.)*\"|[\w.]+)", body)
        need = "required" if re.search(r"required:\s*true", body) else ""
        value = default[1] if default else need
        if value.startswith('"'):
            value = value[1:-1]
        shown = _code(value) if value and value != "required" else value
        row = (_code(match["key"]), kind[1] if kind else "", shown, _cell(match["what"]))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


# -- the code's layout --------------------------------------------------------------------


def _first_paragraph(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    return " ".join(doc.split("\n\n")[0].split()) if doc else ""


def layout_modules() -> str:
    """Each package of addon/ with its modules, by folder; a package without a docstring
    of its own is listed by its modules."""
    addon = ROOT / "addon"
    folders: dict[Path, list[Path]] = {}
    for path in sorted(addon.rglob("*.py")):
        if "__pycache__" not in path.parts:
            folders.setdefault(path.parent, []).append(path)
    lines = []
    for folder in sorted(folders, key=lambda f: f.relative_to(ROOT).parts):
        rel = folder.relative_to(ROOT).as_posix()
        lines += ["", f"**`{rel}/`**", ""]
        for path in folders[folder]:
            what = _first_paragraph(path)
            name = path.name
            if name == "__main__.py" and not what:
                what = "`python -m addon`: runs `cli.main`."
            if name == "__init__.py" and not what:
                continue
            lines.append(f"- `{name}`: {what or '(no docstring)'}")
    return "\n".join(lines).strip("\n")


# -- the pages ----------------------------------------------------------------------------


def blocks() -> dict[str, Callable[[], str]]:
    """Every block this script writes, by the name its markers give."""
    made: dict[str, Callable[[], str]] = {"cli:synopsis": cli_synopsis}
    for name, _, _ in _subcommands():
        made[f"cli:{name}"] = lambda name=name: cli_command(name)
    made |= {
        "report:formats": report_formats,
        "report:keys": report_keys,
        "report:summary-keys": summary_keys,
        "report:kinds": report_kinds,
        "report:words": report_words,
        "farm:flamenco": farm_flamenco,
        "layout:modules": layout_modules,
    }
    return made


def pages(root: Path = ROOT) -> list[Path]:
    """The Markdown pages that may hold blocks: README.md and docs/**/*.md."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def render(text: str, where: str = "page", made: dict | None = None) -> str:
    """The page with each of its blocks as this script writes it now."""
    made = blocks() if made is None else made
    cache: dict[str, str] = {}

    def one(match: re.Match) -> str:
        name = match["name"]
        if name not in made:
            raise DocsError(f"{where}: no block named {name!r} (known: {', '.join(made)})")
        if name not in cache:
            cache[name] = made[name]().rstrip("\n")
        return f"{match['begin']}{cache[name]}\n{match['end']}"

    out = MARKER.sub(one, text)
    # Every marker must have been part of a pair.
    paired = {m.start() for m in MARKER.finditer(text)}
    for match in ANY_MARKER.finditer(text):
        if match[1] == "BEGIN" and match.start() not in paired:
            raise DocsError(f"{where}: BEGIN {match[2]} without its END")
    if len(ANY_MARKER.findall(out)) != 2 * len(paired):
        raise DocsError(f"{where}: an END marker without its BEGIN")
    return out


def generate(root: Path = ROOT) -> dict[str, str]:
    """Each page that holds a block (its path under ``root``) and its text as made now."""
    made = blocks()
    out = {}
    for page in pages(root):
        if not page.exists():
            continue
        text = page.read_text(encoding="utf-8")
        if ANY_MARKER.search(text):
            rel = page.relative_to(root).as_posix()
            out[rel] = render(text, rel, made)
    return out


def used_blocks(root: Path = ROOT) -> set[str]:
    """The block names the pages' markers give."""
    names = set()
    for page in pages(root):
        if page.exists():
            names |= {m[2] for m in ANY_MARKER.finditer(page.read_text(encoding="utf-8"))}
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", metavar="DIR", help="write the pages under DIR, not in place")
    parser.add_argument("--check", action="store_true", help="exit 1 if a page is stale")
    args = parser.parse_args(argv)
    try:
        made = generate(ROOT)
    except DocsError as err:
        print(f"tools/docs.py: {err}", file=sys.stderr)
        return 2
    missing = sorted(set(blocks()) - used_blocks(ROOT))
    if missing:
        print(f"tools/docs.py: no page holds the block(s) {', '.join(missing)}", file=sys.stderr)
        return 2
    stale = [rel for rel, text in made.items() if (ROOT / rel).read_text("utf-8") != text]
    if args.check:
        for rel in stale:
            print(f"{rel} is stale: run .venv/bin/python tools/docs.py", file=sys.stderr)
        return 1 if stale else 0
    base = Path(args.out) if args.out else ROOT
    for rel, text in made.items():
        target = base / rel
        if args.out or rel in stale:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8")
    if not args.out:
        print(f"tools/docs.py: {len(stale)} of {len(made)} page(s) rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
