"""How fine a kind's mesh must be: the coarsest resolution whose deviation meets a target.

Each kind with a resolution gives its mesh's deviation at any resolution (its own
formula: the sagitta of a polygon, the spread of face normals) and the triangles that
costs; the search here is shared. A kind whose mesh is its exact surface at any
resolution (flat faces) has none, and says why.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

# Blender's cylinder, cone and circle take up to 10,000,000 vertices, its UV sphere up to
# 100,000 segments; suggestions stop at this many segments (or vertices).
MAX_SEGMENTS = 100_000


class NoResolution(ValueError):
    """The kind's mesh has no resolution to choose (the message says why)."""


@dataclass(frozen=True)
class Resolution:
    """A mesh of a kind at one resolution: what Blender's Add > Mesh would be asked for,
    its triangles, and how far it would lie from the exact surface."""

    mesh: str  # "uv_sphere", "ico_sphere", "cylinder", "cone", "circle"
    params: dict  # {"segments", "rings"} | {"subdivisions"} | {"segments"} | {"vertices"}
    triangles: int
    gap: float  # deepest gap to the exact surface, scene units
    normal_deg: float  # largest angle between a face normal and the exact normals on it

    def as_dict(self) -> dict:
        return {
            "mesh": self.mesh,
            **self.params,
            "triangles": self.triangles,
            "gap": self.gap,
            "normal_deg": self.normal_deg,
        }


def meets(res: Resolution, gap: float | None, normal_deg: float | None) -> bool:
    """Whether a mesh's deviation is within both targets (None: no target)."""
    return (gap is None or res.gap <= gap) and (normal_deg is None or res.normal_deg <= normal_deg)


def coarsest(
    levels: Sequence[int],
    at: Callable[[int], Resolution],
    gap: float | None,
    normal_deg: float | None,
) -> tuple[Resolution, Resolution | None]:
    """The coarsest of ``levels`` (finer as they go) meeting the targets, and the next coarser
    one (None when it is the coarsest there is); the finest level when none meets them (the
    caller tells by ``meets``). The deviation falls as the level rises: search by doubling,
    then bisection, then step back while the next coarser still meets (a safeguard)."""
    if gap is not None and not gap > 0:
        raise ValueError(f"a target gap must be positive, not {gap}")
    if normal_deg is not None and not normal_deg > 0:
        raise ValueError(f"a target normal angle must be positive, not {normal_deg}")
    ok = lambda i: meets(at(levels[i]), gap, normal_deg)  # noqa: E731
    hi, last = 0, len(levels) - 1
    while not ok(hi) and hi < last:
        hi = min(last, 2 * hi + 1)
    lo = (hi - 1) // 2 if hi else 0  # levels[lo] fails unless lo == hi == 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    while hi > 0 and ok(hi - 1):
        hi -= 1
    return at(levels[hi]), (at(levels[hi - 1]) if hi > 0 else None)


def sagitta(radius: float, segments: int) -> float:
    """The deepest gap between a circle of ``radius`` and its inscribed regular polygon."""
    return radius * (1 - math.cos(math.pi / segments))


def polygon_triangles(segments: int, fill: str | None) -> int:
    """Triangles of a filled polygon of ``segments`` sides (NGON, TRIFAN) or none (NOTHING)."""
    return {"NGON": segments - 2, "TRIFAN": segments}.get(fill or "NGON", 0)
