"""The ellipsoid's own cases: its axes are any conjugate semi-diameters, and one of equal
semi-axes is its sphere, on loose rays and on a camera frame (each kind's frame kernels)."""

from __future__ import annotations

import numpy as np
from helpers.cameras import camera
from helpers.shapes import random_affine, random_rotation

from addon.analytic.kinds import Ellipsoid, Sphere
from addon.analytic.rays import grid_rays, make_rays
from addon.analytic.tracer import trace


def rays_into(rng, centre, radius, n=600):
    """Rays from around a ball towards points well inside it: none grazes the surface."""
    o = centre + rng.normal(size=(n, 3)) * 3 * radius
    target = centre + rng.uniform(-0.3, 0.3, (n, 3)) * radius
    return make_rays(o, target - o)


def assert_same_hits(a, b):
    assert np.array_equal(a.nearest >= 0, b.nearest >= 0)
    hit = a.nearest >= 0
    ka, kb = a.nearest[hit], b.nearest[hit]
    np.testing.assert_allclose(a.hit_t[ka], b.hit_t[kb], rtol=1e-12)
    np.testing.assert_allclose(a.hit_normal[ka], b.hit_normal[kb], atol=1e-12)


def test_conjugate_semi_diameters_are_the_same_ellipsoid(rng):
    """The axes A and A Q (Q a rotation: conjugate semi-diameters of the same ellipsoid)
    give the same semi-axes and the same hits, to rounding."""
    for _ in range(4):
        c = rng.uniform(-5, 5, 3)
        a = random_affine(rng)
        one, other = Ellipsoid("a", c, a), Ellipsoid("b", c, a @ random_rotation(rng))
        np.testing.assert_allclose(one.semi_axes(), other.semi_axes(), rtol=1e-12)
        rays = rays_into(rng, c, float(one.semi_axes()[-1]))
        first = trace(rays, [one], complete=True)
        assert (first.nearest >= 0).all()
        assert_same_hits(first, trace(rays, [other], complete=True))


def test_equal_semi_axes_are_its_sphere(rng):
    """A sphere's map (a rotation times its radius) as an ellipsoid: the sphere's hits and
    normals, by the generic kernels and by the frame kernels of both projections."""
    c, r = rng.uniform(-2, 2, 3), 3.0
    sphere, ellipsoid = Sphere("s", c, r), Ellipsoid("e", c, random_rotation(rng) * r)
    rays = rays_into(rng, c, r)
    assert_same_hits(trace(rays, [sphere], complete=True), trace(rays, [ellipsoid], complete=True))
    for ortho in (True, False):
        frame = grid_rays(camera(rng, ortho, width=96, height=54))
        a = trace(frame, [sphere], complete=False)
        assert (a.nearest >= 0).sum() > 200
        b = trace(frame, [ellipsoid], complete=False)
        # The silhouette's pixels may fall either way by rounding: compare where both hit.
        both = (a.nearest >= 0) & (b.nearest >= 0)
        assert both.sum() >= (a.nearest >= 0).sum() - 4
        ka, kb = a.nearest[both], b.nearest[both]
        np.testing.assert_allclose(a.hit_t[ka], b.hit_t[kb], rtol=1e-10)
        np.testing.assert_allclose(a.hit_normal[ka], b.hit_normal[kb], atol=1e-8)
