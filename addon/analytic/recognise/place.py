"""Objects that share a mesh placed, not fitted: a prototype's instances and linked
duplicates under matrices that are similarities (a rotation, a uniform scale, a move) get
the mesh's own fit moved (``Kind.moved``), all the matrices worked at once.

A matrix x -> L x + m whose singular values s1 >= s2 >= s3 are equal to within ``SIMILAR``
(Blender's single-precision matrices are similarities to ~1e-7) keeps the own fit's kind.
A primitive any affine map keeps as it is (a box, a plane, an ellipsoid, elliptic
cylinders, cones and discs) is moved by the matrix itself, exactly. A round one (a
sphere, a circular cylinder, cone or disc: one with a radius) is moved by the nearest
similarity P x = s Q (x - c) + L c + m (Q = U V^T from L = U S V^T, s the mean of S, c
the own mesh's centroid), whose image of the own fit is within (s1 - s3) R of L's (R:
how far the own fit and mesh reach from c): its deviation is the own one scaled by s1
plus that. Normals turn at most 2 (s1 - s3) / s3 radians more (a face's and the
surface's, mapped by either), and the smallest triangle height is s3 times the own.
Anything else (a mirror, a shear, a stretch) is fitted on its own, as before."""

from __future__ import annotations

import numpy as np

from .mesh import Deviation, Recognition

# How far from a similarity a matrix may be, relative to its largest singular value.
SIMILAR = 1e-6


def similar(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For 4x4 matrices (n, 4, 4): which are near a proper similarity (n,), and their
    singular values (n, 3, descending), rotations Q (n, 3, 3) and scales s (n,)."""
    lin = matrices[:, :3, :3]
    finite = np.isfinite(matrices).all(axis=(1, 2))
    lin = np.where(finite[:, None, None], lin, np.eye(3))
    u, sv, vt = np.linalg.svd(lin)
    rotation = u @ vt
    ok = (
        finite
        & (np.linalg.det(lin) > 0)
        & (sv[:, 2] > 0)
        & (sv[:, 0] - sv[:, 2] <= SIMILAR * sv[:, 0])
    )
    return ok, sv, rotation, sv.mean(axis=1)


def placed(own: Recognition, own_v: np.ndarray, matrices: np.ndarray) -> list[Recognition | None]:
    """``own`` (the fit of the mesh ``own_v`` in its own space) under each of ``matrices``
    (n, 4, 4) that is near a similarity; None for the others (to be fitted on their own)."""
    matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    ok, sv, rotation, scale = similar(matrices)
    if own.shape is None or not ok.any():
        return [None] * len(matrices)
    # A round one is in its JSON's round form (a radius): a map that is not exactly a
    # similarity would take it out of that form, and its kind or form out of the fit's.
    exact = not any(key.startswith("radius") for key in own.shape.params())
    lin = matrices[:, :3, :3]
    spread = sv[:, 0] - sv[:, 2]
    if exact:
        moves, gaps = matrices[:, :3, 3], np.zeros(len(matrices))
    else:
        c = own_v.mean(axis=0)
        centre, radius = own.shape.bounding_sphere()
        reach = max(
            float(np.linalg.norm(own_v - c, axis=1).max()),
            float(np.linalg.norm(centre - c)) + radius,
        )
        lin = scale[:, None, None] * rotation
        # Where each matrix takes the centroid, and the similarity's move: P c = M c.
        to = np.einsum("nij,j->ni", matrices[:, :3, :3], c) + matrices[:, :3, 3]
        moves = to - lin @ c
        gaps = spread * reach
    dev, detail = own.deviation, own.detail or {}
    out: list[Recognition | None] = [None] * len(matrices)
    chosen = np.flatnonzero(ok)
    # None: moved out of a kind's range of sizes, to be fitted on its own
    shapes = own.shape.moved_all(lin[chosen], moves[chosen])
    if dev is not None:  # each one's deviation, worked for all at once
        s1, s3 = sv[:, 0], sv[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):  # (s3 = 0: not chosen)
            turn = np.minimum(90.0, dev.normal_deg + np.degrees(2 * spread / s3))
        figures = zip(
            (s1 * dev.surface + gaps).tolist(),
            (s1 * dev.outside + gaps).tolist(),
            turn.tolist(),
            (s3 * dev.altitude).tolist(),
            strict=True,
        )
        deviations = [Deviation.quick(*f) for f in figures]
    axes = None
    if "axis" in detail:  # the poles' axis, mapped
        axes = np.einsum("nij,j->ni", matrices[:, :3, :3], np.asarray(detail["axis"]))
        with np.errstate(divide="ignore", invalid="ignore"):  # (a matrix scaled to 0)
            axes = (axes / np.linalg.norm(axes, axis=1)[:, None]).tolist()
    reason, quick = own.reason, Recognition.quick
    for k, shape in zip(chosen.tolist(), shapes, strict=True):
        if shape is None:
            continue
        more = dict(detail)
        if axes is not None:
            more["axis"] = axes[k]
        out[k] = quick(shape, reason, None if dev is None else deviations[k], more or own.detail)
    return out
