"""Reading the user's JSON files, with one clear line for anything wrong in them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .analytic.rays import Rays, make_rays
from .analytic.shapes import KINDS, Shape


class InputError(Exception):
    """Bad input: the message names the file, the entry and the problem, in one line."""


def load_json(path: str | Path, what: str) -> object:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"cannot read {what} file {path}: {err}") from None
    try:
        return json.loads(text)  # NaN and Infinity read as floats: checked entry by entry
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: not valid JSON ({err.msg} at line {err.lineno})") from None


def _vector(value, where: str) -> list[float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)
    ):
        raise InputError(f"{where} must be a list of 3 numbers, got {json.dumps(value)[:60]}")
    if not all(math.isfinite(c) for c in value):
        raise InputError(f"{where} is not finite: {value}")
    return [float(c) for c in value]


def _entries(data, key: str, path: Path) -> list:
    if not isinstance(data, dict) or not isinstance(data.get(key), list):
        raise InputError(f'{path}: expected an object with a "{key}" list')
    return data[key]


def read_rays(path: str | Path) -> Rays:
    """RAYS.json: {"rays": [{"origin": [x, y, z], "direction": [dx, dy, dz]}, ...]}."""
    path = Path(path)
    entries = _entries(load_json(path, "rays"), "rays", path)
    if not entries:
        raise InputError(f"{path}: the rays list is empty")
    try:  # the whole file as arrays at once; a malformed file is read entry by entry below
        origins = np.array([ray["origin"] for ray in entries], dtype=np.float64)
        directions = np.array([ray["direction"] for ray in entries], dtype=np.float64)
        good = (
            origins.shape == directions.shape == (len(entries), 3)
            and np.isfinite(origins).all()
            and np.isfinite(directions).all()
            and np.any(directions != 0, axis=1).all()
            # numbers only: numpy would take True or "1.5" for a coordinate
            and all(
                type(c) in (int, float) for r in entries for c in (*r["origin"], *r["direction"])
            )
        )
    except (TypeError, KeyError, ValueError):
        good = False
    if good:
        return make_rays(origins, directions)
    origins = np.empty((len(entries), 3))
    directions = np.empty((len(entries), 3))
    for i, ray in enumerate(entries):  # find and name the first bad entry
        where = f"{path}: ray {i}"
        if not isinstance(ray, dict):
            raise InputError(f"{where} must be an object with origin and direction")
        origins[i] = _vector(ray.get("origin"), f"{where} origin")
        directions[i] = _vector(ray.get("direction"), f"{where} direction")
        if not any(directions[i]):
            raise InputError(f"{where} direction is zero")
    return make_rays(origins, directions)


def read_primitives(path: str | Path) -> list[Shape]:
    """PRIMITIVES.json: {"objects": [{"name", "kind", ...seed parameters}, ...]}."""
    path = Path(path)
    entries = _entries(load_json(path, "primitives"), "objects", path)
    shapes: list[Shape] = []
    names: set[str] = set()
    for i, obj in enumerate(entries):
        if not isinstance(obj, dict):
            raise InputError(f"{path}: object {i} must be a JSON object")
        name = obj.get("name", f"object {i}")
        where = f"{path}: object {i} ({name})"
        if not isinstance(name, str) or not name:
            raise InputError(f"{path}: object {i} needs a non-empty name")
        if name in names:
            raise InputError(f"{where}: the name is used twice")
        names.add(name)
        kind = obj.get("kind")
        if kind not in KINDS:
            raise InputError(f"{where}: unknown kind {kind!r} (sphere, cylinder or box)")
        try:
            if kind == "sphere":
                shape = KINDS[kind](
                    name,
                    _vector(obj.get("center"), f"{where} center"),
                    _number(obj.get("radius"), f"{where} radius"),
                )
            elif kind == "cylinder":
                capped = obj.get("capped", True)
                if not isinstance(capped, bool):
                    raise InputError(f"{where}: capped must be true or false")
                shape = KINDS[kind](
                    name,
                    _vector(obj.get("c1"), f"{where} c1"),
                    _vector(obj.get("c2"), f"{where} c2"),
                    _number(obj.get("radius"), f"{where} radius"),
                    capped,
                )
            else:
                edges = obj.get("edges")
                if not isinstance(edges, list) or len(edges) != 3:
                    raise InputError(f"{where}: edges must be a list of 3 vectors")
                shape = KINDS[kind](
                    name,
                    _vector(obj.get("apex"), f"{where} apex"),
                    [_vector(e, f"{where} edge {k + 1}") for k, e in enumerate(edges)],
                )
        except ValueError as err:
            raise InputError(f"{where}: {err}") from None
        shapes.append(shape)
    return shapes


def _number(value, where: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise InputError(f"{where} must be a number, got {json.dumps(value)[:40]}")
    if not math.isfinite(value):
        raise InputError(f"{where} is not finite")
    return float(value)
