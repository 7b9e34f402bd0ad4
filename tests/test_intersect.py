"""Exact intersection: properties checked independently of the formulas, and the edge cases."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.shapes import random_rotation

from addon.analytic.kinds import Box, Cylinder, Sphere
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace
from addon.analytic.vec import unit_rows


def inside(shape, p: np.ndarray) -> np.ndarray:
    """Strictly inside the solid, by the definition of each shape (not the hit formulas)."""
    if isinstance(shape, Sphere):
        return np.linalg.norm(p - shape.center, axis=1) < shape.radius
    if isinstance(shape, Cylinder):
        z = (p - shape.c1) @ shape.axis
        radial = (p - shape.c1) - z[:, None] * shape.axis
        return (z > 0) & (z < shape.height) & (np.linalg.norm(radial, axis=1) < shape.radius)
    s = np.linalg.solve(shape.edges.T, (p - shape.apex).T).T
    return np.all((s > 0) & (s < 1), axis=1)


def outward_normal(shape, p: np.ndarray) -> np.ndarray:
    """The gradient direction of the shape's implicit function at surface points."""
    if isinstance(shape, Sphere):
        return unit_rows(p - shape.center)
    if isinstance(shape, Cylinder):
        z = (p - shape.c1) @ shape.axis
        radial = (p - shape.c1) - z[:, None] * shape.axis
        rho = np.linalg.norm(radial, axis=1)
        side = np.abs(rho - shape.radius) < np.minimum(np.abs(z), np.abs(z - shape.height))
        cap = np.where((z < shape.height / 2)[:, None], -shape.axis, shape.axis)
        return np.where(side[:, None], unit_rows(radial), cap)
    grad = np.linalg.inv(shape.edges.T)
    s = (p - shape.apex) @ grad.T
    dist = (
        np.concatenate([np.abs(s), np.abs(1 - s)], axis=1)
        / np.linalg.norm(grad, axis=1)[[0, 1, 2, 0, 1, 2]]
    )
    face = np.argmin(dist, axis=1)
    sign = np.where(face < 3, -1.0, 1.0)
    return sign[:, None] * unit_rows(grad[face % 3])


def random_shapes(rng, n=12):
    shapes = []
    for i in range(n):
        c = rng.uniform(-6, 6, 3)
        kind = i % 4
        if kind == 0:
            shapes.append(Sphere(f"s{i}", c, rng.uniform(0.3, 2.5)))
        elif kind in (1, 2):
            axis = rng.normal(size=3)
            half = rng.uniform(0.3, 3) * axis / np.linalg.norm(axis)
            shapes.append(Cylinder(f"c{i}", c - half, c + half, rng.uniform(0.2, 2), kind == 1))
        else:
            edges = random_rotation(rng) * rng.uniform(0.3, 4, 3)
            if rng.random() < 0.5:  # sheared, and sometimes left-handed
                edges = edges + rng.normal(size=(3, 3)) * 0.4
                edges[0] *= -1
            shapes.append(Box(f"b{i}", c, edges))
    return shapes


def test_hits_lie_on_the_surface_with_outward_unit_normals_and_nothing_earlier(rng):
    shapes = random_shapes(rng)
    o = rng.uniform(-12, 12, (3000, 3))
    target = rng.uniform(-6, 6, (3000, 3))
    d = (target - o) * rng.uniform(0.01, 100, (3000, 1))  # any length
    result = trace(make_rays(o, d), shapes)
    assert len(result.hit_t) > 1000
    fractions = np.linspace(0.001, 0.999, 64)
    for j, shape in enumerate(shapes):
        sel = result.hit_obj == j
        p, n, t = result.hit_point[sel], result.hit_normal[sel], result.hit_t[sel]
        assert np.all(t > 0)
        assert shape.distance(p).max() < 1e-12 * 20
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-15)
        assert np.all(np.einsum("ij,ij->i", n, outward_normal(shape, p)) > 1 - 1e-9)
        # The point is where the ray is: t is the distance along the unit direction.
        r = result.hit_ray[sel]
        on_ray = result.rays.origins[r] + t[:, None] * result.rays.directions[r]
        assert np.abs(on_ray - p).max() < 1e-12 * 40
        # Before the hit the ray stays on the side of the surface it started on.
        start_inside = inside(shape, result.rays.origins[r])
        for f in fractions:
            q = result.rays.origins[r] + (f * t)[:, None] * result.rays.directions[r]
            if shape.kind == "cylinder" and not shape.capped:
                continue  # a tube has no inside to stay in
            assert np.array_equal(inside(shape, q), start_inside)


def test_rays_through_an_interior_point_always_hit_and_misses_never_enter(rng):
    shapes = random_shapes(rng)
    for shape in shapes:
        if isinstance(shape, Cylinder) and not shape.capped:
            continue
        # Interior points: the centre of the bounding sphere is inside every convex shape here.
        centre, radius = shape.bounding_sphere()
        o = centre + unit_rows(rng.normal(size=(500, 3))) * radius * rng.uniform(1.01, 5, (500, 1))
        through = centre + (rng.uniform(-0.2, 0.2, (500, 3)) * radius)
        keep = inside(shape, through)
        result = trace(make_rays(o[keep], through[keep] - o[keep]), [shape])
        assert np.all(result.nearest >= 0)
        # Random rays the exact test misses never pass through an inside sample.
        d = rng.normal(size=(500, 3))
        miss = trace(make_rays(o, d), [shape])
        idle = np.flatnonzero(miss.nearest < 0)
        steps = np.linspace(0, 12 * radius, 4000)
        for i in idle[:100]:
            q = o[i] + steps[:, None] * miss.rays.directions[i]
            assert not inside(shape, q).any()


def test_nearest_is_the_minimum_over_objects(rng):
    shapes = random_shapes(rng)
    o = rng.uniform(-12, 12, (2000, 3))
    d = rng.normal(size=(2000, 3))
    both = trace(make_rays(o, d), shapes)
    for i in range(len(o)):
        singles = [trace(make_rays(o[i : i + 1], d[i : i + 1]), [s]) for s in shapes[:4]]
        if i > 40:
            break
        ts = [s.hit_t[0] for s in singles if len(s.hit_t)]
        mine = [both.hit_t[k] for k in range(*both.hits_of(i).indices(len(both.hit_t)))]
        mine_first4 = [
            both.hit_t[k]
            for k in range(*both.hits_of(i).indices(len(both.hit_t)))
            if both.hit_obj[k] < 4
        ]
        assert sorted(ts) == sorted(mine_first4)
        if mine:
            assert both.hit_t[both.nearest[i]] == min(mine)
        else:
            assert both.nearest[i] == -1


def test_scaling_the_direction_changes_nothing(rng):
    shapes = random_shapes(rng)
    o = rng.uniform(-12, 12, (1000, 3))
    d = rng.normal(size=(1000, 3))
    a = trace(make_rays(o, d), shapes)
    for scale in (1e-300, 1e-8, 3.7, 1e300):
        b = trace(make_rays(o, d * scale), shapes)
        assert np.array_equal(a.hit_obj, b.hit_obj) and np.array_equal(a.hit_ray, b.hit_ray)
        np.testing.assert_allclose(a.hit_t, b.hit_t, rtol=1e-13)
        np.testing.assert_allclose(a.hit_normal, b.hit_normal, atol=1e-13)


def test_rays_parallel_to_a_cylinder_axis():
    tube = Cylinder("t", (0, 0, 0), (0, 0, 4), 1, capped=False)
    solid = Cylinder("c", (0, 0, 0), (0, 0, 4), 1, capped=True)
    o = [(0.5, 0, -1), (2, 0, -1), (0.5, 0, 2), (1, 0, -1), (0.5, 0, 5)]
    d = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, -1)]
    rays = make_rays(o, d)
    assert trace(rays, [tube]).nearest.tolist() == [-1] * 5  # never meets the side
    r = trace(rays, [solid])
    hit = r.nearest >= 0
    assert hit.tolist() == [True, False, True, False, True]  # inside / outside / rim
    assert r.hit_t.tolist() == [1.0, 2.0, 1.0]
    assert r.hit_normal.tolist() == [[0, 0, -1], [0, 0, 1], [0, 0, 1]]


def test_box_face_plane_edge_and_signed_zeros():
    box = Box("b", (0, 0, 0), [(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    o = [(0, 0.5, -1), (1, 0.5, -1), (0, 0, -1), (0.5, 0.5, -1), (0.5, 0.5, -1), (0.5, 0.5, 0.5)]
    d = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0.0, -0.0, 1), (-0.0, 0.0, 1), (0, 0, 1)]
    r = trace(make_rays(o, d), [box])
    # In a face plane, or along an edge: on the edge = no hit. Signed zeros do not matter.
    assert (r.nearest >= 0).tolist() == [False, False, False, True, True, True]
    assert r.hit_t.tolist() == [1.0, 1.0, 0.5]  # the last starts inside and leaves at the top
    assert r.hit_normal.tolist() == [[0, 0, -1], [0, 0, -1], [0, 0, 1]]
    assert not np.isnan(r.hit_point).any()


def test_left_handed_box_normals_point_out():
    box = Box("Box 2", (30, 55, 40), [(5, 0, 0), (0, -5, 0), (0, 0, 20)])
    o = [(32, 52, 30), (32, 52, 70), (20, 52, 50), (40, 52, 50), (32, 40, 50), (32, 70, 50)]
    d = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]
    r = trace(make_rays(o, d), [box])
    expected = [(0, 0, -1), (0, 0, 1), (-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0)]
    assert r.hit_normal.tolist() == [list(map(float, e)) for e in expected]


def test_tangent_rays_do_not_hit():
    sphere = Sphere("s", (0, 0, 0), 1)
    tube = Cylinder("c", (0, 0, -1), (0, 0, 1), 1, capped=False)
    rays = make_rays([(1, -5, 0), (-1, -5, 0.5)], (0, 1, 0))
    assert trace(rays, [sphere]).nearest.tolist() == [-1, -1]
    assert trace(rays, [tube]).nearest.tolist() == [-1, -1]


@pytest.mark.parametrize("offset", [1e-3, 1.0, 1e4, 1e8])
def test_far_from_the_origin_the_distance_stays_exact(offset):
    """The closest-approach form keeps the hit exact where b^2 - 4ac would cancel."""
    c = np.array([offset, -offset, offset / 3])
    sphere = Sphere("s", c, 1)
    o = c + np.array([0.6, 0, -10])
    r = trace(make_rays([o], [(0, 0, 1)]), [sphere])
    # Exact: 10 - sqrt(1 - 0.36) = 9.2, to the precision of the origin's own rounding.
    assert r.hit_t[0] == pytest.approx(9.2, abs=4 * np.spacing(offset) + 1e-14)
