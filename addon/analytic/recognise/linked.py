"""Linked duplicates and affine copies of a mesh: its own fits, worked once in its own
space (``OwnFits``), and a copy's deviation bounded from its own mesh's under the
object's map (``MappedDeviation``). ``meshes.recognise_alike`` hands these to each
copy's mesh (``Mesh.linked``, ``Mesh.mapped``); a kind's fit asks them what its own mesh
was (``Mesh.known``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..kinds.affine import AffineKind
from ..vec import norm_rows
from .base import Recogniser
from .deviation import affine_deviation, part_ambiguity
from .mesh import Deviation, Mesh, NotPrimitive, Recognition


class OwnFits:
    """A mesh that objects share, in its own space, and its own fit as each kind that a
    duplicate's fit asks about (worked once, when first asked): what a kind's fit checks
    in its canonical frame (the same for every affine image) the duplicates need not
    check again, and their deviations are its own mapped (``MappedDeviation``). Kinds
    are named by their recognisers."""

    def __init__(self, mesh: Mesh, own: Recognition, recogniser: type[Recogniser]):
        self.mesh = mesh
        self.own = own  # its verdict in its own space
        self.recogniser = recogniser  # own's
        self._found: dict = {recogniser: own}  # recogniser -> Recognition (or None): known
        self._loose: dict = {}
        self._singular: dict = {}
        self._ambiguity: dict = {}
        self._parts: dict = {}

    @cached_property
    def affine_axes(self) -> np.ndarray:
        """Its own verdict's axes (3, 3) as the affine kind of its family
        (``Recogniser.as_affine``)."""
        return self.recogniser.as_affine(self.own.shape).axes

    def found(self, rec: type[Recogniser]) -> Recognition | None:
        """The mesh fitted by ``rec`` in its own space, or None if it is none."""
        if rec not in self._found:
            got = None
            try:
                got = rec.fit(self.mesh, np.eye(4))
            except (NotPrimitive, np.linalg.LinAlgError, ValueError):
                pass
            self._found[rec] = got
        return self._found[rec]

    def deviation(self, rec: type[Recogniser]) -> Deviation:
        """The own fit's deviation with the points within 1e-4 of its size from the solid
        counted as in it: a point a shift of the fit could bring inside is in."""
        if rec not in self._loose:
            self._loose[rec] = affine_deviation(self.mesh, self.found(rec).shape, rec, 1e-4)
        return self._loose[rec]

    def singular(self, rec: type[Recogniser]) -> np.ndarray:
        """The singular values of the own fit's axes (by ``rec``, an affine kind's recogniser)."""
        if rec not in self._singular:
            self._singular[rec] = np.linalg.svd(self.found(rec).shape.axes, compute_uv=False)
        return self._singular[rec]

    def parts(self, rec: type[Recogniser]) -> np.ndarray:
        """Per face, the part of the own fit by ``rec`` (an affine kind's that fits) its
        centroid is nearest, as affine_deviation gives them."""
        if rec not in self._parts:
            shape, mesh = self.found(rec).shape, self.mesh
            self._parts[rec] = shape.surface_parts(mesh.v[mesh.t].mean(axis=1))[0].argmin(axis=1)
        return self._parts[rec]

    def ambiguity(self, rec: type[Recogniser]) -> float:
        """part_ambiguity of the own fit by ``rec`` (an affine kind's that fits)."""
        if rec not in self._ambiguity:
            self._ambiguity[rec] = part_ambiguity(self.mesh, self.found(rec).shape)
        return self._ambiguity[rec]


@dataclass(frozen=True)
class MappedDeviation:
    """A linked duplicate's deviation bounded from its own mesh's under the object's map
    x -> L x + t: its own fit of the same kind (``mesh.linked``) and that fit's deviation.

    Were the world fit the own fit mapped, each face keeps its part when no face's
    centroid is within kappa (L's condition number) of being nearer another part (a
    world distance is the canonical one times a stretch that changes by a factor between
    L's smallest and largest singular values), a face's gap and a vertex's distance grow
    at most by L's largest singular value, and the angle theta between a face's normal
    and the surface's, both mapped by L^-T, to at most 2 atan(kappa tan(theta / 2)) (90
    where the surface has a point without a normal, ``Recogniser.singular_normals``). The
    world fit and the mapped own one are fits of the same points, apart by rounding and
    by which faces' normals chose their axes: how far apart is measured (``apart``) and
    added, and the own deviation counts the points near its solid as in it (a shift of
    the fit can bring a point on a cap's rim inside); two fits further apart than 1e-5
    give no bound (None)."""

    matrix: np.ndarray  # 4x4
    stretch: float  # L's largest singular value
    condition: float  # kappa
    # An affine copy's (``recognise_alike``): the farthest its vertices are from its own
    # mesh's mapped, in world units (0 for a linked duplicate: they are those).
    residual: float = 0.0
    _fitted: dict = field(default_factory=dict, repr=False, compare=False)  # shape -> apart

    def apart(
        self, own: AffineKind, rec: type[Recogniser], origin: np.ndarray, inv: np.ndarray
    ) -> float:
        """How far a world fit by ``rec`` (its origin and inverse axes) is from the own fit
        ``own`` mapped: the largest distance, in the world fit's canonical frame, between
        where the two put a corner of the canonical box (up to the symmetry of the
        canonical shape nearest); inf if none is near. Two fits of the same structure
        (the same end plane, the same rings) are apart by rounding and by which faces'
        normals chose their axes."""
        return self.apart_and_skew(own, rec, origin, inv)[0]

    def apart_and_skew(
        self, own: AffineKind, rec: type[Recogniser], origin: np.ndarray, inv: np.ndarray
    ) -> tuple[float, float]:
        """apart, and how far the map between the two canonical frames is from that
        symmetry (inf, inf if none is near)."""
        lin = self.matrix[:3, :3]
        n = inv @ lin @ own.axes  # own canonical -> world canonical
        n0 = inv @ (lin @ own.origin + self.matrix[:3, 3] - origin)
        symmetry = rec.symmetry(n)
        if symmetry is None:
            return np.inf, np.inf
        r, r0 = symmetry
        apart = float(norm_rows(rec.kind.CANONICAL_CORNERS @ (n - r).T + (n0 - r0)).max())
        return apart, float(np.abs(n - r).max())

    def fitted(
        self, mesh: Mesh, shape: AffineKind, rec: type[Recogniser]
    ) -> tuple[Recognition | None, float, float]:
        """The own fit of the world fit's kind (``rec``, its recogniser), and
        apart_and_skew of the two (the own fit None, if its mesh is none of that kind;
        worked once a world fit)."""
        seen = self._fitted.get(id(shape))
        if seen is None or seen[0] is not shape:
            found = mesh.known(rec)
            far = (
                (np.inf, np.inf)
                if found is None
                else self.apart_and_skew(found.shape, rec, shape.origin, shape.inv)
            )
            seen = self._fitted[id(shape)] = (shape, found, *far)
        return seen[1:]

    def same_fit(self, mesh: Mesh, shape: AffineKind, rec: type[Recogniser]) -> Recognition | None:
        """The own fit of the world fit's kind (``rec``) when the two are the same fit
        mapped (``apart``, to 1e-5): its checks in the canonical frame hold for the world
        fit."""
        found, apart, _ = self.fitted(mesh, shape, rec)
        return found if apart <= 1e-5 else None

    def bound(self, mesh: Mesh, shape: AffineKind, rec: type[Recogniser]) -> Deviation | None:
        """The world fit ``shape``'s deviation (``rec`` its recogniser) bounded from the
        own fit's, or None where no bound holds."""
        found, apart, skew = self.fitted(mesh, shape, rec)
        if not apart <= 1e-5:  # not the same fit mapped (or no own fit)
            return None
        if not self.condition * (1 + 1e-6) < mesh.linked.ambiguity(rec):
            return None
        try:
            dev = mesh.linked.deviation(rec)
        except NotPrimitive:  # too coarse, counted so
            return None
        sv = mesh.linked.singular(rec)
        # First order in the difference, generously: the stretch at a point, the normals.
        drift = 10 * float(sv[0] / sv[-1]) * (apart + skew)
        shift = 4 * apart * self.stretch * float(sv[0])  # world units
        grow = self.stretch * (1 + 1e-6 + drift)
        half = np.radians(dev.normal_deg) / 2
        # A face's normal is turned towards the surface's: they are at most 90 apart.
        turn = 90.0
        if half < np.pi / 4 and not rec.singular_normals(shape):
            turn = float(np.degrees(2 * np.arctan(self.condition * np.tan(half))))
        turn = min(90.0, turn * (1 + 1e-6) + float(np.degrees(drift)) + 1e-9)
        return Deviation(grow * dev.surface + shift, grow * dev.outside + shift, turn)
