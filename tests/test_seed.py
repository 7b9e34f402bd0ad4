"""Every number of the worked exercise (seed/000), from the analytic module."""

from __future__ import annotations

import numpy as np
import pytest

from addon.analytic import cull
from addon.analytic.kinds import Box, Cylinder, Sphere, rect
from addon.analytic.rays import make_rays
from addon.analytic.seed import seed_rays, seed_shapes
from addon.analytic.tracer import trace

X, Y = np.eye(3)[0], np.eye(3)[1]

# The seed's rectangles [x_min, x_max, y_min, y_max]: its own formulas, and the exact extent.
SEED_RECTS = {
    "Cylinder 1": [10, 60, 40, 60],
    "Cylinder 2": [30, 40, 50, 60],
    "Sphere 1": [10, 30, 40, 60],
    "Box 1": [35, 50, 45, 60],
    "Box 2": [30, 35, 50, 55],
}
TIGHT_RECTS = {**SEED_RECTS, "Cylinder 1": [20, 50, 40, 60]}


def by_name(shapes):
    return {s.name: s for s in shapes}


@pytest.mark.parametrize("bounds, expected", [("exercise", SEED_RECTS), ("tight", TIGHT_RECTS)])
def test_rectangles(bounds, expected):
    for name, shape in by_name(seed_shapes()).items():
        assert rect(shape, X, Y, bounds) == tuple(expected[name]), name


def test_seed_rays_are_parallel_along_z_in_the_xy_plane():
    rays = seed_rays()
    assert rays.parallel
    u, v, w = rays.basis
    assert u.tolist() == [1, 0, 0] and v.tolist() == [0, 1, 0] and w.tolist() == [0, 0, 1]
    assert rays.pixels().T.tolist() == [[32, 52], [32, 58]]


@pytest.mark.parametrize("bounds", ["exercise", "tight"])
def test_cull_decisions(bounds):
    rays = seed_rays()
    codes = {s.name: cull.cull_codes(rays, s, bounds).tolist() for s in seed_shapes()}
    # Both rays could still hit both cylinders ("a further test is needed").
    assert codes["Cylinder 1"] == [cull.CANDIDATE, cull.CANDIDATE]
    # Cylinder 2's axis is parallel to the rays: the disc test (distance 3*sqrt(2) < 5) passes.
    assert codes["Cylinder 2"] == [cull.CANDIDATE, cull.CANDIDATE]
    # "Both rays are outside": Sphere 1 and Box 1.
    assert codes["Sphere 1"] == [cull.RECT, cull.RECT]
    assert codes["Box 1"] == [cull.RECT, cull.RECT]
    # "The test excludes Ray2 ... fails for Ray1".
    assert codes["Box 2"] == [cull.CANDIDATE, cull.RECT]


def test_hits_and_normals_of_the_open_cylinders():
    result = trace(seed_rays(), seed_shapes())
    hits = {}
    for i in range(2):
        sl = result.hits_of(i)
        for k in range(sl.start, sl.stop):
            hits[i, result.shapes[result.hit_obj[k]].name] = (
                result.hit_t[k],
                result.hit_point[k],
                result.hit_normal[k],
            )
    assert set(hits) == {(0, "Box 2"), (0, "Cylinder 1"), (1, "Cylinder 1")}
    # Cylinder 1, ray 1: components (0, 2, -sqrt(96)), normalised (0, 1, -2 sqrt 6) / 5.
    t, p, n = hits[0, "Cylinder 1"]
    np.testing.assert_allclose(n, np.array([0, 1, -2 * np.sqrt(6)]) / 5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p, [32, 52, 50 - np.sqrt(96)], rtol=1e-15)
    assert t == pytest.approx(50 - np.sqrt(96), rel=1e-15)
    # Ray 2: components (0, 8, -6), normalised (0, 0.8, -0.6).
    t, p, n = hits[1, "Cylinder 1"]
    np.testing.assert_allclose(n, [0, 0.8, -0.6], rtol=0, atol=1e-15)
    assert t == pytest.approx(44, rel=1e-15)
    # Box 2: ray 1 hits end on, normal (0, 0, -1), at the bottom face z = 40.
    t, p, n = hits[0, "Box 2"]
    assert n.tolist() == [0, 0, -1] and t == 40 and p.tolist() == [32, 52, 40]
    # Nearest first: Box 2 (z = 40) before Cylinder 1 (z = 40.2).
    assert result.shapes[result.hit_obj[result.nearest[0]]].name == "Box 2"
    assert result.shapes[result.hit_obj[result.nearest[1]]].name == "Cylinder 1"


def test_cylinder_2_missed_as_a_tube_and_hit_at_z_40_when_capped():
    rays = seed_rays()
    j = 1  # Cylinder 2
    open_tube = trace(rays, seed_shapes(cylinder2_capped=False))
    assert not np.any(open_tube.hit_obj == j)
    capped = trace(rays, seed_shapes(cylinder2_capped=True))
    sel = capped.hit_obj == j
    assert capped.hit_ray[sel].tolist() == [0, 1]
    assert capped.hit_t[sel].tolist() == [40, 40]
    assert capped.hit_normal[sel].tolist() == [[0, 0, -1], [0, 0, -1]]


def test_the_seed_second_test_is_the_disc_and_its_edge_is_culled():
    cyl = by_name(seed_shapes())["Cylinder 2"]  # centre (35, 55), r = 5
    pixels = [(31, 51), (38, 59), (38, 58.9), (35, 55)]  # outside, on, inside, centre
    rays = make_rays([(x, y, 0) for x, y in pixels], (0, 0, 1))
    assert cull.cull_codes(rays, cyl).tolist() == [cull.DISC, cull.DISC, 0, 0]


def test_a_pixel_on_the_rectangle_edge_is_culled():
    box = by_name(seed_shapes())["Box 2"]  # [30, 35, 50, 55]
    pixels = [(30, 52), (35, 52), (32, 50), (32, 55), (30.000000001, 52)]
    rays = make_rays([(x, y, 0) for x, y in pixels], (0, 0, 1))
    assert cull.cull_codes(rays, box, "exercise").tolist() == [cull.RECT] * 4 + [0]


def test_seed_box_rule_equals_min_max_over_vertices_for_any_box(rng):
    """The seed's a + min(x1, x2, x3) is min over the vertices when edges follow the axes,
    and the tight formula is exact for any orientation."""
    for _ in range(50):
        edges = rng.normal(size=(3, 3)) * rng.uniform(0.1, 10, 3)[:, None]
        box = Box("b", rng.normal(size=3) * 10, edges)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        lo, hi = box.extent(axis, "tight")
        p = box.vertices() @ axis
        assert lo == pytest.approx(p.min(), abs=1e-12) and hi == pytest.approx(p.max(), abs=1e-12)
    aligned = Box("Box 2", (30, 55, 40), [(5, 0, 0), (0, -5, 0), (0, 0, 20)])
    assert aligned.is_axis_aligned()
    ax, ay = 30 + min(5, 0, 0), 55 + min(0, -5, 0)
    assert aligned.extent(X, "exercise") == (ax, 30 + max(5, 0, 0))
    assert aligned.extent(Y, "exercise") == (ay, 55 + max(0, -5, 0))


def test_tight_cylinder_extent_is_the_rims_exact_reach(rng):
    for _ in range(50):
        c1, c2 = rng.normal(size=3) * 20, rng.normal(size=3) * 20
        cyl = Cylinder("c", c1, c2, rng.uniform(0.1, 5))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        # The solid's extent is reached on a rim circle: sample both rims densely.
        k = cyl.axis
        a = np.cross(k, rng.normal(size=3))
        a /= np.linalg.norm(a)
        b = np.cross(k, a)
        phi = np.linspace(0, 2 * np.pi, 20001)
        rim = cyl.radius * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
        pts = np.concatenate([c1 + rim, c2 + rim]) @ axis
        lo, hi = cyl.extent(axis, "tight")
        assert lo == pytest.approx(pts.min(), abs=1e-6) and hi == pytest.approx(pts.max(), abs=1e-6)
        assert lo <= pts.min() + 1e-12 and hi >= pts.max() - 1e-12
        # The seed's end points +- r is looser, never tighter.
        slo, shi = cyl.extent(axis, "exercise")
        assert slo <= lo and shi >= hi


def test_q4_bounding_sphere_test(rng):
    """mu = (C - S).d for unit d; reject when |C - S|^2 - mu^2 >= r^2, or wholly behind."""
    sphere = Sphere("s", (0, 0, 10), 2)
    origin = np.zeros(3)
    # Toward the centre; grazing at exactly r (culled: on the edge); beyond r; behind.
    dirs = [(0, 0, 1), (2, 0, np.sqrt(96)), (3, 0, 10), (0, 0, -1)]
    rays = make_rays(np.tile(origin, (4, 1)), dirs)
    assert not rays.parallel
    codes = cull.cull_codes(rays, sphere)
    assert codes[0] == cull.CANDIDATE
    assert codes[2] == cull.BOUNDING_SPHERE
    assert codes[3] == cull.BEHIND
    # At the tangent the seed's quantity equals r^2 (to rounding): culled or not, the
    # exact intersection does not hit a tangent ray either.
    m = sphere.center - origin
    d = rays.directions[1]
    mu = m @ d
    assert m @ m - mu * mu == pytest.approx(4, rel=1e-14)
    # Random rays: the seed's formula and ours (|C - S - mu d|^2) agree away from ties.
    o = rng.normal(size=(2000, 3)) * 5
    d = rng.normal(size=(2000, 3))
    rays = make_rays(o, d)
    codes = cull.cull_codes(rays, sphere)
    m = sphere.center - rays.origins
    mu = np.einsum("ij,ij->i", m, rays.directions)
    seed_says = np.einsum("ij,ij->i", m, m) - mu**2 >= 4
    clear = np.abs(np.einsum("ij,ij->i", m, m) - mu**2 - 4) > 1e-9
    assert np.array_equal(codes[clear] == cull.BOUNDING_SPHERE, seed_says[clear])
