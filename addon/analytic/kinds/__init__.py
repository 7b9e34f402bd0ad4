"""The primitive kinds: one module each, and the one table everything else iterates.

``KINDS`` maps each kind's class, by its name in snake case (``table_name``:
"elliptic_cylinder" for ``EllipticCylinder``), to the class: the kernels dispatch on it,
and an unknown kind raises instead of running another kind's code. JSON is read through
``READERS``, by the name reports use (``Kind.kind``: "cylinder" for both cylinders). How
meshes are recognised as each kind is ``recognise``'s table.

A new kind is a module here with one class (``base.Kind`` lists what it implements), a
row in ``KINDS`` (and in ``READERS`` for a new JSON kind), and its recogniser in
``recognise``.
"""

from __future__ import annotations

import re

import numpy as np

from .base import (
    BOUNDS_MODES,
    LENGTHS,
    MAX_COORDINATE,
    Bounds,
    Fields,
    ImageDisc,
    ImageEllipse,
    Kind,
    rect,
)
from .box import Box
from .cone import Cone
from .cylinder import Cylinder, EllipticCylinder
from .disc import Disc
from .ellipsoid import Ellipsoid
from .plane import Plane
from .sphere import Sphere


def table_name(cls: type[Kind]) -> str:
    """A kind's class's row in ``KINDS``: its name in snake case ("elliptic_cylinder")."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", cls.__name__).lower()


KINDS: dict[str, type[Kind]] = {
    table_name(cls): cls
    for cls in (Sphere, Ellipsoid, Cylinder, EllipticCylinder, Cone, Box, Plane, Disc)
}
# What a JSON object's "kind" names, and which class reads it (a cylinder with a section
# is an elliptic one).
READERS: dict[str, type[Kind]] = {
    "sphere": Sphere,
    "ellipsoid": Ellipsoid,
    "cylinder": Cylinder,
    "cone": Cone,
    "box": Box,
    "plane": Plane,
    "disc": Disc,
}


def by_class(shapes: list[Kind], among: np.ndarray | None = None) -> dict[type, np.ndarray]:
    """The indices (increasing) of the objects of each class, in the order the classes are
    first met, among ``among`` (indices, increasing) or all: one pass over a scatter's
    10^6 objects, none when they are all of one class (the common case)."""
    at = np.arange(len(shapes)) if among is None else np.asarray(among, dtype=np.int64)
    if not len(at):
        return {}
    classes = (
        [type(shapes[j]) for j in at.tolist()] if among is not None else list(map(type, shapes))
    )
    if len(set(classes)) == 1:
        return {classes[0]: at}
    out: dict[type, list[int]] = {}
    for j, c in zip(at.tolist(), classes, strict=True):
        out.setdefault(c, []).append(j)
    return {c: np.array(js, dtype=np.int64) for c, js in out.items()}


def kind_class(name: str) -> type[Kind]:
    """The class of a row of ``KINDS``; ValueError for one that is not in the table."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"unknown primitive kind {name!r} (known: {', '.join(KINDS)})") from None


__all__ = [
    "BOUNDS_MODES",
    "KINDS",
    "LENGTHS",
    "MAX_COORDINATE",
    "READERS",
    "Bounds",
    "Box",
    "by_class",
    "Cone",
    "Cylinder",
    "Disc",
    "EllipticCylinder",
    "Ellipsoid",
    "Fields",
    "ImageDisc",
    "ImageEllipse",
    "Kind",
    "Plane",
    "Sphere",
    "kind_class",
    "rect",
    "table_name",
]
