"""How much of what Blender's ray casting stops on a verdict checked.

A ray Blender's ray casting stops on is *checked* when it stopped on a modelled primitive:
the comparison then judges its hit against the exact surface. Every other one is not,
and the cause says why: the object it stopped on is not a primitive (its reason), it is
an instance that is not modelled, or its mesh is so coarse that its tolerance cannot tell
a defect from tessellation (counted as not covered when asked). A pass that checked 2 %
of what renders is no pass: every verdict carries its coverage.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..analytic.model import SceneObject
from ..analytic.tracer import Trace
from .answer import NO_HIT, UNMODELLED
from .compare import Comparison

# Below this share of its mesh's bounding radius a mesh's deepest gap is fine; above it
# the tolerance it earns is loose enough to pass a missing face (measured: Blender's
# 32 x 16 UV sphere 1.9 %, its 32-vertex cylinder 0.5 %, an 8 x 4 UV sphere 14 %, a
# 4-segment cone 24 %).
COARSE_SHARE = 0.05
# A file whose coverage is below this says so in a warning, also under --quiet.
LOW_COVERAGE = 0.5
CAUSES_LISTED = 20  # the largest causes named; the rest summed


def coarse_objects(objects: list[SceneObject], share: float = COARSE_SHARE) -> list[str]:
    """The modelled objects whose mesh's deepest gap is more than ``share`` of its size."""
    out = []
    for obj in objects:
        if obj.shape is None or obj.deviation is None:
            continue
        radius = float(obj.shape.bounding_sphere()[1])
        if radius > 0 and obj.deviation.surface > share * radius:
            out.append(obj.name)
    return out


def coverage(
    objects: list[SceneObject],
    trace: Trace,
    cmp: Comparison | None,
    coarse: list[str] | None = None,
    coarse_uncovered: bool = False,
) -> dict | None:
    """The summary's ``coverage``: of the rays Blender's ray casting stopped on, how many
    were checked against a modelled primitive (count and share) and how many not, by
    cause, largest first. None without a comparison (nothing says what Blender hits)."""
    if cmp is None:
        return None
    other = cmp.other
    stopped = other.obj != NO_HIT
    total = int(stopped.sum())
    checked = other.obj >= 0
    coarse = set(coarse or ())
    causes: Counter = Counter()
    if coarse and coarse_uncovered:
        names = [s.name for s in trace.shapes]
        on_coarse = checked & np.isin(other.obj, [j for j, n in enumerate(names) if n in coarse])
        why = "a coarse mesh (its tolerance cannot tell a defect from tessellation)"
        for j, count in zip(*np.unique(other.obj[on_coarse], return_counts=True), strict=True):
            causes[(names[j], why)] += int(count)
        checked = checked & ~on_coarse
    reasons = {o.name: o.reason for o in objects if o.shape is None}
    unmodelled = np.flatnonzero(other.obj == UNMODELLED)
    if len(unmodelled):
        instance = other.instance if other.instance is not None else np.zeros(len(other.obj), bool)
        keys = [(other.name[i], bool(instance[i])) for i in unmodelled.tolist()]
        for (name, on_instance), count in Counter(keys).items():
            why = reasons.get(name)
            if why is None:
                why = "an instance that is not modelled" if on_instance else "not modelled"
            causes[(name, why)] += count
    ranked = sorted(causes.items(), key=lambda kv: (-kv[1], str(kv[0][0])))
    listed = [{"object": name, "reason": why, "rays": n} for (name, why), n in ranked]
    out = {
        "ray_cast_hits": total,
        "checked": int(checked.sum()),
        "share": float(checked.sum() / total) if total else None,
        "not_checked": total - int(checked.sum()),
        "causes": listed[:CAUSES_LISTED],
    }
    if len(listed) > CAUSES_LISTED:
        rest = listed[CAUSES_LISTED:]
        out["more_causes"] = {"objects": len(rest), "rays": sum(c["rays"] for c in rest)}
    return out


def largest_causes(cov: dict, count: int = 3) -> str:
    """The largest causes in words: "Scatter (an instance that is not modelled): 13,986
    rays; ..."."""
    return "; ".join(
        f"{c['object']} ({c['reason']}): {c['rays']:,} rays" for c in cov["causes"][:count]
    )


def coverage_words(cov: dict | None) -> str | None:
    """ "checked 98.2 % of 14,274 rays Blender stops on" (None when not compared)."""
    if cov is None:
        return None
    if not cov["ray_cast_hits"]:
        return "no ray stops on anything"
    return f"checked {cov['share']:.1%} of the {cov['ray_cast_hits']:,} rays Blender stops on"
