"""Mesh -> primitive: the kinds' fits tried in order on the welded world-space mesh.

Each kind recognises itself (``kinds.<kind>.fit``) by topology and geometry, in world
space, so that the same solid gets the same verdict whatever route built it; ``mesh``
holds the shared topology facts. The first kind that fits is the answer, with its
mesh's deviation from the exact surface; when none does, the reason names each kind's
objection.

A mesh that many objects share (linked duplicates) is recognised once in its own space;
each object then only needs the kinds an affine map takes that kind to (``FAMILIES``),
fitted in its world space, and its deviation is its own mesh's mapped
(``recognise_shared``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .kinds import FAMILIES, FITS, Kind
from .kinds.affine import MappedDeviation, OwnFits
from .mesh import Found, Mesh, NotPrimitive, Unlikely, affine, topology, weld

NAMES = "a sphere, ellipsoid, cylinder, cone, box, plane or disc"
# A linked duplicate whose map stretches some direction this many times more than another
# is recognised on its own: far from a similarity, tolerances and thresholds of the fits
# (relative to the world extent, angles between face normals) could decide otherwise.
LINKED_CONDITION = 1e4


def transform_problem(matrix: np.ndarray) -> tuple[str | None, np.ndarray | None]:
    """Why a 4x4 object matrix cannot place a primitive (or None), and its linear part's
    singular values (None if it is not finite)."""
    if not np.isfinite(matrix).all():
        return "its transform is not finite (NaN or inf)", None
    singular = np.linalg.svd(matrix[:3, :3], compute_uv=False)
    if singular[-1] <= 1e-12 * max(singular[0], 1e-300):
        return "its transform is singular (a zero scale flattens it)", singular
    return None, singular


def recognise_mesh(verts: np.ndarray, tris: np.ndarray, matrix: np.ndarray,
                   cache: dict | None = None) -> Found:  # fmt: skip
    """The primitive these triangles form under ``matrix`` (4x4), or why they form none.

    ``cache`` (a dict kept by the caller for one scene) shares the topology of meshes
    with the same triangles."""
    matrix = np.asarray(matrix, dtype=np.float64)
    problem, _ = transform_problem(matrix)
    if problem:
        return Found(None, problem)
    own, tris = weld(verts, tris)
    mesh = Mesh(affine(matrix, own), tris, topology(tris, len(own), cache), quick=True)
    return recognise_welded(mesh, matrix)


def with_altitude(found: Found, mesh: Mesh) -> Found:
    """``found`` with its mesh's smallest triangle height, which bounds how far float32
    rounding may turn a face's normal (``compare``'s allowance)."""
    if found.deviation is None:
        return found
    return replace(found, deviation=replace(found.deviation, altitude=mesh.altitude))


def recognise_welded(mesh: Mesh, matrix: np.ndarray) -> Found:
    """recognise_mesh on a welded world-space mesh (quick tests allowed)."""
    try:
        mesh.check_basic()
    except NotPrimitive as err:
        return Found(None, f"not {NAMES}: it {err}")
    local = np.linalg.inv(matrix)
    reasons = {}
    for kind in FITS:
        try:
            return with_altitude(kind.fit(mesh, local), mesh)
        except NotPrimitive as err:
            reasons[kind] = err
        except (np.linalg.LinAlgError, ValueError) as err:  # a degenerate fit
            reasons[kind] = f"degenerate ({err})"
    # None fits. A kind its quick tests rejected gets its full fit's reason.
    mesh.quick = False
    for kind, err in reasons.items():
        if isinstance(err, Unlikely):
            try:
                # only if a quick test was wrong: then it is
                return with_altitude(kind.fit(mesh, local), mesh)
            except NotPrimitive as full:
                reasons[kind] = full
            except (np.linalg.LinAlgError, ValueError) as full:
                reasons[kind] = f"degenerate ({full})"
    what = f"{len(mesh.v)} vertices, {len(mesh.t)} triangles"
    why = "; ".join(f"{kind.key.replace('_', ' ')}: {err}" for kind, err in reasons.items())
    return Found(None, f"not {NAMES} ({what}; {why})")


def first_fit(mesh: Mesh, matrix: np.ndarray, kinds: tuple[type[Kind], ...]) -> Found | None:
    """The first of ``kinds`` (in FITS order) the mesh is, or None."""
    local = np.linalg.inv(matrix) if any(k.own_frame for k in kinds) else None
    for kind in kinds:
        try:
            return with_altitude(kind.fit(mesh, local), mesh)
        except (NotPrimitive, np.linalg.LinAlgError, ValueError):
            continue
    return None


def recognise_shared(verts: np.ndarray, tris: np.ndarray, matrices: list[np.ndarray],
                     cache: dict | None = None) -> list[Found]:  # fmt: skip
    """recognise_mesh of one mesh under each matrix (linked duplicates: objects of one
    mesh, each with its own transform), the mesh recognised once.

    The mesh is recognised in its own space; each object is then tried only as the kinds
    an affine map takes that kind to (``FAMILIES``: an ellipsoid of a sphere, an elliptic
    cylinder of a cylinder), fitted in its world space, so that it gets the parameters it
    would get alone (the kinds' conventions, which end is c1, are the world's), and the
    kinds of other families fail for it as they did for its own mesh (they are closed
    under affine maps). What the fits check in the canonical frame is checked once
    (``Mesh.known``), and a deviation is its own mesh's mapped (``MappedDeviation``): the
    grid of ``affine_deviation`` is worked once a kind.
    What the own space does not settle is recognised on its own: a mesh no primitive in
    its own space, a map far from a similarity (``LINKED_CONDITION``) or making a face too
    thin for ``check_basic``, an object none of the family fits."""
    own_v, own_t = weld(verts, tris)
    topo = topology(own_t, len(own_v), cache)
    own = recognise_welded(Mesh(own_v, own_t, topo, quick=True), np.eye(4))
    if own.shape is None:
        return [recognise_mesh(verts, tris, m, cache) for m in matrices]
    family = FAMILIES[type(own.shape)]
    own_mesh = Mesh(own_v, own_t, topo, quick=True)
    fits = OwnFits(own_mesh, own)
    thinnest = float(own_mesh.area2.min()) / own_mesh.size**2  # check_basic's measure
    out = []
    for matrix in matrices:
        matrix = np.asarray(matrix, dtype=np.float64)
        problem, singular = transform_problem(matrix)
        if problem:
            out.append(Found(None, problem))
            continue
        condition = float(singular[0] / singular[-1])
        found = None
        # check_basic passes as it did for its own mesh: the topology is the same, and a
        # face's area over the squared extent shrinks at most 3 kappa^2 times; only the
        # coordinates could overflow.
        if condition <= LINKED_CONDITION and thinnest > 3e-12 * condition**2:
            mesh = Mesh(affine(matrix, own_v), own_t, topo, quick=True)
            if np.isfinite(mesh.v).all():
                mesh.linked = fits
                mesh.mapped = MappedDeviation(matrix, float(singular[0]), condition)
                found = first_fit(mesh, matrix, family)
        out.append(found if found is not None else recognise_mesh(verts, tris, matrix, cache))
    return out
