"""What recognition knows of each kind: the one interface the recogniser uses (``Recogniser``).

A kind's recogniser is one module (``recognise/<kind>.py``) beside its geometry
(``kinds/<kind>.py``): how a world-space mesh is read as the kind (its fit, its mesh
structure, its deviation from the exact surface), how the kind is built as a Blender-like
mesh, and how fine that mesh must be (its mesh resolution). ``recognise.RECOGNISERS`` is
the table the recogniser iterates; no recogniser module imports another (what two share
is in ``mesh``, ``resolution``, ``deviation``, ``linked`` or ``spheres``).

Array shapes are written as in ``kinds.base``: mesh vertices ``v`` (V, 3), triangles
``t`` (T, 3) vertex indices, a triangle's vertices (T, 3, 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..kinds import Kind
from .resolution import MAX_SEGMENTS, NoResolution, Resolution, coarsest


@dataclass(frozen=True)
class MeshArrays:
    """A mesh of a primitive: vertices ``verts`` (V, 3) in its own coordinates, ``faces``
    (vertex index tuples), and the 4x4 ``matrix`` that places it (an object's transform,
    when Blender can hold it)."""

    verts: np.ndarray
    faces: list
    matrix: np.ndarray
    detail: dict


def transform(matrix3: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The 4x4 affine matrix of a 3x3 linear part (columns) and an ``origin`` (3,)."""
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = matrix3, origin
    return m


class Recogniser:
    """How meshes are read as a kind and built as one: what a new kind implements here
    beside its geometry (``kinds.base.Kind``), all of it listed here. A recogniser is a
    class of class and static methods (its table holds the classes).

    It must give:

    - ``kind``: class attribute, the geometry class it recognises;
    - ``fit(mesh, local)``: the primitive of the kind a world-space mesh is;
    - ``mesh(shape, segments, rings, fill)``: a Blender-like mesh of a primitive.

    It may give (a default stands otherwise):

    - ``own_frame``: class attribute, its fit chooses a corner in the mesh's own frame;
    - ``as_affine(shape)``: the primitive as the affine kind of its family (itself);
    - its mesh resolution: ``LEVEL``, the detail's key of the segments (or vertices) its
      mesh comes in, 3 to MAX_SEGMENTS, with ``resolution_at(shape, level, detail)``; or
      ``resolution_levels`` and ``resolution_now`` of its own; ``triangles_now`` where
      the deviation costs a pass; ``NO_RESOLUTION``, why it has none;
    - for an affine kind's deviation bounds (``deviation``, ``linked``):
      ``symmetry(n)``, ``gap_bounds(shape, tri, part)``, ``singular_normals(shape)``.
    """

    kind: ClassVar[type[Kind]]
    own_frame: ClassVar[bool] = False
    LEVEL: ClassVar[str | None] = None
    # Why a kind has no resolution to choose (its mesh is exact at any), or None.
    NO_RESOLUTION: ClassVar[str | None] = None

    @classmethod
    def fit(cls, mesh, local: np.ndarray | None):
        """The primitive of this kind a world-space mesh is (a ``Recognition``), or raise
        ``NotPrimitive`` with the reason. ``local`` (4, 4) maps world points to the mesh's
        own coordinates, where a canonical corner or end is chosen (``own_frame`` kinds;
        it may be None for the others)."""
        raise NotImplementedError

    @staticmethod
    def mesh(shape, segments: int = 64, rings: int | None = None, fill: str | None = None):
        """A Blender-like mesh of the primitive at this resolution (``MeshArrays``)."""
        raise NotImplementedError

    @staticmethod
    def as_affine(shape) -> Kind:
        """The same primitive as the affine kind of its family (``recognise.FAMILIES``): a
        sphere as an ellipsoid, a cylinder as an elliptic one; itself if it is one."""
        return shape

    # -- mesh resolution

    @classmethod
    def no_resolution(cls) -> NoResolution:
        return NoResolution(cls.NO_RESOLUTION or f"a {cls.kind.kind} has no mesh resolution")

    @classmethod
    def resolution_levels(cls, shape, detail: dict) -> Sequence[int]:
        """The resolutions its mesh (as ``detail`` says it was built) comes in, coarse to
        fine: segments, or an ico sphere's subdivisions."""
        if cls.LEVEL is None:
            raise cls.no_resolution()
        return range(3, MAX_SEGMENTS + 1)

    @classmethod
    def resolution_at(cls, shape, level: int, detail: dict) -> Resolution:
        """Its mesh at one of ``resolution_levels``, by its own formula: the parameters
        Blender's Add > Mesh takes, the triangles, the deviation from the exact surface."""
        raise cls.no_resolution()

    @classmethod
    def resolution_now(cls, shape, detail: dict) -> Resolution | None:
        """The mesh it was read from, by the same formula (None when the formula does not
        describe that mesh)."""
        if cls.LEVEL is None or cls.LEVEL not in detail:
            return None
        return cls.resolution_at(shape, detail[cls.LEVEL], detail)

    @classmethod
    def resolution_for(
        cls, shape, gap: float | None, normal_deg: float | None, detail: dict | None
    ) -> Resolution:
        """The coarsest mesh of its kind of mesh meeting a target gap (scene units) and a
        target normal angle (degrees; None: no such target); the finest there is when none
        does (``resolution.meets`` tells). NoResolution for kinds without one. Given, not
        implemented."""
        detail = detail or {}
        levels = cls.resolution_levels(shape, detail)
        at = lambda k: cls.resolution_at(shape, k, detail)  # noqa: E731
        return coarsest(levels, at, gap, normal_deg)[0]

    @classmethod
    def triangles_now(cls, shape, detail: dict) -> int | None:
        """The triangles of the mesh it was read from (``resolution_now``'s, without its
        deviation where that costs a face-by-face pass)."""
        now = cls.resolution_now(shape, detail)
        return now.triangles if now is not None else None

    # -- an affine kind's deviation bounds

    @staticmethod
    def symmetry(n: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The symmetry s -> R s + r0 of the canonical shape nearest to the linear map
        ``n`` (3, 3) (nearly one), as (R (3, 3), r0 (3,)); None if there is none near."""
        return None

    @staticmethod
    def gap_bounds(shape, tri: np.ndarray, part: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per face (``tri`` (T, 3, 3) canonical vertices, ``part`` (T,) their parts) upper
        bounds (T,), over the whole triangle, of its canonical distance to its part
        (``canonical_parts``' column ``part``) and of that part's stretch (1 / |inv^T n|, n
        its canonical unit normal): what ``affine_deviation`` needs to skip faces. inf
        where there is none."""
        return np.full(len(tri), np.inf), np.full(len(tri), np.inf)

    @staticmethod
    def singular_normals(shape) -> bool:
        """Whether its surface has a point without a normal (a pointed cone's apex):
        there the ideal normal of a mesh vertex is rounding, not geometry."""
        return False
