"""Module state that outlives an operator: recent analyses, keyed by a run id.

Only plain arrays and dataclasses live here, never bpy data: the scene stores the id
of the run it shows (``scene.analytic_raycast.run_id``), so undo, which restores that
id, restores what the viewport draws. Cleared when a file is loaded.
"""

from __future__ import annotations

import secrets
from collections import OrderedDict
from dataclasses import dataclass, field

from ...analytic.model import SceneObject
from ...outputs.overlays import Overlay

KEEP = 8  # recent runs kept for undo and redo


@dataclass
class Run:
    analysis: object  # blender.analyse.Analysis: trace, comparison, objects (arrays only)
    summary: dict
    overlays: dict = field(default_factory=dict)  # normal length -> Overlay
    batches: dict = field(default_factory=dict)  # drawing settings -> gpu batches

    def objects(self) -> dict[str, SceneObject]:
        return {o.name: o for o in self.analysis.objects}


RUNS: OrderedDict[int, Run] = OrderedDict()


def add(run: Run) -> int:
    run_id = secrets.randbelow(2**31 - 1) + 1
    RUNS[run_id] = run
    while len(RUNS) > KEEP:
        RUNS.popitem(last=False)
    return run_id


def get(run_id: int) -> Run | None:
    return RUNS.get(run_id)


def overlay(run: Run, normal_length: float) -> Overlay:
    from ...outputs.overlays import build_overlay

    key = round(float(normal_length), 12)
    if key not in run.overlays:
        run.overlays.clear()
        run.batches.clear()
        a = run.analysis
        run.overlays[key] = build_overlay(a.trace, a.comparison, normal_length or None)
    return run.overlays[key]


def clear() -> None:
    RUNS.clear()
