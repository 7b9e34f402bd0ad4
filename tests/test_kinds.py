"""The contract every kind keeps, numpy only: hits against the definition and the 60-digit
reference, JSON and mesh round trips through the recogniser on plain arrays, shells,
bounds, the tables. A kind's own edge cases are in ``kinds/test_<kind>.py``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.reference import errors
from helpers.shapes import ALL_KINDS, inside, outward_normal, random_shape

from addon.analytic.kinds import KINDS, READERS, Fields, ImageEllipse, kind_class, table_name
from addon.analytic.rays import make_rays
from addon.analytic.recognise import FAMILIES, FITS, RECOGNISERS, mesh_of
from addon.analytic.recognise.meshes import recognise_mesh
from addon.analytic.tracer import trace


def rays_at(rng, shape, n=400):
    c, r = shape.bounding_sphere()
    o = c + rng.normal(size=(n, 3)) * 3 * r
    target = c + rng.normal(size=(n, 3)) * 0.5 * r
    return o, (target - o) * rng.uniform(0.1, 10, (n, 1))  # directions of any length


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_hits_are_on_the_surface_facing_out_and_nothing_is_earlier(rng, kind):
    for _ in range(4):
        shape = random_shape(rng, kind, "s", c=np.zeros(3))
        o, d = rays_at(rng, shape)
        result = trace(make_rays(o, d), [shape])
        hit = result.nearest >= 0
        assert hit.sum() > 40
        k = result.nearest[hit]
        p, n = result.hit_point[k], result.hit_normal[k]
        assert shape.distance(p).max() < 1e-12 * 40
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-15)
        ideal = outward_normal(shape, p)
        cos = np.einsum("ij,ij->i", n, ideal)
        if shape.two_sided:  # a flat face's normal faces the ray
            assert np.all(np.abs(cos) > 1 - 1e-9)
            assert np.all(np.einsum("ij,ij->i", n, result.rays.directions[hit]) < 0)
        else:
            assert np.all(cos > 1 - 1e-6)
        origins, dirs, t = result.rays.origins[hit], result.rays.directions[hit], result.hit_t[k]
        start = inside(shape, origins)
        for f in np.linspace(0.01, 0.99, 25):  # before the hit the ray stays where it started
            assert np.array_equal(inside(shape, origins + (f * t)[:, None] * dirs), start)


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_hits_match_the_60_digit_reference(rng, kind):
    worst = {"distance": 0.0, "normal": 0.0, "mismatch": 0}
    for _ in range(3):
        shape = random_shape(rng, kind, "s")
        o, d = rays_at(rng, shape, 150)
        result = trace(make_rays(o, d), [shape])
        e = errors(result, shape, o, d)
        for key in worst:
            worst[key] = max(worst[key], e[key])
    assert worst["mismatch"] == 0
    assert worst["distance"] < 1e-12 and worst["normal"] < 1e-10, worst


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_json_reads_back_the_same_primitive(rng, kind):
    shape = random_shape(rng, kind, "s")
    obj = {"name": "s", "kind": shape.kind} | json.loads(json.dumps(shape.params()))
    again = READERS[shape.kind].read("s", Fields(obj))
    assert table_name(type(again)) == table_name(type(shape))
    for key, value in shape.params().items():
        np.testing.assert_allclose(again.params()[key], value, rtol=1e-12, atol=1e-12)


def triangles(faces) -> np.ndarray:
    return np.array([(f[0], f[i], f[i + 1]) for f in faces for i in range(1, len(f) - 1)])


@pytest.mark.parametrize("kind", ALL_KINDS)
@pytest.mark.parametrize("fill", [None, "TRIFAN"])
def test_its_mesh_is_recognised_as_itself(rng, kind, fill):
    """The recogniser on plain arrays: a kind's own mesh under its map is that kind, with
    the parameters it was built with."""
    shape = random_shape(rng, kind, "s")
    if fill and kind not in ("cylinder", "elliptic_cylinder", "cone", "disc"):
        pytest.skip("no cap fill")
    if fill and not getattr(shape, "capped", True):
        shape = shape.renamed("s")
    mesh = mesh_of(shape, 48, 24, fill)
    found = recognise_mesh(mesh.verts, triangles(mesh.faces), mesh.matrix)
    assert found.shape is not None, found.reason
    assert found.shape.kind == shape.kind, found.reason
    # The same solid, however parametrised: rays meet both alike (to the mesh's rounding).
    r = shape.bounding_sphere()[1]
    o, d = rays_at(rng, shape)
    rays = make_rays(o, d)
    a, b = trace(rays, [shape]), trace(rays, [found.shape])
    both = (a.nearest >= 0) & (b.nearest >= 0)
    assert both.sum() > 0.9 * (a.nearest >= 0).sum() > 40
    gap = np.abs(a.hit_t[a.nearest[both]] - b.hit_t[b.nearest[both]])
    assert np.median(gap) < 0.1 * found.deviation.surface + 1e-9 * r
    assert 0 <= found.deviation.surface < 0.05 * r


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_shells_hold_the_solid_and_extents_hold_its_surface(rng, kind):
    shape = random_shape(rng, kind, "s")
    c, r = shape.bounding_sphere()
    inner, outer = shape.offset(-0.05 * r, shell=True), shape.offset(0.05 * r, shell=True)
    pts = c + rng.normal(size=(4000, 3)) * r
    if not shape.two_sided:
        assert not np.any(inner.contains(pts) & ~shape.contains(pts))
        assert not np.any(shape.contains(pts) & ~outer.contains(pts))
    # Points on the surface: rays' hits. Every extent and bounding sphere holds them.
    o, d = rays_at(rng, shape, 800)
    result = trace(make_rays(o, d), [shape])
    p = result.hit_point
    for axis in np.eye(3):
        for bounds in ("tight", "exercise"):
            lo, hi = shape.extent(axis, bounds)
            assert np.all((p @ axis >= lo - 1e-9 * r) & (p @ axis <= hi + 1e-9 * r))
    assert np.all(np.linalg.norm(p - c, axis=1) <= r * (1 + 1e-12))
    ellipse = shape.image_outline(
        np.array([1.0, 0, 0]), np.array([0.0, 1, 0]), np.array([0.0, 0, 1]), "tight"
    )
    if isinstance(ellipse, ImageEllipse):  # the projection along z lies inside it
        (cx, cy), q = ellipse.centre, ellipse.q
        dxy = p[:, :2] - [cx, cy]
        assert np.all(np.einsum("ij,jk,ik->i", dxy, q, dxy) <= 1 + 1e-9)


def test_every_kind_is_in_the_table_once_and_unknown_ones_raise():
    assert sorted(KINDS) == sorted(ALL_KINDS)
    assert {cls.kind for cls in KINDS.values()} == set(READERS)
    with pytest.raises(ValueError, match="unknown primitive kind 'torus'"):
        kind_class("torus")
    # Each kind has its recogniser, tried once in FITS order, in its family.
    assert set(RECOGNISERS) == set(KINDS.values())
    assert sorted(map(id, FITS)) == sorted(map(id, RECOGNISERS.values()))
    for cls, family in FAMILIES.items():
        assert RECOGNISERS[cls] in family
        assert list(family) == [rec for rec in FITS if rec in family]
