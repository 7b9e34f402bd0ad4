"""Properties that must hold for any input (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from addon.analytic import cull
from addon.analytic.kinds import Box, Cylinder, Sphere
from addon.analytic.packed import Packed, intersect
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace

coord = st.floats(-50, 50, allow_nan=False)
size = st.floats(0.05, 20, allow_nan=False)
vec = st.tuples(coord, coord, coord)
direction = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda d: max(map(abs, d)) > 1e-3
)


@st.composite
def shapes(draw):
    kind = draw(st.sampled_from(["sphere", "cylinder", "capped", "box"]))
    c = np.array(draw(vec))
    if kind == "sphere":
        return Sphere("s", c, draw(size))
    if kind in ("cylinder", "capped"):
        axis = np.array(draw(direction)) * draw(size)
        return Cylinder("c", c, c + axis, draw(size), capped=kind == "capped")
    edges = np.array([draw(direction) for _ in range(3)]) * draw(size)
    with np.errstate(divide="ignore", invalid="ignore"):
        det = np.linalg.det(edges)
    if not abs(det) >= 1e-6 * np.prod(np.linalg.norm(edges, axis=1)):
        edges = np.eye(3) * draw(size)
    return Box("b", c, edges)


@st.composite
def ray_sets(draw):
    n = draw(st.integers(1, 40))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    origins = rng.uniform(-60, 60, (n, 3))
    if draw(st.booleans()):  # parallel rays: the rectangle tests
        d = np.array(draw(direction))
        return make_rays(origins, np.tile(d, (n, 1)))
    return make_rays(origins, rng.normal(size=(n, 3)))


def exact_hits(shape, rays) -> np.ndarray:
    """t of every ray against the shape, with no culling at all."""
    n = len(rays)
    return intersect(
        Packed([shape]),
        np.broadcast_to(rays.o, (3, n)),
        np.broadcast_to(rays.d, (3, n)),
        np.zeros(n, int),
    )[0]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shapes(), ray_sets(), st.sampled_from(["exercise", "tight"]))
def test_culling_never_rejects_a_pair_that_hits(shape, rays, bounds):
    t = exact_hits(shape, rays)
    # Aim some rays at the shape too, so that hits are common.
    codes = cull.cull_codes(rays, shape, bounds)
    assert not np.any((codes != cull.CANDIDATE) & np.isfinite(t))
    centre = shape.bounding_sphere()[0]
    aimed = make_rays(rays.origins, centre - rays.origins + 1e-9)
    t = exact_hits(shape, aimed)
    codes = cull.cull_codes(aimed, shape, bounds)
    assert not np.any((codes != cull.CANDIDATE) & np.isfinite(t))


@settings(max_examples=150, deadline=None)
@given(st.lists(shapes(), min_size=1, max_size=6), ray_sets())
def test_the_nearest_hit_is_the_minimum_over_objects(objs, rays):
    result = trace(rays, objs, complete=True)
    per_object = np.stack([exact_hits(s, rays) for s in objs])
    best = per_object.min(axis=0)
    hit = np.isfinite(best)
    assert np.array_equal(hit, result.nearest >= 0)
    assert np.array_equal(result.hit_t[result.nearest[hit]], best[hit])


@settings(max_examples=150, deadline=None)
@given(
    st.lists(shapes(), min_size=1, max_size=4),
    ray_sets(),
    st.floats(-300, 300).map(lambda e: 10.0**e),
)
def test_results_do_not_change_when_the_direction_is_scaled(objs, rays, scale):
    a = trace(rays, objs, complete=True)
    b = trace(make_rays(rays.origins, rays.given * scale), objs, complete=True)
    assert np.array_equal(a.nearest >= 0, b.nearest >= 0)
    hit = a.nearest >= 0
    np.testing.assert_allclose(b.hit_t[b.nearest[hit]], a.hit_t[a.nearest[hit]], rtol=1e-12)
