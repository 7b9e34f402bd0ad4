"""Values grouped by the object they belong to, in arrays."""

from __future__ import annotations

import numpy as np


def by_object(x: np.ndarray, m: int):
    """(j, the indices i with x[i] == j) for each object j present, in order: one sort,
    not a pass over all of x per object."""
    order = np.argsort(x, kind="stable")
    ends = np.searchsorted(x[order], np.arange(m + 1))
    for j in np.flatnonzero(np.diff(ends)).tolist():
        yield j, order[ends[j] : ends[j + 1]]
