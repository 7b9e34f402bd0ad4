"""Mesh -> primitive: the kinds' fits tried in order on the welded world-space mesh.

Each kind recognises itself (``kinds.<kind>.fit``) by topology and geometry, in world
space, so that the same solid gets the same verdict whatever route built it; ``mesh``
holds the shared topology facts. The first kind that fits is the answer, with its
mesh's deviation from the exact surface; when none does, the reason names each kind's
objection.
"""

from __future__ import annotations

import numpy as np

from .kinds import FITS
from .mesh import Found, Mesh, NotPrimitive, Unlikely, affine, topology, weld

NAMES = "a sphere, ellipsoid, cylinder, cone, box, plane or disc"


def recognise_mesh(verts: np.ndarray, tris: np.ndarray, matrix: np.ndarray,
                   cache: dict | None = None) -> Found:  # fmt: skip
    """The primitive these triangles form under ``matrix`` (4x4), or why they form none.

    ``cache`` (a dict kept by the caller for one scene) shares the topology of meshes
    with the same triangles."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if not np.all(np.isfinite(matrix)):
        return Found(None, "its transform is not finite (NaN or inf)")
    singular = np.linalg.svd(matrix[:3, :3], compute_uv=False)
    if singular[-1] <= 1e-12 * max(singular[0], 1e-300):
        return Found(None, "its transform is singular (a zero scale flattens it)")
    own, tris = weld(verts, tris)
    mesh = Mesh(affine(matrix, own), tris, topology(tris, len(own), cache), quick=True)
    try:
        mesh.check_basic()
    except NotPrimitive as err:
        return Found(None, f"not {NAMES}: it {err}")
    local = np.linalg.inv(matrix)
    reasons = {}
    for kind in FITS:
        try:
            return kind.fit(mesh, local)
        except NotPrimitive as err:
            reasons[kind] = err
        except (np.linalg.LinAlgError, ValueError) as err:  # a degenerate fit
            reasons[kind] = f"degenerate ({err})"
    # None fits. A kind its quick tests rejected gets its full fit's reason.
    mesh.quick = False
    for kind, err in reasons.items():
        if isinstance(err, Unlikely):
            try:
                return kind.fit(mesh, local)  # only if a quick test was wrong: then it is
            except NotPrimitive as full:
                reasons[kind] = full
            except (np.linalg.LinAlgError, ValueError) as full:
                reasons[kind] = f"degenerate ({full})"
    what = f"{len(mesh.v)} vertices, {len(mesh.t)} triangles"
    why = "; ".join(f"{kind.key.replace('_', ' ')}: {err}" for kind, err in reasons.items())
    return Found(None, f"not {NAMES} ({what}; {why})")
