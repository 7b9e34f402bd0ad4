"""The kinds' two rooms: a kind's geometry in ``analytic/kinds/<kind>.py``, its recognition
in ``analytic/recognise/<kind>.py``.

No kind module imports another (what kinds share is in the shared modules), none holds
recognition code, and no recogniser module imports another; each room's interface is
listed in one place, its base class's docstring, and that list is the class's."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from helpers.cli import ROOT

from addon.analytic.kinds import KINDS
from addon.analytic.kinds.base import Kind
from addon.analytic.recognise import RECOGNISERS
from addon.analytic.recognise.base import Recogniser

ANALYTIC = ROOT / "addon" / "analytic"
KIND_DIR, RECOGNISE_DIR = ANALYTIC / "kinds", ANALYTIC / "recognise"
# What only recognition knows: its interface's names and its types.
RECOGNITION = {name for name in vars(Recogniser) if not name.startswith("_") and name != "kind"} | {
    "NotPrimitive",
    "Unlikely",
    "Recognition",
    "Mesh",
    "MeshArrays",
    "Deviation",
    "Recogniser",
}


def _modules(folder: Path) -> dict[str, Path]:
    return {p.stem: p for p in sorted(folder.glob("*.py"))}


def _imported(path: Path, package: str) -> set[str]:
    """The modules of ``analytic.<package>`` (and the other analytic packages, by name) a
    file imports, at any level: 'kinds.cone', 'recognise', 'recognise.mesh'."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or "").split(".")
                if parts[:2] == ["addon", "analytic"]:
                    out.add(".".join(parts[2:4]))
                continue
            base = [package] if node.level == 1 else []
            module = ".".join(base + ([node.module] if node.module else []))
            if node.level == 1 and node.module is None:  # from . import x, y
                out |= {f"{package}.{a.name}" for a in node.names}
            out.add(module)
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[:2] == ["addon", "analytic"]:
                    out.add(".".join(parts[2:4]))
    return out


def _kind_modules() -> set[str]:
    return {cls.__module__.rsplit(".", 1)[1] for cls in KINDS.values()}


def test_each_kind_is_one_module_in_each_room():
    """Each kind's class has a module of its own in kinds/, and its recogniser the module of
    the same name in recognise/ (the other modules there are shared: ``mesh``, ...)."""
    homes = {cls: cls.__module__.rsplit(".", 1)[1] for cls in KINDS.values()}
    assert set(homes.values()) <= set(_modules(KIND_DIR))
    for cls, rec in RECOGNISERS.items():
        assert rec.__module__.rsplit(".", 1)[1] == homes[cls], (cls.__name__, rec.__name__)


def test_no_kind_module_imports_another():
    """Nor does a shared module: what two kinds share stands below both."""
    kinds = _kind_modules()
    broken = []
    for name, path in _modules(KIND_DIR).items():
        if name == "__init__":  # the table: it imports them all
            continue
        for module in _imported(path, "kinds"):
            if module.startswith("kinds.") and module.split(".")[1] in kinds - {name}:
                broken.append(f"kinds/{name}.py imports {module}")
    assert broken == []


def test_no_recogniser_module_imports_another():
    """Nor does a shared module (the orchestration takes them through the table)."""
    kinds = _kind_modules()
    broken = []
    for name, path in _modules(RECOGNISE_DIR).items():
        if name == "__init__":  # the table
            continue
        for module in _imported(path, "recognise"):
            if module.startswith("recognise.") and module.split(".")[1] in kinds - {name}:
                broken.append(f"recognise/{name}.py imports {module}")
    assert broken == []


def test_no_kind_module_holds_recognition_code():
    """Nothing in kinds/ imports recognise, defines a recogniser's method or attribute, or
    names a recognition type."""
    broken = []
    for name, path in _modules(KIND_DIR).items():
        if any(m == "recognise" or m.startswith("recognise.") for m in _imported(path, "kinds")):
            broken.append(f"kinds/{name}.py imports recognise")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.ClassDef) and node.name in RECOGNITION:
                broken.append(f"kinds/{name}.py:{node.lineno} defines {node.name}")
            elif isinstance(node, ast.Assign | ast.AnnAssign):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    if isinstance(t, ast.Name) and t.id in RECOGNITION:
                        broken.append(f"kinds/{name}.py:{node.lineno} sets {t.id}")
            elif isinstance(node, ast.Name) and node.id in RECOGNITION:
                broken.append(f"kinds/{name}.py:{node.lineno} names {node.id}")
    assert broken == []


def _named(cls: type) -> set[str]:
    """Every name a class's docstring writes as ``name`` (or ``name(...)``)."""
    return set(re.findall(r"``(\w+)", cls.__doc__))


def _items(cls: type) -> set[str]:
    """The names at the head of the docstring's list items (- ``name``)."""
    return set(re.findall(r"^\s*- ``(\w+)", cls.__doc__, re.M))


def _public(cls: type) -> set[str]:
    names = {n for n in vars(cls) if not n.startswith("_")}
    return names | {n for n in vars(cls).get("__annotations__", {}) if not n.startswith("_")}


def test_each_interface_is_listed_in_one_place():
    """``Kind``'s docstring lists what a kind gives (must, may) and what it is given: all of
    ``Kind``, and nothing else; ``Recogniser``'s lists all of it (its helpers aside)."""
    assert _public(Kind) <= _named(Kind)
    assert _items(Kind) <= _public(Kind)
    given = {"no_resolution", "resolution_for"}  # worked from the rest: not implemented
    assert _public(Recogniser) - given <= _named(Recogniser)
    assert _items(Recogniser) <= _public(Recogniser)
