"""The numerical extremes: each case is a test (test_accuracy.py) and a row of docs/ACCURACY.md.

A case is a shape, rays at it, whether the problem is well conditioned (then the goal
is 1e-12 relative to the scene's scale for distance and point) and what to expect.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from addon.analytic.kinds import Box, Cone, Cylinder, Disc, Ellipsoid, Plane, Sphere


@dataclass
class Case:
    name: str
    shape: object
    origins: np.ndarray
    directions: np.ndarray
    conditioned: bool = True  # goal 1e-12 applies
    expect_hits: bool | None = None  # all hit (True), none hit (False), or mixed (None)
    notes: str = ""
    tags: set = field(default_factory=set)


def _disc(rng, n, r):
    """n points in a disc of radius r (the xy-plane)."""
    phi = rng.uniform(0, 2 * np.pi, n)
    rho = r * np.sqrt(rng.uniform(0, 1, n))
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), np.zeros(n)], axis=1)


def cases(n: int = 40, seed: int = 12) -> list[Case]:
    rng = np.random.default_rng(seed)
    out = []
    up = np.array([0.0, 0.0, 1.0])
    for e in (-3, 0, 2, 4, 6, 8):
        s = 10.0**e
        c = s * np.array([1.0, -0.7, 0.3])
        sph = Sphere("sphere", c, 1.0)
        o = c + _disc(rng, n, 0.8) + [0, 0, -10]
        d = up + rng.uniform(-1, 1, size=(n, 3)) * 0.005
        out.append(Case(f"sphere r=1 at offset 1e{e}", sph, o, d, True, True, tags={"offset"}))
    for e in (-6, -3, 0, 3, 6):
        r = 10.0**e
        sph = Sphere("sphere", (r, 2 * r, -r), r)
        o = sph.center + _disc(rng, n, 0.9 * r) + [0, 0, -10 * r]
        out.append(
            Case(
                f"sphere radius 1e{e}",
                sph,
                o,
                np.tile(up, (n, 1)) * 3.7,
                True,
                True,
                tags={"radius"},
            )
        )
    thin = Cylinder("thin", (0, 0, -500), (0, 0, 500), 1e-3, capped=True)
    o = np.c_[rng.uniform(-0.8e-3, 0.8e-3, n), np.full(n, -1.0), rng.uniform(-400, 400, n)]
    out.append(
        Case(
            "cylinder length/radius 1e6, side",
            thin,
            o,
            np.tile([0, 1.0, 0], (n, 1)),
            True,
            True,
            tags={"thin"},
        )
    )
    o = np.c_[_disc(rng, n, 0.9e-3)[:, :2], np.full(n, -600.0)]
    out.append(
        Case(
            "cylinder length/radius 1e6, cap",
            thin,
            o,
            np.tile(up, (n, 1)),
            True,
            True,
            tags={"thin"},
        )
    )
    flat = Box("flat", (0, 0, 0), [(1, 0, 0), (0, 1, 0), (0, 0, 1e-9)])
    o = np.c_[rng.uniform(0.05, 0.95, (n, 2)), np.full(n, -1.0)]
    out.append(
        Case(
            "flat box (1 x 1 x 1e-9), through",
            flat,
            o,
            np.tile(up, (n, 1)),
            True,
            True,
            tags={"flat"},
        )
    )
    o = np.c_[np.full(n, -1.0), rng.uniform(0.05, 0.95, n), rng.uniform(0.1e-9, 0.9e-9, n)]
    out.append(
        Case(
            "flat box (1 x 1 x 1e-9), edge on",
            flat,
            o,
            np.tile([1.0, 0, 0], (n, 1)),
            True,
            True,
            tags={"flat"},
        )
    )
    unit = Sphere("unit", (0, 0, 0), 1.0)
    for sign, label in ((-1, "inside"), (1, "outside")):
        approach = 1 + sign * 1e-12
        phi = rng.uniform(0, 2 * np.pi, n)
        o = np.stack([approach * np.cos(phi), approach * np.sin(phi), np.full(n, -5.0)], axis=1)
        out.append(
            Case(
                f"tangent rays, closest approach r(1 {'-' if sign < 0 else '+'} 1e-12)",
                unit,
                o,
                np.tile(up, (n, 1)),
                False,
                sign < 0,
                notes="ill conditioned: the hit moves by sqrt(2e-12) r per unit of "
                "closest-approach error",
                tags={"tangent", label},
            )
        )
    cube = Box("cube", (0, 0, 0), np.eye(3))
    face = np.c_[np.zeros(n), rng.uniform(0.1, 0.9, n), np.full(n, -1.0)]
    out.append(
        Case(
            "rays in a face plane", cube, face, np.tile(up, (n, 1)), True, False, tags={"boundary"}
        )
    )
    edge = (
        np.tile([0.0, 0.0, -1.0], (n, 1)) + np.c_[np.zeros(n), np.zeros(n), -rng.uniform(0, 5, n)]
    )
    out.append(
        Case("rays along an edge", cube, edge, np.tile(up, (n, 1)), True, False, tags={"boundary"})
    )
    corner = -rng.uniform(0.5, 3, (n, 1)) * np.ones((n, 3))
    out.append(
        Case(
            "rays through a corner (the diagonal's end)",
            cube,
            corner + [1, 1, 1],
            np.tile([1.0, 1, 1], (n, 1)),
            True,
            True,
            notes="the diagonal enters at one corner and leaves at the other: it passes "
            "through the inside, so it hits",
            tags={"boundary"},
        )
    )
    touching = np.c_[np.full(n, -1.0), np.full(n, 1.0), rng.uniform(0.1, 0.9, n)]
    out.append(
        Case(
            "rays touching only an edge",
            cube,
            touching,
            np.tile([1.0, -1.0, 0.0], (n, 1)),
            True,
            False,
            tags={"boundary"},
        )
    )
    tube = Cylinder("tube", (0, 0, 0), (0, 0, 4), 1.0, capped=False)
    solid = Cylinder("solid", (0, 0, 0), (0, 0, 4), 1.0, capped=True)
    inside = np.c_[_disc(rng, n, 0.9)[:, :2], np.full(n, -1.0)]
    outside = np.c_[2 + _disc(rng, n, 0.5)[:, :2], np.full(n, -1.0)]
    out.append(
        Case(
            "parallel to the axis, inside an open tube",
            tube,
            inside,
            np.tile(up, (n, 1)),
            True,
            False,
            tags={"axis"},
        )
    )
    out.append(
        Case(
            "parallel to the axis, inside a capped cylinder",
            solid,
            inside,
            np.tile(up, (n, 1)),
            True,
            True,
            tags={"axis"},
        )
    )
    out.append(
        Case(
            "parallel to the axis, outside",
            solid,
            outside,
            np.tile(up, (n, 1)),
            True,
            False,
            tags={"axis"},
        )
    )
    for shape in (unit, solid, cube):
        o = shape.bounding_sphere()[0] + rng.uniform(-0.2, 0.2, (n, 3))
        out.append(
            Case(
                f"origins inside a {shape.kind}",
                shape,
                o,
                rng.normal(size=(n, 3)),
                True,
                True,
                tags={"inside"},
            )
        )
    signed = np.array([[0.0, 0.0, 1.0], [-0.0, 0.0, 1.0], [0.0, -0.0, 1.0], [-0.0, -0.0, 1.0]])
    o = np.tile([0.5, 0.5, -2.0], (4, 1))
    out.append(
        Case("directions with +-0 components", cube, o, signed, True, True, tags={"direction"})
    )
    tiny = np.c_[rng.uniform(-1, 1, (n, 2)) * 0.05e-300, np.full(n, 1e-300)]
    o = np.c_[rng.uniform(0.2, 0.8, (n, 2)), np.full(n, -3.0)]
    out.append(
        Case("directions with components of 1e-300", cube, o, tiny, True, True, tags={"direction"})
    )
    lengths = 10.0 ** rng.uniform(-300, 300, n)
    out.append(
        Case(
            "directions of any length (1e-300 ... 1e300)",
            unit,
            _disc(rng, n, 0.9) + [0, 0, -4],
            np.tile(up, (n, 1)) * lengths[:, None],
            True,
            True,
            tags={"direction"},
        )
    )
    # The kinds under affine maps, at their extremes.
    thin = Ellipsoid("thin ellipsoid", (0.3, -0.2, 0.1), np.diag([1.0, 1.0, 1e-6]))
    o = thin.center + _disc(rng, n, 0.9) + [0, 0, -3]
    out.append(
        Case(
            "ellipsoid 1 : 1e6, through its flat side",
            thin,
            o,
            np.tile(up, (n, 1)),
            True,
            True,
            tags={"thin"},
        )
    )
    o = thin.center + np.c_[np.full(n, -3.0), rng.uniform(-0.9, 0.9, n), np.zeros(n)]
    out.append(
        Case(
            "ellipsoid 1 : 1e6, edge on",
            thin,
            o,
            np.tile([1.0, 0, 0], (n, 1)),
            True,
            True,
            tags={"thin"},
        )
    )
    almost = Cone.right("almost a cylinder", (0, 0, 0), (0, 0, 2), 1.0, 1.0 - 1e-6)
    o = np.c_[np.full(n, -3.0), rng.uniform(-0.9, 0.9, n), rng.uniform(0.1, 1.9, n)]
    out.append(
        Case(
            "cone of ratio 1 - 1e-6 (apex 1e6 away), side",
            almost,
            o,
            np.tile([1.0, 0, 0], (n, 1)),
            True,
            True,
            tags={"cone"},
        )
    )
    needle = Cone.right("needle", (0, 0, 0), (0, 0, 1), 1e-6, 0.0)
    o = np.c_[np.full(n, -1.0), rng.uniform(-0.5e-6, 0.5e-6, n), rng.uniform(0.05, 0.45, n)]
    out.append(
        Case(
            "cone of radius 1e-6 and height 1 (a needle), side",
            needle,
            o,
            np.tile([1.0, 0, 0], (n, 1)),
            True,
            True,
            tags={"cone"},
        )
    )
    pointed = Cone.right("pointed", (0, 0, 0), (0, 0, 2), 1.0, 0.0)
    o = np.c_[np.zeros((n, 2)), rng.uniform(2.5, 10, n)]
    out.append(
        Case(
            "rays through the apex, along the axis",
            pointed,
            o,
            np.tile(-up, (n, 1)),
            True,
            True,
            notes="the line inside the cone crosses it at the apex: hit there, normal "
            "along the axis",
            tags={"apex"},
        )
    )
    plane = Plane.spanned("plane", (-5, -5, 0), (10, 0, 0), (0, 10, 0))
    for e in (-2, -5, -8):
        o = np.c_[np.full(n, -4.0), rng.uniform(-4, 4, n), np.full(n, 10.0**e)]
        d = np.tile([1.0, 0, -(10.0**e) / 8], (n, 1))  # meets the plane 8 units along
        out.append(Case(f"grazing a plane at 1e{e} rad", plane, o, d, True, True, tags={"grazing"}))
    disc = Disc.spanned("disc", (1e6, -2e6, 3e5), (1.0, 0, 0), (0, 2.0, 0))
    o = disc.center + _disc(rng, n, 0.9) * [1, 2, 0] + [0, 0, -7]
    out.append(
        Case(
            "elliptic disc at offset 1e6",
            disc,
            o,
            np.tile(up, (n, 1)) + [0.01, 0, 0],
            True,
            True,
            tags={"offset"},
        )
    )
    return out
