"""Many objects' parameters as arrays, grouped by kind, and the kernels dispatched on them.

Every routine works on (ray, object) pairs given as component-major ray arrays (3, k)
and object indices (k,), or on one object broadcast over a block of rays (3, ...); within
a kind one call of its kernel serves all of its pairs (``kinds`` holds the kernels, this
module only groups and gathers). Points and normals are computed afterwards, only for
the hits that are wanted.
"""

from __future__ import annotations

import numpy as np

from .blocks import bounding_balls
from .kinds import KINDS, Kind, by_class


class Packed:
    """The objects' parameters by kind: ``group[j]`` is object j's kind group, ``local[j]``
    its column in that group's arrays (each a kind's ``pack``, objects on the last axis)."""

    def __init__(self, shapes: list[Kind], dtype=np.float64):
        self.shapes = list(shapes)
        self.exact = dtype == np.float64
        m = len(shapes)
        self.group = np.zeros(m, np.int8)
        self.local = np.zeros(m, np.int64)
        self.classes: list[type[Kind]] = []
        self.params: list[dict] = []
        self.members: list[np.ndarray] = []  # each group's objects
        self._one: dict = {}
        self._balls: tuple | None = None
        of_class = by_class(self.shapes)
        for cls in KINDS.values():  # the table's order: groups are the same for the same kinds
            members = of_class.get(cls)
            if members is None:
                continue
            g = len(self.classes)
            self.group[members] = g
            self.local[members] = np.arange(len(members))
            one = len(members) == m  # all of one kind: the list as it is
            packed = cls.pack(self.shapes if one else [shapes[j] for j in members.tolist()])
            self.classes.append(cls)
            self.params.append({k: _as(v, dtype) for k, v in packed.items()})
            self.members.append(members)
        unknown = set(of_class) - set(KINDS.values())
        if unknown:
            raise ValueError(f"unknown primitive kinds {sorted(c.__name__ for c in unknown)}")

    @property
    def groups(self) -> range:
        return range(len(self.classes))

    def balls(self) -> tuple[np.ndarray, np.ndarray]:
        """``blocks.bounding_balls`` of the objects (centres (m, 3), radii (m,)), read off
        the parameters where a kind can (``Kind.packed_balls``: 10^6 spheres' are there
        already), the same values; made once."""
        if self._balls is None:
            m = len(self.shapes)
            centres, radii = np.zeros((m, 3)), np.zeros(m)
            for g, cls in enumerate(self.classes):
                at = self.members[g]
                read = cls.packed_balls(self.params[g]) if self.exact else None
                if read is not None:
                    centres[at], radii[at] = read[0].T, read[1]
                else:
                    centres[at], radii[at] = bounding_balls([self.shapes[j] for j in at.tolist()])
            self._balls = centres, radii
        return self._balls

    def take(self, g: int, local: np.ndarray) -> dict:
        """Group g's parameters of the objects ``local`` (one per pair)."""
        return {k: v[..., local] for k, v in self.params[g].items()}

    def one(self, j: int, ndim: int) -> tuple[type[Kind], dict]:
        """Object j's class and parameters, shaped to broadcast over ray arrays of ``ndim``
        dimensions ((3, k), or (3, h, w) blocks); made once per object and shape."""
        key = (j, ndim)
        if key not in self._one:
            g, i = self.group[j], self.local[j]
            ones = (1,) * (ndim - 1)
            self._one[key] = (
                self.classes[g],
                {k: v[..., i].reshape(v.shape[:-1] + ones) for k, v in self.params[g].items()},
            )
        return self._one[key]


def _as(a: np.ndarray, dtype) -> np.ndarray:
    a = np.asarray(a)
    return a.astype(dtype) if a.dtype.kind == "f" else a


def intersect_one(packed: Packed, j: int, o, d):
    """t and part (...) of object ``j`` against rays ``o``, ``d`` (3, ...), either shared
    (3, 1...)."""
    cls, p = packed.one(j, max(np.ndim(o), np.ndim(d)))
    return cls.hit(p, o, d)


def intersect(packed: Packed, o, d, obj) -> tuple[np.ndarray, np.ndarray]:
    """t (k,) (inf = miss) and part (k,) for pairs of rays ``o``, ``d`` (3, k) and objects
    ``obj`` (k,)."""
    t = np.full(len(obj), np.inf)
    part = np.zeros(len(obj), np.int8)
    groups = packed.group[obj]
    for g in packed.groups:
        sel = np.flatnonzero(groups == g)
        if len(sel):
            p = packed.take(g, packed.local[obj[sel]])
            t[sel], part[sel] = packed.classes[g].hit(p, o[:, sel], d[:, sel])
    return t, part


def surface(packed: Packed, o, d, t, obj, part) -> tuple[np.ndarray, np.ndarray]:
    """Hit points (3, k), re-projected onto the exact surface, and unit outward normals
    (3, k) of hits at ``t`` (k,) along rays ``o``, ``d`` (3, k) on objects ``obj`` (k,), on
    their parts ``part`` (k,)."""
    p = np.array(np.broadcast_to(o + t * d, (3, len(obj))))
    n = np.zeros(p.shape)
    groups = packed.group[obj]
    for g in packed.groups:
        sel = np.flatnonzero(groups == g)
        if len(sel):
            params = packed.take(g, packed.local[obj[sel]])
            p[:, sel], n[:, sel] = packed.classes[g].surface(params, p[:, sel], part[sel])
    return p, n + 0.0  # + 0.0 turns -0.0 into 0.0
