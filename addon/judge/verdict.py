"""One analysis judged: everything a report states, worked out here once, so that the
report, the panel and the command line format the same numbers and none recomputes."""

from __future__ import annotations

from dataclasses import dataclass

from ..analytic.model import SceneObject
from ..analytic.tracer import Trace
from .compare import Comparison
from .coverage import COARSE_SHARE, LOW_COVERAGE, coarse_objects, coverage, largest_causes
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
    trades: Trades  # per object, its mesh's trade (None for one not read from a mesh)
    warnings: list  # what the verdict itself says beyond the analysis (low coverage...)


class Trades:
    """Each object's mesh trade (``trade.trade``; None for one not read from a mesh),
    worked when it is first asked for: a report names at most a hundred of a
    prototype's instances, and 10^6 instances' trades cost seconds."""

    def __init__(self, objects: list[SceneObject], gap: float | None, normal_deg: float | None):
        self.objects, self.gap, self.normal_deg = objects, gap, normal_deg
        self.made: dict[int, dict | None] = {}

    def __len__(self) -> int:
        return len(self.objects)

    def __getitem__(self, j: int) -> dict | None:
        if j not in self.made:
            obj = self.objects[j]
            known = obj.shape is not None and obj.deviation is not None
            self.made[j] = trade(obj, self.gap, self.normal_deg) if known else None
        return self.made[j]


def judge(
    objects: list[SceneObject],
    result: Trace,
    comparison: Comparison | None = None,
    targets: dict | None = None,
    min_coverage: float | None = None,
    coarse_share: float = COARSE_SHARE,
    coarse_uncovered: bool = False,
) -> Verdict:
    """The verdict on one analysis; ``targets`` ({"gap", "normal_deg"}) are the mesh
    trade's (``trade``). It fails where a ray disagrees, where the coverage is below
    ``min_coverage`` (a share), and where a modelled mesh has a defect of its own (a hole,
    faces turned inward), whether a ray meets it or not. Meshes whose deepest gap is more
    than ``coarse_share`` of their size are coarse: said, and with ``coarse_uncovered``
    their rays count as not covered."""
    targets = targets or {}
    trades = Trades(objects, targets.get("gap"), targets.get("normal_deg"))
    summary = summary_counts(result, comparison)
    coarse = coarse_objects(objects, coarse_share)
    cov = coverage(objects, result, comparison, coarse, coarse_uncovered)
    failures, warnings = [], []
    for obj in objects:
        failures += [f"{obj.name}: {defect}" for defect in obj.defects]
    if cov is not None and cov["share"] is not None:
        words = f"coverage {cov['share']:.1%} of the {cov['ray_cast_hits']:,} rays Blender stops on"
        if min_coverage is not None and cov["share"] < min_coverage:
            causes = largest_causes(cov)
            failures.append(
                f"{words} is below --min-coverage {min_coverage:.1%}"
                + (f"; largest causes: {causes}" if causes else "")
            )
        elif cov["share"] < LOW_COVERAGE:
            warnings.append(
                f"coverage: only {cov['share']:.1%} of the {cov['ray_cast_hits']:,} rays "
                f"Blender stops on were checked; largest causes: {largest_causes(cov)}"
            )
    if coarse:
        listed = ", ".join(coarse[:5]) + (f" and {len(coarse) - 5} more" if len(coarse) > 5 else "")
        lies, their = ("lies", "its") if len(coarse) == 1 else ("lie", "their")
        warnings.append(
            f"coarse meshes: {listed} {lies} more than {coarse_share:.0%} of {their} size from "
            f"{their} exact surface; the tolerance it earns cannot tell a defect from "
            "tessellation"
        )
    summary.update(coverage=cov, coarse=coarse, failures=failures)
    if failures:
        summary.update(passed=False, status="failed", checked=True)
    return Verdict(
        objects,
        result,
        comparison,
        object_figures(result, comparison),
        listing(result, comparison),
        summary,
        trades,
        warnings,
    )
