"""Numerical stability at the extremes, against a 60-digit reference (see docs/ACCURACY.md)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.cameras import camera
from helpers.extremes import cases
from helpers.reference import errors, errors_at
from helpers.shapes import random_rotation, random_shape

from addon.analytic.kinds import Box, Cylinder, Disc, Plane, Sphere
from addon.analytic.rays import grid_rays, make_rays
from addon.analytic.tracer import trace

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


@pytest.mark.parametrize("ortho", [True, False])
def test_the_frame_kernels_against_the_reference(rng, ortho):
    """The frame pass's kernels (a column part plus a row part) on sampled pixels of a
    frame, each kind of object alone in view, against the 60-digit reference."""
    rays = grid_rays(camera(rng, ortho, width=96, height=54))
    shapes = [
        Sphere("s", rng.normal(size=3), 3.0),
        Cylinder("c", rng.normal(size=3) - 2, rng.normal(size=3) + 2, 1.5),
        Box("b", rng.normal(size=3) - 2, random_rotation(rng) * 3.5),
    ]
    # Every other kind under a random affine map, as big in view; the flat ones turned
    # to face the camera (edge on, they would cover a few pixels).
    shapes += [
        random_shape(rng, kind, kind, c=rng.normal(size=3))
        for kind in ("ellipsoid", "elliptic_cylinder", "cone")
    ]
    for k in range(3, len(shapes)):
        s = shapes[k]
        shapes[k] = type(s)(
            s.name,
            s.origin,
            s.axes * 2.5,
            *[getattr(s, f) for f in ("ratio", "capped") if hasattr(s, f)],
        )
    right, up = rays.grid.matrix[:3, 0], rays.grid.matrix[:3, 1]
    tilt = np.cross(right, up) * 0.4
    shapes.append(Plane.spanned("p", -3 * right - 2 * up, 6 * right + tilt, 4 * up))
    shapes.append(Disc.spanned("d", rng.normal(size=3), 3 * right + tilt, 2 * up + 0.5 * right))
    for shape in shapes:
        result = trace(rays, [shape], complete=False)
        hits, misses = np.flatnonzero(result.nearest >= 0), np.flatnonzero(result.nearest < 0)
        assert len(hits) > 60, shape.kind
        idx = np.r_[rng.choice(hits, 60, replace=False), rng.choice(misses, 20, replace=False)]
        err = errors_at(result, shape, rays, idx)
        assert err["finite"] and err["mismatch"] == 0 and err["hits"] == 60
        assert err["distance"] <= 1e-12 and err["point"] <= 1e-12, (shape.kind, err)
        assert err["normal"] <= 1e-12, (shape.kind, err)
