"""Numerical stability at the extremes, against a 60-digit reference (see docs/ACCURACY.md)."""

from __future__ import annotations

import numpy as np
import pytest
from extremes import cases
from reference import errors

from addon.analytic.rays import make_rays
from addon.analytic.trace import trace

CASES = cases()


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_extreme_case(case):
    rays = make_rays(case.origins, case.directions)
    result = trace(rays, [case.shape], complete=True)
    err = errors(result, case.shape, rays.origins, rays.given)
    # No NaN or inf anywhere for finite input, and the seed's boundary rule as the reference.
    assert err["finite"] and err["mismatch"] == 0
    assert np.all(np.isfinite(result.hit_t)) and np.all(np.isfinite(result.hit_normal))
    assert err["unit"] <= 1e-14
    if case.expect_hits is not None:
        assert err["hits"] == (len(rays) if case.expect_hits else 0)
    if case.conditioned:
        assert err["distance"] <= 1e-12 and err["point"] <= 1e-12, err
    else:  # near tangency: measured and documented, bounded by sqrt(eps)
        assert err["distance"] <= 1e-6, err
