"""What one file's validation is asked to do: the options of a run and a file's task.

Plain data, shared by the batch planner (``batch``) and the per-file work in Blender
(``blender.validate``), so that neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..judge.coverage import COARSE_SHARE

# Blender's answer to compare with (``--compare``): its BVH ray casting over every ray at
# once (fast), Scene.ray_cast ray by ray (exactly the API), or no comparison.
COMPARE = ("bvh", "ray_cast", "none")


# Bytes a camera ray takes at a run's peak, beyond the process itself, with some to spare:
# measured on 0.5 and 2 million rays of a small scene (peak RSS), the analysis alone 122,
# Blender's BVH answer 280 more, the maps 120 to 145 more.
RAY_BYTES = {"analysis": 160, "bvh": 320, "ray_cast": 160, "none": 0, "images": 180}


def bytes_per_ray(compare: str, images: bool) -> float:
    """What one camera ray costs a run that compares with ``compare`` and writes maps or
    not: the frame is refused before it starts if its rays would not fit."""
    return RAY_BYTES["analysis"] + RAY_BYTES[compare] + (RAY_BYTES["images"] if images else 0)


@dataclass(frozen=True)
class Options:
    """How every file is validated (the same for all files of a run)."""

    rays: str | None = None
    camera: str | None = None
    scene: str | None = None  # which scene of each file (default: the file's own)
    view_layer: str | None = None  # which of its view layers (default: the file's own)
    resolution: tuple[int, int] | None = None
    stride: int = 1
    bounds: str = "tight"
    compare: str = "bvh"
    tolerance_surface: float | None = None
    tolerance_normal_deg: float | None = None
    precision: str = "double"
    cull_list: bool | None = None  # name every object culling a listed ray (None: if few)
    # What --save bakes and the snapshot shows: overlays.DEFAULT_CATEGORIES (plain data here).
    overlays: tuple[str, ...] = ("hits", "normals", "disagreements", "heat")
    snapshot_view: str = "camera"  # or "side": a framing side view
    target_gap: float | None = None  # the mesh trade's targets
    target_normal_deg: float | None = None
    min_coverage: float | None = None  # fail below this share checked (judge.coverage)
    coarse_share: float = COARSE_SHARE  # a mesh's gap over its size: beyond it, coarse
    coarse_uncovered: bool = False  # count the rays on coarse meshes as not covered


@dataclass(frozen=True)
class Task:
    """One file to validate and where its outputs go (None: not asked for)."""

    file: str
    report: str | None
    images: str | None
    save: str | None
    options: Options
    frame: int | None = None  # the frame to check (None: the file's current frame)
