"""The plane's own cases: hits from either side, the normal facing the ray; none in its
plane or on an edge."""

from __future__ import annotations

from addon.analytic.kinds import Plane
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace


def test_edge_rules_and_normals_facing_the_ray():
    plane = Plane.spanned("p", (0, 0, 0), (2, 0, 0), (0, 1, 0))
    o = [(1, 0.5, -1), (1, 0.5, 1), (1, 0.5, 0), (2, 0.5, -1), (1, 0, -1), (0.5, 0.2, -1)]
    d = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0, 0, 1), (0, 0, 1), (0.3, 0, 1)]
    r = trace(make_rays(o, d), [plane])
    # From below and above: hits, the normal facing the ray; in the plane and on an edge: none.
    assert (r.nearest >= 0).tolist() == [True, True, False, False, False, True]
    assert r.hit_normal[r.nearest[:2]].tolist() == [[0, 0, -1], [0, 0, 1]]
