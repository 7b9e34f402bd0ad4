"""The layers and the one direction of dependence between them:

    analytic  <-  judge  <-  outputs  <-  farm  <-  cli
        ^           ^          ^
        +---------- blender ---+          (blender never imports farm or cli)

Each package imports the standard library, numpy and the packages below it; only
``blender`` (and what a worker runs lazily) imports Blender's modules."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from helpers.cli import ROOT

ADDON = ROOT / "addon"
# What each package may import of the add-on (besides itself).
BELOW = {
    "analytic": set(),
    "judge": {"analytic"},
    "outputs": {"analytic", "judge"},
    "farm": {"analytic", "judge", "outputs"},
    "blender": {"analytic", "judge", "outputs"},
    "cli": {"analytic", "judge", "outputs", "farm", "blender"},
    "__main__": {"cli"},
    "__init__": {"blender"},
}
# Imports inside a function that cross a layer on purpose, each with its reason.
LAZY = {
    # The command-line hook Blender calls (blender -c analytic_raycast ...) runs the one parser.
    ("blender/ui/registration.py", "cli"),
    # A worker process (--jobs, Dask) runs one file's check: Blender's side, on its own.
    ("farm/local.py", "blender"),
}
BLENDER_MODULES = ("bpy", "mathutils", "gpu", "bmesh", "gpu_extras", "bl_math", "blf")


def _imports(path: Path):
    """(module imported, relative level, at module level) of every import in a file."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name, 0, id(node) in top) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield node.module or "", node.level, id(node) in top


def _layer_of(path: Path) -> str:
    rel = path.relative_to(ADDON)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _target(path: Path, module: str, level: int) -> str:
    """The add-on's top-level package (or module) an import reaches, '' for others."""
    if level == 0:
        return module.split(".")[1] if module.startswith("addon.") else ""
    base = path.relative_to(ADDON).parent.parts
    up = base[: len(base) - (level - 1)] if level > 1 else base
    parts = [*up, *module.split(".")] if module else list(up)
    return parts[0] if parts else ""


def test_each_layer_imports_only_those_below_it():
    stdlib = set(sys.stdlib_module_names) | {"numpy"}
    broken = []
    for path in sorted(ADDON.rglob("*.py")):
        layer = _layer_of(path)
        rel = str(path.relative_to(ADDON))
        for module, level, top in _imports(path):
            if level == 0 and not module.startswith("addon"):
                name = module.split(".")[0]
                if name in BLENDER_MODULES:
                    if layer != "blender":
                        broken.append(f"{rel} imports {module}: Blender's, outside blender/")
                elif name not in stdlib and layer in ("analytic", "judge", "outputs"):
                    broken.append(f"{rel} imports {module}: not numpy or the standard library")
                continue
            target = _target(path, module, level)
            if target in ("", layer) or target in BELOW[layer]:
                continue
            if not top and (rel, target) in LAZY:
                continue
            broken.append(f"{rel} imports {target} ({'.' * level}{module}): above its layer")
    assert broken == []


def test_the_layers_below_blender_load_no_blender_module():
    """Importing every module of analytic, judge, outputs and farm, and the command line,
    pulls in no Blender module (the farm's worker imports Blender's side only to run)."""
    names = []
    for layer in ("analytic", "judge", "outputs", "farm"):
        for path in sorted((ADDON / layer).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            names.append(".".join(parts))
    code = (
        "import importlib, sys\n"
        f"for name in {names + ['addon.cli']!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {BLENDER_MODULES!r}))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_no_code_outside_a_kind_names_a_kind():
    """One place per kind: outside addon/analytic/kinds/ (and recognise/, a kind's fit) no
    module tests for a kind (by its class or its name): everything iterates the table. The
    seed's own data is the one module that builds particular primitives."""
    from addon.analytic.kinds import KINDS

    classes = {cls.__name__ for cls in KINDS.values()}
    names = set(KINDS) | {cls.kind for cls in KINDS.values()}
    for path in sorted(ADDON.rglob("*.py")):
        rel = path.relative_to(ADDON)
        if rel.parts[:2] in (("analytic", "kinds"), ("analytic", "recognise")):
            continue
        if rel.name == "seed.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Name):
                assert node.id not in classes, (str(rel), node.id, node.lineno)
            if isinstance(node, ast.Compare):
                for side in [node.left, *node.comparators]:
                    if isinstance(side, ast.Constant) and side.value in names:
                        raise AssertionError((str(rel), side.value, node.lineno))
