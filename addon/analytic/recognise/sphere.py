"""Reading a mesh as a sphere: its vertices on one sphere, the mesh one of Blender's two
(``spheres``: UV or ico), convex; its deviation from the centre to the face planes.
"""

from __future__ import annotations

import numpy as np

from ..kinds import Ellipsoid, Sphere
from ..vec import angle_deg, norm_rows, unit_rows
from .base import MeshArrays, Recogniser, transform
from .mesh import COARSEST, ON_SURFACE, Deviation, Mesh, NotPrimitive, Recognition
from .resolution import Resolution
from .spheres import (
    face_planes,
    ico_resolution,
    sphere_levels,
    sphere_structure,
    sphere_triangles,
    uv_sphere,
)


class SphereRecogniser(Recogniser):
    kind = Sphere

    @classmethod
    def fit(cls, mesh: Mesh, local) -> Recognition:
        if mesh.mapped is not None and len(mesh.v) >= 50:
            # A copy of a mesh on an ellipsoid whose image is not round: vertices in every
            # direction on it are 5e-4 of its size from any sphere, five times the fit's
            # tolerance below.
            axes = mesh.mapped.matrix[:3, :3] @ mesh.linked.affine_axes
            spread = np.linalg.svd(axes, compute_uv=False)
            if spread[0] > spread[-1] * (1 + 1e-3):
                raise NotPrimitive("its vertices are not on one sphere")
        c, radius = sphere_fit(mesh.v)
        rho = norm_rows(mesh.v - c)
        if np.abs(rho - radius).max() > ON_SURFACE * radius:
            raise NotPrimitive("its vertices are not on one sphere")
        known = mesh.known(cls)  # a linked duplicate's: its structure is its own mesh's
        detail = dict(known.detail) if known is not None else sphere_structure(mesh, c)
        if known is not None and "axis" in detail:  # its own poles' axis, mapped
            to_world = mesh.mapped.matrix[:3, :3] @ np.asarray(detail["axis"])
            detail["axis"] = [float(x) for x in to_world / np.linalg.norm(to_world)]
        deviation = sphere_deviation(mesh, c, radius)
        return Recognition(Sphere("", c, radius), deviation=deviation, detail=detail)

    @staticmethod
    def mesh(shape, segments=64, rings=None, fill=None) -> MeshArrays:
        verts, faces = uv_sphere(segments, rings or max(3, segments // 2))
        return MeshArrays(
            verts,
            faces,
            transform(np.eye(3) * shape.radius, shape.center),
            {"mesh": "uv_sphere", "segments": segments},
        )

    @staticmethod
    def as_affine(shape) -> Ellipsoid:
        return Ellipsoid(shape.name, shape.center, np.eye(3) * shape.radius)

    # -- mesh resolution
    @staticmethod
    def resolution_levels(shape, detail):
        return sphere_levels(detail)

    @staticmethod
    def resolution_at(shape, level, detail):
        if detail.get("mesh") == "ico_sphere":
            return ico_resolution(level, shape.radius, 1.0)
        return uv_resolution(level, level // 2, shape.radius)

    @staticmethod
    def triangles_now(shape, detail):
        return sphere_triangles(detail)

    @staticmethod
    def resolution_now(shape, detail):
        if detail.get("mesh") == "ico_sphere":
            return ico_resolution(detail["subdivisions"], shape.radius, 1.0)
        if detail.get("mesh") == "uv_sphere":
            return uv_resolution(detail["segments"], detail["rings"], shape.radius)
        return None


def sphere_fit(v: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the least-squares sphere through points (algebraic)."""
    a = np.c_[2 * v, np.ones(len(v))]
    sol = np.linalg.lstsq(a, (v**2).sum(axis=1), rcond=None)[0]
    c = sol[:3]
    return c, float(np.sqrt(max(sol[3] + c @ c, 0.0)))


def sphere_deviation(mesh: Mesh, c: np.ndarray, radius: float) -> Deviation:
    """The mesh's gap to the sphere (centre to face planes), vertex rounding, normal spread."""
    outward, depth = face_planes(mesh, c)
    sagitta = float(np.maximum(radius - depth, 0).max())
    if sagitta > COARSEST * radius:
        raise NotPrimitive("too coarse to stand for a sphere")
    ideal = unit_rows(mesh.v[mesh.t] - c)
    spread = float(angle_deg(outward[:, None, :], ideal).max())
    poke = float(np.maximum(norm_rows(mesh.v - c) - radius, 0).max())
    return Deviation(sagitta, poke, spread)


def uv_nearest_plane(segments: int, rings: int) -> float:
    """The least distance from a unit UV sphere's centre to its faces' planes.

    A face between the rings at polar angles theta +- delta / 2, spanning 2 pi / segments of
    longitude, is an isosceles trapezoid (a triangle at a pole) whose plane lies at
    cos(pi / n) cos(delta / 2) / sqrt(cos^2(pi / n) cos^2 theta + sin^2 theta) from the
    centre: nearest by the equator. Every vertex of the face is on the sphere and in that
    plane, so the face normal turns from the sphere's normal at its vertices by the
    arccos of the same distance."""
    c = np.cos(np.pi / segments)
    delta = np.pi / rings
    theta = (np.arange(rings) + 0.5) * delta
    d = c * np.cos(delta / 2) / np.sqrt((c * np.cos(theta)) ** 2 + np.sin(theta) ** 2)
    return float(d.min())


def uv_resolution(segments: int, rings: int, radius: float) -> Resolution:
    """A UV sphere of ``radius``: its gap r (1 - d) and normal spread arccos d (d the
    nearest face plane's distance, ``uv_nearest_plane``), 2 n (rings - 1) triangles."""
    d = uv_nearest_plane(segments, rings)
    angle = 2 * np.degrees(np.arcsin(np.sqrt(max(1 - d, 0.0) / 2)))  # arccos d, exact near 1
    return Resolution(
        "uv_sphere",
        {"segments": segments, "rings": rings},
        2 * segments * (rings - 1),
        radius * (1 - d),
        float(angle),
    )
