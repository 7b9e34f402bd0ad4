"""What a bake keeps of a layer too large to bake whole: every flagged mark, the worst
heat, an even spread of the rest, whatever the marks' order."""

import numpy as np

from addon.blender.bake import baked_part
from addon.outputs.overlays import CATEGORY_NAMES, Points


def markers(n: int, rng) -> Points:
    heat = CATEGORY_NAMES["Markers"].index("heat")
    category = np.full(n, heat, np.int8)
    value = rng.uniform(0.0, 1e-4, n)
    return Points(np.zeros((n, 3)), category, np.ones(n), value, np.arange(n))


def test_worst_and_flagged_kept_within_the_limit():
    rng = np.random.default_rng(3)
    n, limit = 100_000, 4_000
    marks = markers(n, rng)
    flagged = rng.choice(n, 500, replace=False)
    marks.category[flagged] = CATEGORY_NAMES["Markers"].index("ray_cast hit")
    worst = np.setdiff1d(rng.choice(n, 300, replace=False), flagged)
    marks.value[worst] = 1.0 + rng.uniform(size=len(worst))  # far above the rest
    kept = baked_part("Markers", marks, limit)
    assert len(kept) == limit and len(np.unique(kept)) == limit
    assert set(flagged) <= set(kept.tolist())
    assert set(worst) <= set(kept.tolist())  # the worst heat is not sampled away
    # The rest spread evenly: every tenth of the marks has its share, give or take.
    rest = np.setdiff1d(kept, np.concatenate([flagged, worst]))
    per_tenth = np.bincount(rest * 10 // n, minlength=10)
    assert per_tenth.min() >= 0.8 * per_tenth.mean()
    # The same marks in reverse order: the same flagged and worst ones kept.
    order = np.arange(n)[::-1]
    again = set(order[baked_part("Markers", marks.subset(order), limit)].tolist())
    assert set(flagged) <= again and set(worst) <= again


def test_small_layers_baked_whole():
    marks = markers(10, np.random.default_rng(0))
    assert baked_part("Markers", marks, 40).tolist() == list(range(10))
