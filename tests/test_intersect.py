"""Exact intersection: properties every kind of the seed's keeps, checked independently of
the formulas (``helpers.shapes``' definitions); a kind's own edge cases are in
``kinds/test_<kind>.py``."""

from __future__ import annotations

import numpy as np
from helpers.shapes import inside, outward_normal, random_rotation

from addon.analytic.kinds import Box, Cylinder, Sphere
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace
from addon.analytic.vec import unit_rows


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
