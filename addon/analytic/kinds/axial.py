"""What the elliptic cylinder and the cone share: a canonical solid of revolution about z
between the end discs at z = 0 (the unit disc) and z = 1 (of radius ``top``: 1 for the
cylinder, the ratio for a cone), under origin + axes s.

The axes' x and y columns are the semi-axis vectors of the end at c1 = origin, the z
column c2 - c1; the solid is capped (both ends closed) or open.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .affine import AffineKind
from .base import box_around

# Below this |axis x w| an axis counts as parallel to the rays (the seed's second test).
PARALLEL_AXIS = 1e-9


class AxialKind(AffineKind):
    """The canonical solid of revolution (see the module); subclasses have a ``capped``
    dataclass field and say the top end's radius (``top``)."""

    CANONICAL_CORNERS = box_around(
        np.array([[0.0, 0, 0], [0, 0, 1]]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    )

    @property
    def top(self) -> float:
        """The radius of the end at z = 1 (the end at z = 0 has 1)."""
        raise NotImplementedError

    @property
    def c1(self) -> np.ndarray:
        return self.origin

    @property
    def c2(self) -> np.ndarray:
        return self.origin + self.axes[:, 2]

    @property
    def closed(self) -> bool:
        return self.capped

    def tight_extent(self, axis):
        """Along ``axis``: the ends' centres and, about each, its section's reach."""
        a = self.axes.T @ axis
        reach = float(np.hypot(a[0], a[1]))
        base, top = float(self.c1 @ axis), float(self.c2 @ axis)
        lo = min(base - reach, top - self.top * reach)
        hi = max(base + reach, top + self.top * reach)
        return lo, hi

    def bounding_sphere(self):
        """About the axis's midpoint m: a rim point of the end at c1, m - h/2 + e (e in the
        end's plane, |e| at most its largest semi-axis), is within
        sqrt(|h|^2/4 + |e|^2 + |P h| |e|) of m, P the projection onto that plane; the other
        end's rim, top e, no farther."""
        return self._sphere

    @cached_property
    def _sphere(self) -> tuple[np.ndarray, float]:
        h = self.axes[:, 2]
        sec = self.axes[:, :2]
        widest = float(np.linalg.svd(sec, compute_uv=False)[0])
        basis, _ = np.linalg.qr(sec)
        along = float(np.linalg.norm(basis.T @ h))
        return self.origin + h / 2, float(np.sqrt(h @ h / 4 + widest**2 + along * widest))
