"""A primitive kind's geometry: the one interface the rest of the add-on uses (``Kind``).

A kind is one module (``kinds/<kind>.py``) holding its geometry: its parameters and their
validation, JSON in and out, its bounds, the packing of many objects' parameters for the
vectorised kernels, the intersection and the surface point and normal of a hit, the
distances of points from its surface parts (for the comparison) and its camera-frame
kernels where it has them. How a mesh is read as one and built as one (its fit, its mesh
structure, its mesh resolution) is ``recognise/<kind>.py``'s. ``kinds.KINDS`` is the
table everything else iterates; nothing else names a kind, and no kind module imports
another (what two share is in ``base``, ``affine``, ``axial``, ``flat`` or ``ball``).

Array shapes are written after an array's name, in parentheses: ``o`` (3, k) is k
vectors component-major (see ``vec``), (3, 1) one shared by them all, ``points`` (n, 3)
n points as rows, ``tri`` (T, 3, 3) T triangles' vertices; a (3, ...) array is (3, k) or
a camera frame's block (3, rows, cols). ``pack`` stacks the parameters of a kind's m
objects along their last axis (m); ``hit`` and ``surface`` take such a stack gathered per
ray (one object per ray, last axis k) or one object's reshaped to broadcast over a block
of rays (last axes 1). ``hit`` returns the first t > 0 of a hit (inf: a miss) and the
part of the surface hit (an int8 code of the kind's own).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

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
    """``vectors`` (k, 3), rows of lengths in range that are not degenerate (that span
    their dimension), as they are; ValueError naming what is wrong."""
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


def perpendicular(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) making a right-handed frame with the unit vector ``k`` (3,) (in
    floats: the same bits as numpy's cross and norm, for a fraction of their cost)."""
    k0, k1, k2 = (float(x) for x in k)
    # k x (1, 0, 0) or k x (0, 1, 0)
    c0, c1, c2 = (0.0, k2, -k1) if abs(k0) < 0.9 else (-k2, 0.0, k0)
    n = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) or 1.0
    u0, u1, u2 = c0 / n, c1 / n, c2 / n
    return np.array([u0, u1, u2]), np.array(
        [k1 * u2 - k2 * u1, k2 * u0 - k0 * u2, k0 * u1 - k1 * u0]
    )


def box_around(ends: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """The corners (8, 3): each of two end points ``ends`` (2, 3) plus -+e1 -+e2 (3,)."""
    return (ends[:, None, :] + (SIGNS @ np.array((e1, e2)))[None]).reshape(8, 3)


def parallelepiped(origin: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The corners (8, 3): ``origin`` (3,) plus any sum of the rows of ``edges`` (3, 3)."""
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


class Kind:
    """The geometry of a primitive kind: what a new kind implements, all of it listed here
    (its recognition in meshes is ``recognise.base.Recogniser``'s).

    It must give:

    - ``name``: its first dataclass field, the object's name;
    - ``kind``: class attribute, its name in reports and JSON;
    - ``JSON``: class attribute, its JSON forms, field by field (docs are made from it);
    - ``read(name, fields)``: classmethod, the primitive a JSON object describes;
    - ``params()``: its JSON fields, floats in full precision;
    - ``corners()``: the corners (8, 3) of a box around the solid;
    - ``pack(shapes)``: staticmethod, many objects' parameters as arrays;
    - ``hit(p, o, d)``: staticmethod, the first hit's t and part per ray;
    - ``surface(p, x, part, out)``: staticmethod, a hit's point and unit outward normal;
    - ``surface_parts(points)``: distances to its smooth surface parts and their normals;
    - ``contains(points)``: whether points lie strictly inside the solid;
    - ``offset(distance, shell)``: the primitive grown or shrunk along its normals;
    - ``moved(lin, t)``: the primitive under the map x -> lin x + t (an instance placed,
      not fitted again).

    It may give (a default stands otherwise):

    - ``extent(axis, bounds)``: [lo, hi] along a unit axis (over ``corners()``);
    - ``bounding_sphere()``: centre and radius (about the corners' centre);
    - ``image_outline(u, v, w, bounds)``: a disc or an ellipse holding the projection along
      w (None);
    - ``frame_kernel(frame)``: a kernel using a camera frame's structure (None: generic);
    - ``frame_batch(pin, shapes, blocks, balls)``: staticmethod, one kernel for many small
      objects of the kind on a perspective frame, by pixel pairs (None: none);
    - ``ortho_batch(axes, shapes)``: staticmethod, the same on an orthographic frame,
      with the objects' blocks (None: none);
    - ``closed``: property, whether its mesh lies inside the solid (True);
    - ``curvature_radius()``: its surface's smallest radius of curvature (inf);
    - ``surface_parts_many(shapes, which, points)``: staticmethod, ``surface_parts`` of
      many objects at once (each object's own call);
    - ``moved_all(lin, t)``, ``offset_all(shapes, distances, shell)``: many moved or
      offset at once, in arrays (``moved`` or ``offset`` on each);
    - ``packed_balls(p)``: staticmethod, the ``bounding_sphere()``s of many read off their
      ``pack`` (None: each object's own call);
    - ``two_sided``: class attribute, a flat kind whose normals face the ray (False).

    Given, not implemented: ``describe()``, ``renamed(name)``, ``distance(points)``.

    A kind that is an affine image of a canonical shape subclasses ``affine.AffineKind``,
    which works the bounds, the kernels and the distances from that shape's few pieces.
    """

    kind: ClassVar[str]  # its name in reports and JSON ("cylinder" for elliptic ones too)
    # The forms of its JSON object (primitive files, the report's params): per form, each
    # field with what it holds. docs/REPORT.md is generated from these.
    JSON: ClassVar[tuple[dict[str, str], ...]] = ()
    two_sided: ClassVar[bool] = False  # flat: normals face the ray, compared up to sign
    name: str

    # -- parameters ------------------------------------------------------------------

    @classmethod
    def read(cls, name: str, fields: Fields) -> Kind:
        """The primitive a JSON object describes; ValueError naming what is wrong."""
        raise NotImplementedError

    def params(self) -> dict:
        """The parameters in reports and JSON (floats in full precision)."""
        raise NotImplementedError

    def describe(self) -> list[str]:
        """Lines for the panel: what the primitive is, in words and numbers."""
        return [f"{k}: {_fmt(v)}" for k, v in self.params().items()]

    def renamed(self, name: str) -> Kind:
        """The same primitive under another name (a shallow copy: what it derived from
        its parameters stays valid, and is not worked again)."""
        new = object.__new__(type(self))  # copy.copy's shallow copy at a fifth of its cost
        new.__dict__.update(self.__dict__)
        new.__dict__["name"] = name
        return new

    # -- bounds ----------------------------------------------------------------------

    def corners(self) -> np.ndarray:
        """The corners (8, 3) of a box around the solid."""
        raise NotImplementedError

    def extent(self, axis: np.ndarray, bounds: Bounds = "tight") -> tuple[float, float]:
        """[lo, hi] of the solid along a unit ``axis`` (3,): exact ("tight"), or the
        exercise's formula ("exercise"); for kinds the exercise has none, min/max over the
        corners of a box around the solid."""
        p = self.corners() @ axis
        return float(p.min()), float(p.max())

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Centre (3,) and radius of a ball holding the solid: by default the ball about
        the corners' centre through the farthest corner."""
        mid = self.corners().mean(axis=0)
        return mid, float(np.linalg.norm(self.corners() - mid, axis=1).max())

    def image_outline(self, u, v, w, bounds: Bounds) -> ImageDisc | ImageEllipse | None:
        """For rays along ``w`` (3,), a disc or an ellipse in the image plane spanned by
        ``u``, ``v`` (3,) that holds the solid's projection, where it has one: the seed's
        second test (a cylinder along the rays: ``ImageDisc``), or the exact projected
        ellipse of a kind whose projection is one (``ImageEllipse``, in tight mode)."""
        return None

    # -- intersection ----------------------------------------------------------------

    @staticmethod
    def pack(shapes: list) -> dict[str, np.ndarray]:
        """The parameters of m objects of the kind as arrays, the objects on their last
        axis: scalars (m,), vectors (3, m), matrices (3, 3, m)."""
        raise NotImplementedError

    @staticmethod
    def packed_balls(p: dict) -> tuple[np.ndarray, np.ndarray] | None:
        """Their ``bounding_sphere()``s read off their double-precision ``pack``, the same
        values: centres (3, m), radii (m,); None where the kind has no such reading."""
        return None

    @staticmethod
    def hit(p: dict, o, d) -> tuple[np.ndarray, np.ndarray]:
        """The first hit of rays ``o``, ``d`` (3, ...) (unit directions) with the objects of
        ``p`` (``pack``'s, per ray or broadcast): t (...), inf for a miss, and the part hit
        (...) int8."""
        raise NotImplementedError

    @staticmethod
    def surface(p: dict, x: np.ndarray, part, out=None) -> tuple[np.ndarray, np.ndarray]:
        """Hit points ``x`` (3, ...) re-projected onto the part hit (``part`` (...), into
        ``out`` (3, ...) if given) and the unit outward normals there (3, ...)."""
        raise NotImplementedError

    def frame_kernel(self, frame):
        """A kernel over one block of a camera frame (``pixels.Frame``) using the frame's
        structure, as a ``pixels.FrameKernel``; None for the generic one."""
        return None

    @staticmethod
    def frame_batch(pin, shapes: list, blocks: np.ndarray, balls: tuple):
        """For ``shapes`` of the kind on a perspective frame (``pixels.Pinhole`` ``pin``,
        their blocks (m, 4), their bounding spheres ``balls``: centres (m, 3), radii
        (m,)), a ``pixels.FrameBatch`` working those it can by pairs of pixels and
        objects, the same bits as their frame kernels; None for none."""
        return None

    @staticmethod
    def ortho_batch(axes, shapes: list):
        """For ``shapes`` of the kind on an orthographic frame (``pixels.Axes``), their
        blocks (m, 4) and a ``pixels.FrameBatch`` as ``frame_batch``'s; None for none."""
        return None

    # -- comparison ------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        """Whether its mesh is inside the exact solid (not so at an open end)."""
        return True

    def surface_parts(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (n, k) from ``points`` (n, 3) to each of its k smooth surface parts,
        and the parts' outward normals (n, k, 3) at the points' projections."""
        raise NotImplementedError

    @staticmethod
    def surface_parts_many(shapes: list, which: np.ndarray, points: np.ndarray) -> tuple:
        """``surface_parts`` of many objects of the kind at once: each of ``points`` (n, 3)
        of ``shapes[which[i]]``, as (n, k) and (n, k, 3); an object of fewer parts than
        another (an open tube beside a capped one) has its missing ones at distance inf."""
        order = np.argsort(which, kind="stable")
        ends = np.flatnonzero(np.diff(which[order])) + 1
        found = []
        for sel in np.split(order, ends):
            found.append((sel, *shapes[int(which[sel[0]])].surface_parts(points[sel])))
        parts = max(d.shape[1] for _, d, _ in found)
        dist = np.full((len(points), parts), np.inf)
        normals = np.zeros((len(points), parts, 3))
        for sel, d, nrm in found:
            dist[sel, : d.shape[1]], normals[sel, : d.shape[1]] = d, nrm
        return dist, normals

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each of ``points`` (n, 3) lies strictly inside the solid (n,) (never for
        a surface)."""
        raise NotImplementedError

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance (n,) from each of ``points`` (n, 3) to its surface (the nearest
        part's)."""
        return self.surface_parts(points)[0].min(axis=1)

    def offset(self, distance: float, shell: bool = False) -> Kind:
        """Grown (distance > 0) or shrunk by ``distance`` along its normals; ``shell``: the
        shell around its mesh, which keeps open ends open."""
        raise NotImplementedError

    def moved(self, lin: np.ndarray, t: np.ndarray) -> Kind:
        """The primitive under the map x -> ``lin`` x + ``t`` (``lin`` (3, 3), det > 0),
        of the same kind: its points mapped, its vectors by ``lin``. A kind that maps keep
        only when they are similarities (round ones) needs ``lin`` a scaled rotation, and
        scales its lengths by its first column's length."""
        raise NotImplementedError

    def moved_all(self, lin: np.ndarray, t: np.ndarray) -> list[Kind | None]:
        """``moved`` under each of n maps (``lin`` (n, 3, 3), ``t`` (n, 3)), None where the
        moved one leaves the kind's range; a kind with many instances to place does them
        in arrays."""
        out: list[Kind | None] = []
        for k in range(len(lin)):
            try:
                out.append(self.moved(lin[k], t[k]))
            except ValueError:
                out.append(None)
        return out

    @staticmethod
    def offset_all(shapes: list, distances: np.ndarray, shell: bool = False) -> list:
        """``offset`` of each of ``shapes`` (of one kind) by its distance (n,)."""
        return [s.offset(float(d), shell) for s, d in zip(shapes, distances, strict=True)]

    def curvature_radius(self) -> float:
        """The smallest radius of curvature of its surface (inf for flat faces)."""
        return np.inf


@dataclass(frozen=True)
class ImageDisc:
    """The seed's second test: a disc in the image plane (``centre`` (2,), ``radius``)
    holding the projection; a pixel on its circle is culled."""

    centre: np.ndarray
    radius: float


@dataclass(frozen=True)
class ImageEllipse:
    """An ellipse in the image plane holding the projection: outside where
    (p - centre)^T q (p - centre) >= 1 (``centre`` (2,), ``q`` (2, 2))."""

    centre: np.ndarray
    q: np.ndarray


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def rect(shape: Kind, u: np.ndarray, v: np.ndarray, bounds: Bounds = "tight") -> tuple:
    """Bounding rectangle (x_min, x_max, y_min, y_max) in the image plane spanned by ``u``,
    ``v`` (3,)."""
    return (*shape.extent(u, bounds), *shape.extent(v, bounds))
