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
