"""The worked exercise the project starts from (seed/000): its shapes and its two rays."""

from __future__ import annotations

import numpy as np

from .kinds import Box, Cylinder, Kind, Sphere
from .rays import Rays, make_rays

# Rays along +z through the pixels (32, 52) and (32, 58) of the xy-plane.
RAY_ORIGINS = np.array([[32.0, 52.0, 0.0], [32.0, 58.0, 0.0]])
RAY_DIRECTION = np.array([0.0, 0.0, 1.0])


def seed_shapes(cylinder2_capped: bool = False) -> list[Kind]:
    """The seed's five objects in its own parameters.

    Its answers treat the cylinders as open tubes: Cylinder 2's axis runs along the
    rays, both rays pass inside it and "both rays miss".
    """
    return [
        Cylinder("Cylinder 1", (20, 50, 50), (50, 50, 50), 10, capped=False),
        Cylinder("Cylinder 2", (35, 55, 40), (35, 55, 60), 5, capped=cylinder2_capped),
        Sphere("Sphere 1", (20, 50, 50), 10),
        Box("Box 1", (35, 45, 40), [(15, 0, 0), (0, 15, 0), (0, 0, 20)]),
        Box("Box 2", (30, 55, 40), [(5, 0, 0), (0, -5, 0), (0, 0, 20)]),
    ]


def seed_rays() -> Rays:
    return make_rays(RAY_ORIGINS, RAY_DIRECTION)
