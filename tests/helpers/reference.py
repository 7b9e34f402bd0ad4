"""A high-precision reference for ray-primitive hits (mpmath, 60 digits; tests and docs only).

Deliberately the textbook formulas (the plain quadratic formula, slabs by division),
evaluated with so many digits that their cancellation no longer matters: an
independent check of the double-precision code, not a copy of it.
"""

from __future__ import annotations

from types import SimpleNamespace

import mpmath as mp
import numpy as np

from addon.analytic.kinds import (
    Box,
    Cone,
    Cylinder,
    Disc,
    Ellipsoid,
    EllipticCylinder,
    Plane,
    Sphere,
)

mp.mp.dps = 60


def _v(x) -> list:
    return [mp.mpf(float(c)) for c in np.asarray(x, dtype=float).reshape(3)]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def _axpy(a, x, y):
    return [a * x[i] + y[i] for i in range(3)]


def _unit(a):
    n = mp.sqrt(_dot(a, a))
    return [c / n for c in a]


def hit(shape, origin, direction):
    """(distance, point, normal) of the first hit with t > 0 (mpf), or None for a miss."""
    o, d = _v(origin), _v(direction)
    d = _unit(d)  # distances then are t
    if isinstance(shape, Sphere):
        f = _sub(o, _v(shape.center))
        r = mp.mpf(float(shape.radius))
        b, k = _dot(f, d), _dot(f, f) - r * r
        disc = b * b - k
        if disc <= 0:
            return None
        roots = sorted([-b - mp.sqrt(disc), -b + mp.sqrt(disc)])
        t = next((x for x in roots if x > 0), None)
        if t is None:
            return None
        p = _axpy(t, d, o)
        return t, p, _unit(_sub(p, _v(shape.center)))
    if isinstance(shape, Cylinder):
        c1, c2 = _v(shape.c1), _v(shape.c2)
        k = _unit(_sub(c2, c1))
        h = mp.sqrt(_dot(_sub(c2, c1), _sub(c2, c1)))
        r = mp.mpf(float(shape.radius))
        f = _sub(o, c1)
        fz, dz = _dot(f, k), _dot(d, k)
        fp, dp = _axpy(-fz, k, f), _axpy(-dz, k, d)
        a, b, q = _dot(dp, dp), _dot(fp, dp), _dot(fp, fp) - r * r
        cands = []
        if a > 0 and b * b - a * q > 0:
            for sgn in (-1, 1):
                t = (-b + sgn * mp.sqrt(b * b - a * q)) / a
                z = fz + t * dz
                if t > 0 and 0 < z < h:
                    p = _axpy(t, d, o)
                    rel = _sub(p, c1)
                    cands.append((t, p, _unit(_axpy(-_dot(rel, k), k, rel))))
        if shape.capped and dz != 0:
            for z_cap, sign in ((mp.mpf(0), -1), (h, 1)):
                t = (z_cap - fz) / dz
                rho = _axpy(t, dp, fp)
                if t > 0 and _dot(rho, rho) < r * r:
                    cands.append((t, _axpy(t, d, o), [sign * c for c in k]))
        return min(cands, key=lambda c: c[0]) if cands else None
    if isinstance(shape, Box):
        e = mp.matrix([_v(row) for row in shape.edges]).T  # columns = edges
        inv = e**-1
        rel = _sub(o, _v(shape.apex))
        s0 = [sum(inv[i, j] * rel[j] for j in range(3)) for i in range(3)]
        ds = [sum(inv[i, j] * d[j] for j in range(3)) for i in range(3)]
        t_near, t_far, near_face, far_face = -mp.inf, mp.inf, None, None
        for i in range(3):
            if ds[i] == 0:
                if not (0 < s0[i] < 1):
                    return None
                continue
            ta, tb = -s0[i] / ds[i], (1 - s0[i]) / ds[i]
            lo, hi = (ta, tb) if ta < tb else (tb, ta)
            if lo > t_near:
                t_near, near_face = lo, (i, -1 if ds[i] > 0 else 1)
            if hi < t_far:
                t_far, far_face = hi, (i, 1 if ds[i] > 0 else -1)
        if not (t_near < t_far) or t_far <= 0:
            return None
        t, (i, sign) = (t_near, near_face) if t_near > 0 else (t_far, far_face)
        grad = [inv[i, j] for j in range(3)]
        return t, _axpy(t, d, o), [sign * c for c in _unit(grad)]
    if isinstance(shape, (Ellipsoid, EllipticCylinder, Cone, Plane, Disc)):
        a = mp.matrix([[mp.mpf(float(shape.axes[i, j])) for j in range(3)] for i in range(3)])
        inv = a**-1
        rel = _sub(o, _v(shape.origin))
        oc = [sum(inv[i, j] * rel[j] for j in range(3)) for i in range(3)]
        dc = [sum(inv[i, j] * d[j] for j in range(3)) for i in range(3)]
        found = _canonical(shape, oc, dc)
        if found is None:
            return None
        t, n = found
        world = [sum(inv[j, i] * n[j] for j in range(3)) for i in range(3)]  # inverse transpose
        return t, _axpy(t, d, o), _unit(world)
    raise TypeError(shape)


def _first(cands):
    cands = [c for c in cands if c[0] > 0]
    return min(cands, key=lambda c: c[0]) if cands else None


def _canonical(shape, o, d):
    """(t, canonical normal) of the first hit with the canonical shape: textbook formulas."""
    if isinstance(shape, Ellipsoid):
        a, b, c = _dot(d, d), 2 * _dot(o, d), _dot(o, o) - 1
        disc = b * b - 4 * a * c
        if disc <= 0:
            return None
        ts = [(-b - mp.sqrt(disc)) / (2 * a), (-b + mp.sqrt(disc)) / (2 * a)]
        return _first([(t, _axpy(t, d, o)) for t in ts])
    if isinstance(shape, (Plane, Disc)):
        if d[2] == 0:
            return None
        t = -o[2] / d[2]
        x, y = o[0] + t * d[0], o[1] + t * d[1]
        inside = (0 < x < 1 and 0 < y < 1) if isinstance(shape, Plane) else x * x + y * y < 1
        if not inside or t <= 0:
            return None
        return t, [0, 0, -1 if d[2] > 0 else 1]  # facing the ray
    capped = shape.capped
    s = mp.mpf(float(shape.ratio)) if isinstance(shape, Cone) else mp.mpf(1)
    g = 1 - s  # the side: x^2 + y^2 = (1 - g z)^2 (g = 0: the unit cylinder)
    a = d[0] ** 2 + d[1] ** 2 - g * g * d[2] ** 2
    b = 2 * (o[0] * d[0] + o[1] * d[1] + g * d[2] * (1 - g * o[2]))
    c = o[0] ** 2 + o[1] ** 2 - (1 - g * o[2]) ** 2
    cands = []
    if a != 0:
        disc = b * b - 4 * a * c
        roots = [(-b - mp.sqrt(disc)) / (2 * a), (-b + mp.sqrt(disc)) / (2 * a)] if disc > 0 else []
        if disc == 0 and isinstance(shape, Cone) and s == 0 and a < 0:  # through the apex
            t = -b / (2 * a)
            if o[2] + t * d[2] == 1:
                cands.append((t, [0, 0, 1]))
    elif b != 0:
        roots = [-c / b]
    else:
        roots = []
    for t in roots:
        p = _axpy(t, d, o)
        if 0 < p[2] < 1:
            cands.append((t, [p[0], p[1], g * (1 - g * p[2])]))
    if capped and d[2] != 0:
        for z, r, sign in ((0, 1, -1), (1, s, 1)):
            t = (z - o[2]) / d[2]
            p = _axpy(t, d, o)
            if r > 0 and p[0] ** 2 + p[1] ** 2 < r * r:
                cands.append((t, [0, 0, sign]))
    return _first(cands)


def errors(result, shape, origins, directions) -> dict:
    """Largest errors of a trace's nearest hits against the reference, per ray set.

    distance and point errors are relative to ``scale`` (the problem's coordinate size:
    the largest of the origin, the object's reach and the distance), the normal error is
    the angle in radians; ``mismatch`` counts rays hit by one and not the other.
    """
    out = {
        "distance": 0.0,
        "point": 0.0,
        "normal": 0.0,
        "unit": 0.0,
        "mismatch": 0,
        "hits": 0,
        "finite": True,
    }
    centre, radius = shape.bounding_sphere()
    for i, (o, d) in enumerate(zip(origins, directions, strict=True)):
        ref = hit(shape, o, d)
        k = result.nearest[i]
        if (ref is None) != (k < 0):
            out["mismatch"] += 1
            continue
        if ref is None:
            continue
        out["hits"] += 1
        t, p, n = result.hit_t[k], result.hit_point[k], result.hit_normal[k]
        out["finite"] &= bool(np.isfinite(t) and np.all(np.isfinite(p)) and np.all(np.isfinite(n)))
        scale = max(float(np.abs(o).max()), float(np.abs(centre).max()) + radius, float(ref[0]))
        out["distance"] = max(out["distance"], float(abs(mp.mpf(float(t)) - ref[0])) / scale)
        dp = max(abs(mp.mpf(float(p[j])) - ref[1][j]) for j in range(3))
        out["point"] = max(out["point"], float(dp) / scale)
        a, b = [mp.mpf(float(c)) for c in n], ref[2]
        cos = _dot(a, b)
        cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        out["normal"] = max(out["normal"], float(mp.atan2(mp.sqrt(_dot(cross, cross)), cos)))
        out["unit"] = max(out["unit"], abs(float(np.linalg.norm(n)) - 1))
    return out


def errors_at(result, shape, rays, idx) -> dict:
    """errors() on the rays ``idx`` of a trace only (sampled pixels of a frame)."""
    view = SimpleNamespace(
        nearest=result.nearest[idx],
        hit_t=result.hit_t,
        hit_point=result.hit_point,
        hit_normal=result.hit_normal,
    )
    return errors(view, shape, rays.origins[idx], rays.given[idx])
