"""The disc's own cases: no hit on its rim or in its plane."""

from __future__ import annotations

from addon.analytic.kinds import Disc
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace


def test_no_hit_on_the_rim_or_in_the_plane():
    disc = Disc.spanned("d", (0, 0, 0), (1, 0, 0), (0, 1, 0))
    r = trace(
        make_rays([(0.3, 0.4, -1), (1, 0, -1), (0.5, 0.5, 0)], [(0, 0, 1)] * 2 + [(1, 0, 0)]),
        [disc],
    )
    assert (r.nearest >= 0).tolist() == [True, False, False]  # on the rim and in the plane: none
