"""One analysis judged: everything a report states, worked out here once, so that the
report, the panel and the command line format the same numbers and none recomputes."""

from __future__ import annotations

from dataclasses import dataclass

from ..analytic.model import SceneObject
from ..analytic.tracer import Trace
from .compare import Comparison
from .listing import Listing, listing
from .statistics import ObjectFigures, object_figures, summary_counts
from .trade import trade


@dataclass
class Verdict:
    objects: list[SceneObject]  # every object looked at, modelled or not
    trace: Trace  # the analytic pass over the modelled ones
    comparison: Comparison | None  # Blender's answer judged (None: not compared)
    figures: ObjectFigures
    listing: Listing
    summary: dict
    trades: list  # per object, its mesh's trade (None for one not read from a mesh)


def judge(
    objects: list[SceneObject],
    result: Trace,
    comparison: Comparison | None = None,
    targets: dict | None = None,
) -> Verdict:
    """The verdict on one analysis; ``targets`` ({"gap", "normal_deg"}) are the mesh
    trade's (``trade``)."""
    targets = targets or {}
    trades = [
        trade(obj, targets.get("gap"), targets.get("normal_deg"))
        if obj.shape is not None and obj.deviation is not None
        else None
        for obj in objects
    ]
    return Verdict(
        objects,
        result,
        comparison,
        object_figures(result, comparison),
        listing(result, comparison),
        summary_counts(result, comparison),
        trades,
    )
