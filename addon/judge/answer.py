"""Blender's answer, as its engines give it: per ray the nearest hit of its ray casting
on the tessellated meshes (the object, where, the face's normal). The engines
(``blender.engines``) fill it in; the comparison judges it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NO_HIT, UNMODELLED = -1, -2  # an OtherHits.obj that is no modelled object's index


@dataclass
class OtherHits:
    """Another caster's nearest hit per ray: object index (or NO_HIT / UNMODELLED)."""

    obj: np.ndarray  # (n,)
    name: list  # (n,) the hit object's name, None for no hit
    point: np.ndarray  # (n, 3)
    normal: np.ndarray  # (n, 3)
    seconds: float = 0.0
    instance: np.ndarray | None = None  # (n,) bool: the hit is on an instance (not modelled)
