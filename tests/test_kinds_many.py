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
    own call's bits; a box's and a cylinder's (capped and open) the distances to their
    faces that their geometry gives, the discs an open tube lacks at distance inf."""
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
    # Cylinders, capped and open, turned and moved: points placed in each one's own frame
    # at a known radius rho and height z are hypot(rho - r, beyond the ends) from the side,
    # hypot(z, beyond the rim) and hypot(z - h, beyond the rim) from the discs.
    cans, frames = [], []
    for k in range(12):
        turn = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        c1, r, h = rng.uniform(-5, 5, 3), rng.uniform(0.2, 2), rng.uniform(0.5, 4)
        cans.append(Cylinder(f"c{k}", c1, c1 + h * turn[:, 2], r, capped=k % 3 != 0))
        frames.append(turn)
    cans += [PROTOS[0], PROTOS[1]]
    which = rng.integers(0, 12, 400)
    rho, z = rng.uniform(0.01, 3, 400), rng.uniform(-2, 6, 400)
    phi = rng.uniform(0, 2 * np.pi, 400)
    own = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
    turns = np.array(frames)[which]
    points = np.array([cans[j].c1 for j in which]) + np.einsum("nij,nj->ni", turns, own)
    dist, normals = Cylinder.surface_parts_many(cans, which, points)
    r = np.array([cans[j].radius for j in which])
    h = np.array([cans[j].height for j in which])
    rim = np.maximum(rho - r, 0)
    expected = np.stack(
        [
            np.hypot(rho - r, np.maximum(np.maximum(-z, z - h), 0)),
            np.hypot(z, rim),
            np.hypot(z - h, rim),
        ],
        axis=1,
    )
    capped = np.array([cans[j].capped for j in which])
    assert np.allclose(dist[capped], expected[capped], rtol=0, atol=1e-12)
    assert np.allclose(dist[~capped, 0], expected[~capped, 0], rtol=0, atol=1e-12)
    assert np.all(np.isinf(dist[~capped, 1:]))
    outward = np.einsum("nij,nj->ni", turns, own * [1, 1, 0]) / rho[:, None]
    assert np.allclose(normals[:, 0], outward, rtol=0, atol=1e-12)
    assert np.allclose(normals[capped, 2], turns[capped, :, 2], rtol=0, atol=1e-15)
    assert np.allclose(normals[capped, 1], -turns[capped, :, 2], rtol=0, atol=1e-15)
    # One cylinder's own call is its rows of the many, its parts alone.
    for j in (0, 1):
        d, n = cans[j].surface_parts(points[which == j])
        assert d.shape[1] == (3 if cans[j].capped else 1)
        assert d.tobytes() == dist[which == j, : d.shape[1]].copy().tobytes()
        assert n.tobytes() == normals[which == j, : d.shape[1]].copy().tobytes()


def test_the_default_many_is_each_objects_own_call():
    """A kind without its own (elliptic cylinders, capped and open): each object's own
    call, the parts an open tube lacks at distance inf."""
    from addon.analytic.kinds.cylinder import EllipticCylinder

    rng = np.random.default_rng(5)
    section = [[1.0, 0, 0], [0, 0.5, 0]]
    cans = [
        EllipticCylinder.from_ends(f"e{k}", (0, 0, k), (0, 0, k + 1), section, k % 2 == 0)
        for k in range(2)
    ]
    which = np.array([0, 1, 1, 0, 1])
    points = rng.uniform(-1, 3, (5, 3))
    dist, normals = EllipticCylinder.surface_parts_many(cans, which, points)
    for j in (0, 1):
        d, n = cans[j].surface_parts(points[which == j])
        assert np.array_equal(dist[which == j, : d.shape[1]], d)
        assert np.array_equal(normals[which == j, : d.shape[1]], n)
        assert np.all(np.isinf(dist[which == j, d.shape[1] :]))
    assert dist.shape[1] > cans[1].surface_parts(points[:1])[0].shape[1]  # padded


def test_quick_records_are_the_ones_their_constructors_make():
    """SceneObject, Recognition and Deviation made quickly (10^6 instances' worth) hold the
    fields their constructors set, every one of them: a field added to the class and not
    to its ``quick`` fails here."""
    from dataclasses import fields

    from addon.analytic.model import SceneObject
    from addon.analytic.recognise.mesh import Deviation, Recognition

    shape = Sphere("Ball", np.array([1.0, 2.0, 3.0]), 0.5)
    dev = Deviation(1e-3, 2e-9, 3.5, 0.25)
    made = [
        (Deviation.quick(1e-3, 2e-9, 3.5, 0.25), dev),
        (
            Recognition.quick(shape, None, dev, {"mesh": "uv_sphere"}),
            Recognition(shape, None, dev, {"mesh": "uv_sphere"}),
        ),
        (
            SceneObject.quick("Ball", shape, None, dev, {"a": 1}, ("a hole",)),
            SceneObject("Ball", shape, None, dev, {"a": 1}, ("a hole",)),
        ),
        (SceneObject.quick("Ball", None, "why", None, None), SceneObject("Ball", None, "why")),
    ]
    for quick, plain in made:
        assert type(quick) is type(plain)
        assert vars(quick) == vars(plain)
        assert set(vars(quick)) == {f.name for f in fields(plain)}
        assert quick == plain
