"""Many primitives built at once (a scatter's placed instances, the comparison's offsets)
are the ones the constructor builds one by one, bit for bit, and the ones it refuses
come back as None."""

import numpy as np
import pytest

from addon.analytic.kinds.box import Box
from addon.analytic.kinds.cylinder import Cylinder
from addon.analytic.kinds.sphere import Sphere


def similarities(rng, n: int):
    q = np.linalg.qr(rng.standard_normal((n, 3, 3)))[0]
    q[np.linalg.det(q) < 0, :, 0] *= -1
    return q * rng.uniform(0.01, 100, n)[:, None, None], rng.standard_normal((n, 3)) * 50


def same(a, b) -> None:
    assert type(a) is type(b) and a.name == b.name
    for key, value in a.__dict__.items():
        other = b.__dict__[key]
        if isinstance(value, dict):  # the derived cache
            assert value.keys() == other.keys()
            for k in value:
                x, y = value[k], other[k]
                pairs = zip(x, y, strict=True) if isinstance(x, tuple) else [(x, y)]
                for u, v in pairs:
                    assert np.array_equal(u, v), (key, k)
        else:
            assert np.array_equal(value, other), key


PROTOS = [
    Sphere("s", (1.0, -2.0, 3.0), 0.7),
    Box("b", (1.0, 2.0, 3.0), [[1.0, 0.1, 0.0], [0.2, 2.0, 0.1], [0.0, -0.3, 3.0]]),
    Cylinder("c", (1.0, 2.0, 3.0), (4.0, 5.0, 7.0), 0.5),
    Cylinder("t", (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 0.5, capped=False),
]


@pytest.mark.parametrize("proto", PROTOS, ids=lambda p: p.name)
def test_moved_and_offset_all_are_the_constructors(proto):
    rng = np.random.default_rng(11)
    lin, t = similarities(rng, 300)
    many = proto.moved_all(lin, t)
    for k in range(len(lin)):
        same(proto.moved(lin[k], t[k]), many[k])
    distances = rng.normal(0, 0.05, len(many))
    for shell in (False, True):
        offsets = type(proto).offset_all(many, distances, shell)
        for shape, d, o in zip(many, distances, offsets, strict=True):
            same(shape.offset(float(d), shell), o)


def test_what_the_constructor_refuses_is_none():
    lin = np.stack([np.eye(3), np.eye(3) * 1e-120, np.eye(3) * np.nan, np.eye(3) * 1e99])
    t = np.zeros((4, 3))
    for proto in PROTOS:
        placed = proto.moved_all(lin, t)
        assert placed[0] is not None and placed[1] is None and placed[2] is None
        assert placed[3] is None or np.abs(placed[3].bounding_sphere()[0]).max() <= 1e100
        for k in range(4):
            if placed[k] is None:
                with pytest.raises(ValueError):
                    proto.moved(lin[k], t[k])
            else:
                same(proto.moved(lin[k], t[k]), placed[k])
    flat = Box.many("b", [[0.0, 0.0, 0.0]] * 2, [np.eye(3), [[1, 0, 0], [0, 1, 0], [1, 1, 0]]])
    assert flat[0] is not None and flat[1] is None


def test_surface_parts_of_many_objects_are_each_ones():
    """The comparison's distances and normals, worked a kind at a time: a sphere's are its
    own call's bits; a box's the distances to its faces that its geometry gives; a kind
    without its own (cylinders, capped and open) each object's own call, the parts an
    open tube lacks at distance inf."""
    rng = np.random.default_rng(4)
    spheres = [Sphere(f"s{k}", rng.uniform(-5, 5, 3), rng.uniform(0.1, 2)) for k in range(20)]
    spheres += PROTOS[1:]  # other kinds in the list: not these points'
    which = rng.integers(0, 20, 500)
    points = rng.uniform(-6, 6, (500, 3))
    dist, normals = Sphere.surface_parts_many(spheres, which, points)
    for j in range(20):
        d, n = spheres[j].surface_parts(points[which == j])
        assert d.tobytes() == dist[which == j].tobytes()
        assert n.tobytes() == normals[which == j].tobytes()
    # Axis-aligned boxes [a, a + size]: a point inside is size - s from the face at s.
    boxes = [Box(f"b{k}", rng.uniform(-5, 5, 3), np.diag(rng.uniform(1, 3, 3))) for k in range(8)]
    boxes += PROTOS[2:]
    which = rng.integers(0, 8, 300)
    apex = np.array([b.apex for b in boxes[:8]])[which]
    size = np.array([np.diag(b.edges) for b in boxes[:8]])[which]
    frac = rng.uniform(0.05, 0.95, (300, 3))
    dist, normals = Box.surface_parts_many(boxes, which, apex + frac * size)
    for i in range(3):
        assert np.allclose(dist[:, 2 * i], frac[:, i] * size[:, i], rtol=0, atol=1e-12)
        assert np.allclose(dist[:, 2 * i + 1], (1 - frac[:, i]) * size[:, i], rtol=0, atol=1e-12)
        assert np.allclose(normals[:, 2 * i], -np.eye(3)[i]) and np.allclose(
            normals[:, 2 * i + 1], np.eye(3)[i]
        )
    cans = [PROTOS[2], PROTOS[3]]  # capped, open
    which = np.array([0, 1, 1, 0, 1])
    points = rng.uniform(-1, 3, (5, 3))
    dist, normals = Cylinder.surface_parts_many(cans, which, points)
    for j in (0, 1):
        d, n = cans[j].surface_parts(points[which == j])
        assert np.array_equal(dist[which == j, : d.shape[1]], d)
        assert np.array_equal(normals[which == j, : d.shape[1]], n)
        assert np.all(np.isinf(dist[which == j, d.shape[1] :]))
