"""What every primitive kind provides: the one interface the rest of the add-on uses.

A kind is one module (``kinds/<kind>.py``) holding everything about it: its parameters
and their validation, JSON in and out, its extent in both bound modes and bounding
sphere, the packing of many objects' parameters for the vectorised kernels, the
intersection and the surface point and normal of a hit, the distance of points from its
surface parts (for the comparison), its curvature, its camera-frame kernels where it has
them, the recogniser's fit (mesh arrays in, parameters out) and its mesh as arrays.
``kinds.KINDS`` is the table everything else iterates; nothing else names a kind.

Arrays of the kernels are component-major (see ``numerics``). ``pack`` stacks the
parameters of a kind's objects along their last axis; ``hit`` and ``surface`` take such a
stack gathered per ray (one object per ray) or one object's reshaped to broadcast over a
block of rays. ``hit`` returns the first t > 0 of a hit (inf: a miss) and the part of the
surface hit (an int8 code of the kind's own).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from .resolution import NoResolution, Resolution, coarsest

Bounds = Literal["exercise", "tight"]
BOUNDS_MODES: tuple[str, ...] = ("exercise", "tight")

# The range the arithmetic supports: intersections square coordinates and lengths (a
# sphere's r^2, a ray's |o - c|^2), which must neither overflow nor underflow a double.
MAX_COORDINATE = 1e100
LENGTHS = (1e-100, 1e100)
SIGNS = np.array([(-1, -1), (-1, 1), (1, -1), (1, 1)], float)
UNIT_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)


def vec(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(3)
    x = arr.tolist()  # three floats: checked faster than by numpy
    if not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if max(abs(x[0]), abs(x[1]), abs(x[2])) > MAX_COORDINATE:
        raise ValueError(
            f"{name} {arr.tolist()} is outside the supported range "
            f"(coordinates within +-{MAX_COORDINATE:g})"
        )
    return arr


def positive_length(value: float, name: str) -> float:
    """A positive length within the supported range, or ValueError naming the range."""
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be positive and finite, got {value}")
    if not LENGTHS[0] <= v <= LENGTHS[1]:
        raise ValueError(
            f"{name} {v:g} is outside the supported range ({LENGTHS[0]:g} to {LENGTHS[1]:g})"
        )
    return v


def vector_length(value, name: str) -> float:
    """|value| of a finite 3-vector, a length within the supported range, or ValueError
    naming it. np.linalg.norm's bits; where its square leaves the doubles (a length below
    1e-154 underflows to 0, one above 1e154 overflows) the length the message names is
    worked again without squaring (math.hypot), so that it is the real one."""
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    with np.errstate(all="ignore"):
        n = float(np.linalg.norm(v))
    if not LENGTHS[0] <= n <= LENGTHS[1]:
        n = positive_length(math.hypot(*v.tolist()), name)
    return n


def spanning(vectors: np.ndarray, name: str) -> np.ndarray:
    """Vectors (rows) of lengths in range that are not degenerate (span their dimension)."""
    v = np.asarray(vectors, dtype=np.float64)
    if not np.isfinite(v).all():
        raise ValueError(f"{name} must be finite")
    with np.errstate(all="ignore"):  # out of range: named below by the unsquared length
        lengths = np.sqrt(np.einsum("ij,ij->i", v, v))
    for i, n in enumerate(lengths.tolist()):
        if not LENGTHS[0] <= n <= LENGTHS[1]:
            lengths[i] = vector_length(v[i], f"{name} {i + 1}'s length")
    gram = (v / lengths[:, None]) @ (v / lengths[:, None]).T
    if not np.linalg.det(gram) > 1e-24:
        raise ValueError(
            f"{name} must span a {'volume' if len(v) == 3 else 'plane'} (they are degenerate)"
        )
    return v


# A fitted ellipse this round (relatively: its semi-axes' lengths, their cosine with each
# other and with the axis it is square to) is a circle's, rounded apart by single-precision
# vertices: a few 1e-7 of the coordinates, which for a small object away from the origin
# is up to 1e-6 of its size or more. A tenth of ON_SURFACE, the fits' own tolerance.
ROUND = 1e-5


def rounded_section(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> tuple:
    """A fitted ellipse's semi-axis vectors ``a``, ``b`` made a circle's when they are one
    to within ROUND, square to ``axis`` (a cone's height, a disc's normal): of their mean
    length, ``a``'s direction less its part along the axis, and ``b`` turned square to
    both. Otherwise as they are."""
    ra, rb = math.sqrt(float(a @ a)), math.sqrt(float(b @ b))
    h = axis / math.sqrt(float(axis @ axis))
    r = (ra + rb) / 2
    if not (
        abs(ra - rb) <= ROUND * r
        and abs(a @ b) <= ROUND * ra * rb
        and max(abs(a @ h) / ra, abs(b @ h) / rb) <= ROUND
    ):
        return a, b
    e1 = a - (a @ h) * h
    e1 = e1 / math.sqrt(float(e1 @ e1))
    e2 = np.cross(h, e1)
    return r * e1, (r if e2 @ b >= 0 else -r) * e2


def box_around(ends: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """(8, 3) corners: each of two end points (2, 3) plus -+e1 -+e2."""
    return (ends[:, None, :] + (SIGNS @ np.array((e1, e2)))[None]).reshape(8, 3)


def parallelepiped(origin: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(8, 3) corners origin + any sum of the three edge rows."""
    return origin + UNIT_CORNERS @ edges


def shown(value, width: int = 60) -> str:
    """A JSON value as a message shows it: at most ``width`` characters of its JSON (on
    one line: json escapes line breaks), whatever its size or depth."""
    if isinstance(value, str | list) and len(value) > width:  # no need to write out the rest
        value = value[:width]
    elif isinstance(value, dict) and len(value) > width:
        value = dict(list(value.items())[:width])
    try:
        text = json.dumps(value)
    except (RecursionError, ValueError, TypeError):  # nested deeper than json writes
        text = "[[[..." if isinstance(value, list) else "{...}"
    return text if len(text) <= width else text[: width - 3] + "..."


class Fields:
    """A JSON object's fields, read with one clear ValueError for anything wrong."""

    def __init__(self, obj: dict):
        self.obj = obj

    def vector(self, key: str) -> list[float]:
        value = self.obj.get(key)
        if (
            not isinstance(value, (list, tuple))
            or len(value) != 3
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)
        ):
            raise ValueError(f"{key} must be a list of 3 numbers, got {shown(value)}")
        try:
            out = [float(c) for c in value]
        except OverflowError:
            raise ValueError(f"{key} has a number too large for a double") from None
        if not all(math.isfinite(c) for c in out):
            raise ValueError(f"{key} is not finite: {value}")
        return out

    def vectors(self, key: str, count: int) -> list[list[float]]:
        value = self.obj.get(key)
        if not isinstance(value, list) or len(value) != count:
            raise ValueError(f"{key} must be a list of {count} vectors, got {shown(value)}")
        return [Fields({f"{key} {i + 1}": v}).vector(f"{key} {i + 1}") for i, v in enumerate(value)]

    def number(self, key: str) -> float:
        value = self.obj.get(key)
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ValueError(f"{key} must be a number, got {shown(value, 40)}")
        try:
            value = float(value)
        except OverflowError:
            raise ValueError(f"{key} is a number too large for a double") from None
        if not math.isfinite(value):
            raise ValueError(f"{key} is not finite")
        return value

    def flag(self, key: str, default: bool) -> bool:
        value = self.obj.get(key, default)
        if not isinstance(value, bool):
            raise ValueError(f"{key} must be true or false, got {shown(value, 40)}")
        return value

    def has(self, key: str) -> bool:
        return key in self.obj


@dataclass(frozen=True)
class MeshArrays:
    """A mesh of a primitive: vertices in its own coordinates, faces (vertex index tuples),
    and the 4x4 matrix that places it (an object's transform, when Blender can hold it)."""

    verts: np.ndarray  # (V, 3)
    faces: list
    matrix: np.ndarray  # (4, 4)
    detail: dict


class Kind:
    """The interface of a primitive kind (see the module's docstring)."""

    key: ClassVar[str]  # its row in kinds.KINDS
    kind: ClassVar[str]  # its name in reports and JSON ("cylinder" for elliptic ones too)
    # The forms of its JSON object (primitive files, the report's params): per form, each
    # field with what it holds. docs/REPORT.md is generated from these.
    JSON: ClassVar[tuple[dict[str, str], ...]] = ()
    two_sided: ClassVar[bool] = False  # flat: normals face the ray, compared up to sign
    own_frame: ClassVar[bool] = False  # its fit chooses a corner in the mesh's own frame
    name: str

    # -- parameters ------------------------------------------------------------------

    def params(self) -> dict:
        """The parameters in reports and JSON (floats in full precision)."""
        raise NotImplementedError

    @classmethod
    def read(cls, name: str, fields: Fields) -> Kind:
        """The primitive a JSON object describes; ValueError naming what is wrong."""
        raise NotImplementedError

    def describe(self) -> list[str]:
        """Lines for the panel: what the primitive is, in words and numbers."""
        return [f"{k}: {_fmt(v)}" for k, v in self.params().items()]

    def renamed(self, name: str) -> Kind:
        """The same primitive under another name (a shallow copy: what it derived from
        its parameters stays valid, and is not worked again)."""
        new = copy.copy(self)
        object.__setattr__(new, "name", name)
        return new

    # -- bounds ----------------------------------------------------------------------

    def corners(self) -> np.ndarray:
        """(8, 3) corners of a box around the solid."""
        raise NotImplementedError

    def extent(self, axis: np.ndarray, bounds: Bounds = "tight") -> tuple[float, float]:
        """[lo, hi] of the solid along a unit axis: exact ("tight"), or the exercise's
        formula ("exercise"); for kinds the exercise has none, min/max over the corners of a
        box around the solid."""
        p = self.corners() @ axis
        return float(p.min()), float(p.max())

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        raise NotImplementedError

    def image_disc(self, u, v, w, bounds: Bounds) -> tuple[np.ndarray, float] | None:
        """The seed's second test for rays along w: a disc (centre in (u, v), radius) that
        holds the projection, where the seed has one (a cylinder along the rays)."""
        return None

    def image_ellipse(self, u, v, w, bounds: Bounds) -> tuple[np.ndarray, np.ndarray] | None:
        """An ellipse that holds the projection along w, (centre, Q): outside where
        (p - c)^T Q (p - c) >= 1; for kinds whose projection is one (in tight mode)."""
        return None

    # -- intersection ----------------------------------------------------------------

    @staticmethod
    def pack(shapes: list) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @staticmethod
    def hit(p: dict, o, d) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    @staticmethod
    def surface(p: dict, x: np.ndarray, part, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Hit points x (3, k) re-projected onto the part hit (into ``out`` if given) and
        the unit outward normals there."""
        raise NotImplementedError

    def frame_kernel(self, axes, pin, how: str, block: tuple, reach, test):
        """A kernel over a camera frame's block using the frame's structure (see
        ``pixels``), or None for the generic one."""
        return None

    # -- comparison ------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        """Whether its mesh is inside the exact solid (not so at an open end)."""
        return True

    def surface_parts(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, k) distances from (n, 3) points to each of its k smooth surface parts, and
        (n, k, 3) the parts' outward normals at the points' projections."""
        raise NotImplementedError

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each (n, 3) point lies strictly inside the solid (never for a surface)."""
        raise NotImplementedError

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance from each (n, 3) point to its surface (the nearest part's)."""
        return self.surface_parts(points)[0].min(axis=1)

    def offset(self, distance: float, shell: bool = False) -> Kind:
        """Grown (distance > 0) or shrunk by ``distance`` along its normals; ``shell``: the
        shell around its mesh, which keeps open ends open."""
        raise NotImplementedError

    def curvature_radius(self) -> float:
        """The smallest radius of curvature of its surface (inf for flat faces)."""
        return np.inf

    def as_affine(self) -> Kind:
        """The same primitive as the affine kind of its family (``kinds.FAMILIES``): a
        sphere as an ellipsoid, a cylinder as an elliptic one; itself if it is one."""
        return self

    # -- meshes ----------------------------------------------------------------------

    @classmethod
    def fit(cls, mesh, local: np.ndarray):
        """The primitive of this kind a world-space mesh is (a ``Recognition``), or raise
        ``NotPrimitive`` with the reason. ``local`` maps world points to the mesh's own
        coordinates, where a canonical corner or end is chosen."""
        raise NotImplementedError

    def mesh(
        self, segments: int = 64, rings: int | None = None, fill: str | None = None
    ) -> MeshArrays:
        """A Blender-like mesh of the primitive at this resolution."""
        raise NotImplementedError

    # -- mesh resolution -------------------------------------------------------------

    # Why a kind has no resolution to choose (its mesh is exact at any), or None.
    NO_RESOLUTION: ClassVar[str | None] = None

    def resolution_levels(self, detail: dict) -> Sequence[int]:
        """The resolutions its mesh (as ``detail`` says it was built) comes in, coarse to
        fine: segments, or an ico sphere's subdivisions."""
        raise NoResolution(self.NO_RESOLUTION or f"a {self.kind} has no mesh resolution")

    def resolution_at(self, level: int, detail: dict) -> Resolution:
        """Its mesh at one of ``resolution_levels``, by its own formula: the parameters
        Blender's Add > Mesh takes, the triangles, the deviation from the exact surface."""
        raise NoResolution(self.NO_RESOLUTION or f"a {self.kind} has no mesh resolution")

    def resolution_now(self, detail: dict) -> Resolution | None:
        """The mesh it was read from, by the same formula (None when the formula does not
        describe that mesh)."""
        return None

    def triangles_now(self, detail: dict) -> int | None:
        """The triangles of the mesh it was read from (``resolution_now``'s, without its
        deviation where that costs a face-by-face pass)."""
        now = self.resolution_now(detail)
        return now.triangles if now is not None else None

    def resolution_for(
        self, gap: float | None, normal_deg: float | None, detail: dict | None
    ) -> Resolution:
        """The coarsest mesh of its kind of mesh meeting a target gap (scene units) and a
        target normal angle (degrees; None: no such target); the finest there is when none
        does (``resolution.meets`` tells). NoResolution for kinds without one."""
        detail = detail or {}
        levels = self.resolution_levels(detail)
        return coarsest(levels, lambda k: self.resolution_at(k, detail), gap, normal_deg)[0]


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def rect(shape: Kind, u: np.ndarray, v: np.ndarray, bounds: Bounds = "tight") -> tuple:
    """Bounding rectangle (x_min, x_max, y_min, y_max) in the image plane spanned by u, v."""
    return (*shape.extent(u, bounds), *shape.extent(v, bounds))


def transform(matrix3: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The 4x4 affine matrix of a 3x3 linear part (columns) and an origin."""
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = matrix3, origin
    return m
