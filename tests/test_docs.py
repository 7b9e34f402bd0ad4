"""The README and docs/: the generated parts as the code makes them now, every page reachable
from the README, every link and anchor there, and the options and make targets they name
real. Runs tools/docs.py in this process (numpy and the parser: no Blender, no network)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
from helpers.cli import ROOT

README = ROOT / "README.md"
DOCS = ROOT / "docs"
# Written by make bench / make accuracy, not by hand and not by tools/docs.py.
MEASURED = {"BENCHMARKS.md", "ACCURACY.md", "FARM.md", "PEER.md"}
# Options of other programs the pages show (dask scheduler / dask worker).
FOREIGN_OPTIONS = {"--port", "--nthreads", "--nworkers"}
REGENERATE = "run `.venv/bin/python tools/docs.py` (part of `make docs`) and commit the pages"


def _tool():
    spec = importlib.util.spec_from_file_location("docs_tool", ROOT / "tools" / "docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tool():
    return _tool()


def _text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def _prose(text: str) -> str:
    """The text without fenced code blocks (whose brackets are JSON, not links)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _links(page: Path) -> list[str]:
    return LINK.findall(_prose(page.read_text(encoding="utf-8")))


def _slug(heading: str) -> str:
    """The anchor GitHub gives a heading."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(page.read_text(encoding="utf-8")).splitlines():
        if match := re.match(r"#{1,6} (.+)", line):
            slug = _slug(match[1])
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _local(page: Path, link: str) -> tuple[Path, str] | None:
    """The file and anchor a relative link names, or None for a link out."""
    if re.match(r"[a-z][a-z0-9+.-]*:", link, re.I):
        return None
    path, _, anchor = link.partition("#")
    return (page.parent / path).resolve() if path else page, anchor


# -- (1) generated parts ------------------------------------------------------------------


def test_generated_parts_are_what_the_code_makes_now(tool, tmp_path):
    assert tool.main(["--out", str(tmp_path)]) == 0
    made = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.md"))
    assert made, "tools/docs.py wrote no page"
    stale = [rel for rel in made if (tmp_path / rel).read_text("utf-8") != _text(ROOT / rel)]
    assert not stale, f"stale generated parts in {', '.join(stale)}: {REGENERATE}"


def test_every_block_is_on_a_page_and_every_page_names_real_blocks(tool):
    assert set(tool.blocks()) <= tool.used_blocks(), "a generated block is on no page"
    assert tool.used_blocks() <= set(tool.blocks())


def test_the_reference_is_generated_from_the_parser_and_the_kinds(tool):
    """Every option of every subcommand is in CLI.md, every kind's field in REPORT.md."""
    from addon.analytic.kinds import READERS

    cli = (DOCS / "CLI.md").read_text("utf-8")
    for name, _, parser in tool._subcommands():
        assert f"## {name}" in cli
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}`" in cli, f"{name} {flag} is not in docs/CLI.md"
    report = (DOCS / "REPORT.md").read_text("utf-8")
    for name, cls in READERS.items():
        for form in cls.JSON:
            for field in form:
                assert f'"kind": "{name}"' in report and f"| `{field}` |" in report


def test_every_key_a_report_has_is_described(tool):
    """The keys of a real report (and summary) are the generated lists; each must also be
    in REPORT.md's hand-written description (a new key fails here until it is)."""
    report = tool.exercise_report()
    keys = set(report) | set(report["summary"])
    for listed in ("objects", "rays"):
        keys |= {k for entry in report[listed] for k in entry}
    from addon.outputs.schema import entry_from_report, summarise

    summary = summarise([entry_from_report(report, "exercise.json")])
    keys |= set(summary) | set(summary["totals"]) | {k for f in summary["files"] for k in f}
    prose = _without_blocks(_text(DOCS / "REPORT.md"), tool)
    missing = sorted(k for k in keys if f'"{k}"' not in prose)
    assert not missing, f"docs/REPORT.md does not describe the keys {', '.join(missing)}"


# -- (2) size, reachability, links --------------------------------------------------------


def test_readme_starts_small():
    lines = README.read_text("utf-8").splitlines()
    assert len(lines) <= 200, f"README.md is {len(lines)} lines: move detail into docs/"


def test_every_docs_page_is_reachable_from_the_readme():
    seen, todo = set(), [README.resolve()]
    while todo:
        page = todo.pop()
        if page in seen or page.suffix != ".md" or not page.exists():
            continue
        seen.add(page)
        todo += [t[0] for link in _links(page) if (t := _local(page, link))]
    lost = [p.relative_to(ROOT).as_posix() for p in DOCS.rglob("*.md") if p.resolve() not in seen]
    assert not lost, f"pages no link from README.md leads to: {', '.join(sorted(lost))}"


def test_every_relative_link_and_anchor_exists():
    broken = []
    for page in _pages():
        for link in _links(page):
            target = _local(page, link)
            if target is None:
                continue
            path, anchor = target
            where = f"{page.relative_to(ROOT)}: {link}"
            if not path.exists():
                broken.append(f"{where} (no such file)")
            elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
                broken.append(f"{where} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


# -- (3) the quick start ------------------------------------------------------------------


def test_quick_start_is_make_demo_and_make_test():
    text = README.read_text("utf-8")
    section = re.search(r"^## Quick start\n(.*?)(?=^## )", text, re.S | re.M)
    assert section, "README.md has no Quick start section"
    blocks = re.findall(r"^```\w*\n(.*?)^```", section[1], re.S | re.M)
    assert blocks, "the Quick start shows no commands"
    commands = [line.split("#")[0].strip() for line in blocks[0].splitlines()]
    assert [c for c in commands if c] == ["make demo", "make test"]


# -- what the pages name ------------------------------------------------------------------


def _hand_written() -> list[Path]:
    return [p for p in _pages() if p.name not in MEASURED]


def _without_blocks(text: str, tool) -> str:
    return tool.MARKER.sub("", text)


def test_every_option_named_exists(tool):
    """An option the prose names is one of the parser's (a renamed option fails here)."""
    known = set(FOREIGN_OPTIONS)
    for _, _, parser in tool._subcommands():
        known |= {f for a in parser._actions for f in a.option_strings}
    flag = re.compile(r"(?<![\w-])--[a-z][a-z0-9]*+(?:-[a-z0-9]++)*+(?!-?\*)")
    unknown = set()
    for page in _hand_written():
        text = _without_blocks(page.read_text("utf-8"), tool)
        unknown |= {f"{page.name}: {f}" for f in flag.findall(text) if f not in known}
    assert not unknown, f"options no subcommand has: {', '.join(sorted(unknown))}"


def test_every_make_target_named_exists(tool):
    makefile = (ROOT / "Makefile").read_text("utf-8")
    targets = set(re.findall(r"^([a-z][\w-]*):", makefile, re.M))
    named = re.compile(r"(?:`|^\s*)make ([a-z][\w-]*)", re.M)
    unknown = set()
    for page in _hand_written():
        text = _without_blocks(page.read_text("utf-8"), tool)
        unknown |= {f"{page.name}: make {t}" for t in named.findall(text) if t not in targets}
    assert not unknown, f"make targets the Makefile lacks: {', '.join(sorted(unknown))}"
