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
