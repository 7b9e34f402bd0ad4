"""The primitive kinds: one module each, and the one table everything else iterates.

``KINDS`` maps each kind's key to its class: the kernels dispatch on it, the recogniser
tries ``FITS`` in order, JSON is read through ``READERS`` (by the name reports use), and
an unknown kind raises instead of running another kind's code.
"""

from __future__ import annotations

from .base import BOUNDS_MODES, LENGTHS, MAX_COORDINATE, Bounds, Fields, Kind, MeshArrays, rect
from .box import Box
from .cone import Cone
from .cylinder import Cylinder, EllipticCylinder
from .disc import Disc
from .ellipsoid import Ellipsoid
from .plane import Plane
from .sphere import Sphere

KINDS: dict[str, type[Kind]] = {
    cls.key: cls for cls in (Sphere, Ellipsoid, Cylinder, EllipticCylinder, Cone, Box, Plane, Disc)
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
# The recogniser's order: exact kinds before their affine images, a square prism is a box
# and a square circle a plane.
FITS: tuple[type[Kind], ...] = (
    Box,
    Plane,
    Cylinder,
    EllipticCylinder,
    Cone,
    Disc,
    Sphere,
    Ellipsoid,
)
# The kinds an affine map takes each kind to (one canonical shape), in FITS order: what a
# linked duplicate of a mesh recognised as one of them can be.
FAMILIES: dict[type[Kind], tuple[type[Kind], ...]] = {
    cls: family
    for family in (
        (Box,),
        (Plane,),
        (Cylinder, EllipticCylinder),
        (Cone,),
        (Disc,),
        (Sphere, Ellipsoid),
    )
    for cls in family
}


def kind_class(key: str) -> type[Kind]:
    """The class of a kind's key; ValueError for one that is not in the table."""
    try:
        return KINDS[key]
    except KeyError:
        raise ValueError(f"unknown primitive kind {key!r} (known: {', '.join(KINDS)})") from None


__all__ = [
    "BOUNDS_MODES",
    "FAMILIES",
    "FITS",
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
    "Kind",
    "MeshArrays",
    "Plane",
    "Sphere",
    "kind_class",
    "rect",
]
