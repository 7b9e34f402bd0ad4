"""Each object's error figures (max and 99th percentile) worked for all objects at once
equal numpy's own percentile of each object's values alone, bit for bit."""

import numpy as np

from addon.judge.statistics import per_object


def test_per_object_is_numpys_percentile_of_each_run():
    rng = np.random.default_rng(7)
    for trial in range(300):
        n, m = int(rng.integers(0, 300)), int(rng.integers(1, 30))
        values = np.abs(rng.standard_normal(n)) * 10.0 ** int(rng.integers(-8, 3))
        if n and trial % 3 == 0:
            values[rng.integers(0, n, 5)] = np.inf  # not counted
        if n and trial % 5 == 0:
            values = np.round(values, 1)  # ties
        owner = rng.integers(-2, m, n)  # negative: no object
        maxima, p99 = per_object(values, owner, m)
        for j in range(m):
            run = values[(owner == j) & np.isfinite(values)]
            if len(run) == 0:
                assert maxima[j] is None and p99[j] is None
                continue
            assert maxima[j] == float(run.max())
            assert p99[j] == float(np.percentile(run, 99, method="linear"))


def test_short_and_long_runs_together_are_numpys_percentile_of_each():
    """A scatter's objects have runs of a few values (their 99th percentile between their
    two largest), a big object's thousands (sorted): both in one call, ties and repeated
    maxima included, bit for bit numpy's."""
    rng = np.random.default_rng(11)
    for trial in range(20):
        m = int(rng.integers(50, 400))
        owner = np.concatenate([rng.integers(-1, m, 6000), np.full(int(rng.integers(0, 900)), 3)])
        values = rng.random(len(owner))
        if trial % 2:
            values = np.floor(values * 4)  # ties: a run's largest value more than once
        maxima, p99 = per_object(values, owner, m)
        for j in range(m):
            run = values[owner == j]
            if len(run) == 0:
                assert maxima[j] is None and p99[j] is None
                continue
            assert maxima[j] == float(run.max())
            assert p99[j] == float(np.percentile(run, 99, method="linear")), (j, len(run))
