"""Kinds that are affine images of a canonical shape: intersect in the shape's own frame.

A primitive x = origin + A s of a canonical shape (the unit sphere, the unit cylinder, a
unit cone, the unit square, the unit disc) intersects a ray by mapping the ray by A^-1
(t is the same in both spaces: an affine map keeps the ray parameter), solving there,
mapping the point back and the normal by the inverse transpose (pbrt's way: no shape
code handles arbitrary axes, and the closest-approach numerics stay the canonical
shape's). Distances to the surface come from the canonical ones to first order (the
canonical distance over the length of the pulled-back gradient): exact for flat parts,
and accurate for the near-surface points the comparison measures.

An affine kind gives, besides ``Kind``'s ``read``, ``params`` and ``offset``, its
canonical shape: ``CANONICAL_CORNERS``, ``LINEAR_PARTS``, ``canonical_t``,
``normal_forms``, ``canonical_parts``, ``canonical_contains``, and where it has them
``extra`` (per-object scalars to pack) and ``tight_extent``. The rest of ``Kind`` is
worked from these here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from ..vec import apply, norm_rows, to_canonical, unit, unit_rows
from .base import ImageEllipse, Kind, vec


@dataclass(frozen=True)
class AffineKind(Kind):
    """A canonical shape under the map s -> origin + A s (A's columns: the shape's axes)."""

    name: str
    origin: np.ndarray
    axes: np.ndarray  # (3, 3): columns are the images of the canonical x, y, z
    _inv: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", vec(self.origin, "origin"))
        a = np.asarray(self.axes, dtype=np.float64).reshape(3, 3)
        object.__setattr__(self, "axes", a)
        try:
            inv = np.linalg.inv(a)
        except np.linalg.LinAlgError:  # numpy's "Singular matrix" names nothing
            raise ValueError("its axes span no volume (they are degenerate)") from None
        object.__setattr__(self, "_inv", inv)

    @property
    def inv(self) -> np.ndarray:
        """The inverse (3, 3) of ``axes``: world to canonical."""
        return self._inv

    # -- the canonical shape: what a subclass gives

    CANONICAL_CORNERS: ClassVar[np.ndarray]  # (8, 3) a box around the canonical solid
    # Per part code: whether its canonical normal depends on the point (a curved part) or
    # is one vector (a flat one).
    LINEAR_PARTS: ClassVar[tuple[bool, ...]]

    @staticmethod
    def canonical_t(p: dict, o, d):
        """``Kind.hit`` of the canonical shape: canonical rays ``o``, ``d`` (3, ...)."""
        raise NotImplementedError

    def normal_forms(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per part code, the canonical outward normal as an affine function of the
        canonical point s: n = D s + e, (D (3, 3), e (3,)) (unnormalised)."""
        raise NotImplementedError

    def canonical_parts(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Canonical distances (n, k) of canonical points ``s`` (n, 3) to each of its k
        parts, and the parts' canonical normals (n, k, 3)."""
        raise NotImplementedError

    def canonical_contains(self, s: np.ndarray) -> np.ndarray:
        """Whether canonical points ``s`` (n, 3) lie strictly inside the solid (n,)."""
        raise NotImplementedError

    def extra(self) -> dict:
        """Kind-specific packed parameters (per object scalars)."""
        return {}

    def tight_extent(self, axis) -> tuple[float, float]:
        """``extent`` in tight mode (by default over the corners)."""
        return super().extent(axis, "tight")

    # -- bounds
    def corners(self) -> np.ndarray:
        return self.origin + self.CANONICAL_CORNERS @ self.axes.T

    def extent(self, axis, bounds="tight") -> tuple[float, float]:
        if bounds == "exercise":  # the exercise has no formula: min/max over a box around it
            return super().extent(axis, bounds)
        return self.tight_extent(axis)

    # -- intersection
    def world_normal_forms(self) -> tuple[np.ndarray, np.ndarray]:
        """The normal forms mapped to the world: n ~ K (x - origin) + k with K = inv^T D inv
        and k = inv^T e per part: K (3, 3, parts) and k (3, parts)."""
        forms = self.normal_forms()
        inv = self.inv
        k_mat = np.stack([inv.T @ d @ inv for d, _ in forms], axis=-1)
        k_vec = np.stack([inv.T @ e for _, e in forms], axis=-1)
        return k_mat, k_vec

    @classmethod
    def pack(cls, shapes) -> dict:
        forms = [s.world_normal_forms() for s in shapes]
        p = {
            "origin": np.array([s.origin for s in shapes]).T.reshape(3, -1),
            "inv": np.stack([s.inv for s in shapes], axis=-1),
            "K": np.stack([f[0] for f in forms], axis=-1),
            "k": np.stack([f[1] for f in forms], axis=-1),
        }
        for key in shapes[0].extra():
            p[key] = np.array([s.extra()[key] for s in shapes])
        return p

    @classmethod
    def hit(cls, p, o, d):
        oc, dc = to_canonical(p["inv"], p["origin"], o, d)
        return cls.canonical_t(p, oc, dc)

    @classmethod
    def surface(cls, p, x, part, out=None):
        """The hit point o + t d as it is (within an ulp or so of the surface: mapping it
        to the canonical shape and back would round as much) and the normal there: the
        canonical normal of the part hit, an affine function of the point, mapped by the
        inverse transpose once per object (``world_normal_forms``)."""
        rel = x - p["origin"]
        n = None
        for code, curved in enumerate(cls.LINEAR_PARTS):
            k_vec = p["k"][:, code]
            value = apply(p["K"][:, :, code], rel) + k_vec if curved else k_vec
            if n is None:
                n = np.array(np.broadcast_to(value, rel.shape))
            else:
                np.copyto(n, value, where=part == code)
        if out is not None and out is not x:
            out[...] = x
            x = out
        zero = ~n.any(axis=0)
        if zero.any():  # rounded onto the centre or the axis (from 2^53 sizes away): any normal
            n[:, zero] = np.array([[1.0], [0.0], [0.0]])
        return x, unit(n)

    def moved(self, lin, t) -> AffineKind:
        """Its origin and axes mapped (its other fields kept): exact for any map."""
        return replace(self, origin=lin @ self.origin + t, axes=lin @ self.axes)

    # -- comparison
    def canonical(self, points: np.ndarray) -> np.ndarray:
        """World ``points`` (n, 3) in canonical coordinates (n, 3)."""
        return (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.origin) @ self.inv.T

    def surface_parts(self, points):
        dist, normals = self.canonical_parts(self.canonical(points))
        world = normals @ self.inv  # the inverse transpose: (n, k, 3) rows
        g = norm_rows(world)  # np.linalg.norm's bits, a third of its time
        with np.errstate(divide="ignore", invalid="ignore"):
            return dist / g, unit_rows(world.reshape(-1, 3)).reshape(world.shape)

    def contains(self, points):
        return self.canonical_contains(self.canonical(points))


def semi_axes_in(vectors: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The 2-D image (k, 2) in the (u, v) plane of an ellipse's or ellipsoid's semi-axis
    vectors ``vectors`` (k, 3)."""
    return np.stack([vectors @ u, vectors @ v], axis=1)


def image_ellipse_of(
    centre: np.ndarray, vectors: np.ndarray, u, v, grow: float = 0.0
) -> ImageEllipse | None:
    """The projection onto (u, v) of {centre + vectors^T s : |s| <= 1} (``centre`` (3,),
    ``vectors`` (k, 3)), grown by ``grow``; None when the projection is flat (seen
    edge-on)."""
    b = semi_axes_in(vectors, u, v)  # (k, 2)
    top = float(np.abs(b).max())
    # Semi-axes beyond 1e60 or below 1e-60 (the README's range reaches 1e+-100) are scaled
    # to 1 first: the determinant is their fourth power, which would over- or underflow.
    scale = top if top > 0 and not 1e-60 < top < 1e60 else 1.0
    spread = (b / scale).T @ (b / scale)  # (2, 2): the projected shape matrix
    if np.linalg.det(spread) <= 1e-24 * np.trace(spread) ** 2:
        return None
    if grow > 0:  # a hair larger along both principal axes: conservative
        vals, vecs = np.linalg.eigh(spread)
        spread = (vecs * (np.sqrt(vals) + grow / scale) ** 2) @ vecs.T
    c = np.array([centre @ u, centre @ v])
    return ImageEllipse(c, np.linalg.inv(spread) / (scale * scale))
