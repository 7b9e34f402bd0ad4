"""Meshes as primitives: one recogniser a kind (``recognise/<kind>.py``, ``base.Recogniser``
lists what one gives), and the tables the recogniser iterates.

``RECOGNISERS`` maps each kind's class (``kinds.KINDS``) to its recogniser; ``FITS`` is
the order the recogniser tries them in, and ``FAMILIES`` says, per kind, which kinds an
affine map takes it to (what a linked duplicate of a mesh recognised as it can be).
``mesh_of``, ``resolution_for``, ``resolution_now`` and ``triangles_now`` answer for any
primitive through the table; ``meshes`` holds the orchestration, ``mesh`` the shared
topology.
"""

from __future__ import annotations

from ..kinds import Kind
from .base import MeshArrays, Recogniser
from .box import BoxRecogniser
from .cone import ConeRecogniser
from .cylinder import CylinderRecogniser, EllipticCylinderRecogniser
from .disc import DiscRecogniser
from .ellipsoid import EllipsoidRecogniser
from .plane import PlaneRecogniser
from .resolution import Resolution
from .sphere import SphereRecogniser

# The recogniser's order: exact kinds before their affine images, a square prism is a box
# and a square circle a plane.
FITS: tuple[type[Recogniser], ...] = (
    BoxRecogniser,
    PlaneRecogniser,
    CylinderRecogniser,
    EllipticCylinderRecogniser,
    ConeRecogniser,
    DiscRecogniser,
    SphereRecogniser,
    EllipsoidRecogniser,
)
RECOGNISERS: dict[type[Kind], type[Recogniser]] = {rec.kind: rec for rec in FITS}
# The kinds an affine map takes each kind to (one canonical shape), in FITS order, by
# their recognisers: what a linked duplicate of a mesh recognised as one of them can be.
FAMILIES: dict[type[Kind], tuple[type[Recogniser], ...]] = {
    rec.kind: family
    for family in (
        (BoxRecogniser,),
        (PlaneRecogniser,),
        (CylinderRecogniser, EllipticCylinderRecogniser),
        (ConeRecogniser,),
        (DiscRecogniser,),
        (SphereRecogniser, EllipsoidRecogniser),
    )
    for rec in family
}


def mesh_of(
    shape: Kind, segments: int = 64, rings: int | None = None, fill: str | None = None
) -> MeshArrays:
    """A Blender-like mesh of the primitive at this resolution (``Recogniser.mesh``)."""
    return RECOGNISERS[type(shape)].mesh(shape, segments, rings, fill)


def resolution_for(
    shape: Kind, gap: float | None, normal_deg: float | None, detail: dict | None
) -> Resolution:
    """The coarsest mesh of the primitive's kind of mesh meeting the targets
    (``Recogniser.resolution_for``); NoResolution for kinds without one."""
    return RECOGNISERS[type(shape)].resolution_for(shape, gap, normal_deg, detail)


def resolution_now(shape: Kind, detail: dict) -> Resolution | None:
    """The mesh the primitive was read from, by its kind's formula (None when that does not
    describe it)."""
    return RECOGNISERS[type(shape)].resolution_now(shape, detail)


def triangles_now(shape: Kind, detail: dict) -> int | None:
    """The triangles of the mesh the primitive was read from (None for a flat kind's)."""
    return RECOGNISERS[type(shape)].triangles_now(shape, detail)


__all__ = [
    "FAMILIES",
    "FITS",
    "RECOGNISERS",
    "MeshArrays",
    "Recogniser",
    "mesh_of",
    "resolution_for",
    "resolution_now",
    "triangles_now",
]
