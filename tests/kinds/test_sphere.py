"""The sphere's own cases: tangent rays, the distance far from the origin, and Blender's UV
and ico spheres (and what only lies on a sphere) read back."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.recognition import placed, read, world
from mathutils import Matrix

from addon.analytic.kinds import Sphere
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace

RNG = np.random.default_rng(7)


def test_tangent_rays_do_not_hit():
    sphere = Sphere("s", (0, 0, 0), 1)
    rays = make_rays([(1, -5, 0), (-1, -5, 0.5)], (0, 1, 0))
    assert trace(rays, [sphere]).nearest.tolist() == [-1, -1]


@pytest.mark.parametrize("offset", [1e-3, 1.0, 1e4, 1e8])
def test_far_from_the_origin_the_distance_stays_exact(offset):
    """The closest-approach form keeps the hit exact where b^2 - 4ac would cancel."""
    c = np.array([offset, -offset, offset / 3])
    sphere = Sphere("s", c, 1)
    o = c + np.array([0.6, 0, -10])
    r = trace(make_rays([o], [(0, 0, 1)]), [sphere])
    # Exact: 10 - sqrt(1 - 0.36) = 9.2, to the precision of the origin's own rounding.
    assert r.hit_t[0] == pytest.approx(9.2, abs=4 * np.spacing(offset) + 1e-14)


@pytest.mark.parametrize(
    "kind, res",
    [
        ("uv", (3, 3)),
        ("uv", (8, 5)),
        ("uv", (64, 32)),
        ("uv", (200, 100)),
        ("uv", (512, 256)),  # its first rings lie within the weld tolerance of the poles
        # Fewer segments than six: its poles are the least fanned vertices, not the most.
        ("uv", (3, 12)),
        ("uv", (4, 9)),
        ("uv", (5, 10)),
        ("ico", 1),
        ("ico", 3),
        ("ico", 6),
    ],
)
def test_uv_and_ico_spheres_of_any_resolution(empty_scene, kind, res):
    radius = RNG.uniform(0.2, 5)
    if kind == "uv":
        bpy.ops.mesh.primitive_uv_sphere_add(segments=res[0], ring_count=res[1], radius=radius)
    else:
        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=res, radius=radius)
    s = RNG.uniform(0.2, 4) * RNG.choice([-1, 1])
    obj = placed(bpy.context.object, (s, s, s), RNG)  # mirrored sometimes: still a sphere
    m = world(obj)
    found = read(empty_scene)[obj.name]
    assert found.kind == "sphere", found.reason
    np.testing.assert_allclose(found.shape.center, m[:3, 3], atol=1e-5 * 50)
    # Blender's vertices are off the ideal sphere by up to ~1e-5 for a 1-subdivision ico.
    assert found.shape.radius == pytest.approx(radius * abs(s), rel=2e-5)
    assert 0 < found.deviation.surface < found.shape.radius
    if kind == "uv":
        assert (found.detail["segments"], found.detail["rings"]) == res


def test_solids_on_one_sphere_are_not_spheres(empty_scene):
    """A bevelled cube's 24 vertices lie on one sphere, and so do a cone's base ring and
    apex: neither was built as a sphere."""
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.object.name = "Bevelled"
    bevel = bpy.context.object.modifiers.new("Bevel", "BEVEL")
    bpy.ops.mesh.primitive_cone_add(vertices=32, radius1=1, depth=2, location=(4, 0, 0))
    bpy.context.object.name = "Cone"
    bpy.context.view_layer.update()
    found = read(empty_scene)
    assert bevel.segments == 1  # the default bevel
    assert found["Bevelled"].kind == "unsupported", found["Bevelled"].shape
    assert "neither a UV sphere" in found["Bevelled"].reason
    assert found["Cone"].kind == "cone"  # what it was built as


def test_a_squashed_mesh_stretched_back_is_a_sphere(empty_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.5, segments=32, ring_count=16)
    obj = bpy.context.object
    obj.data.transform(Matrix.Diagonal((1, 1, 0.5, 1)))  # the mesh squashed 2x in z
    obj.scale = (1, 1, 2)  # the object stretched 2x in z: a true sphere in the world
    obj.rotation_euler = (0.3, 0.5, 0.1)
    found = read(empty_scene)[obj.name]
    assert found.kind == "sphere", found.reason
    assert found.shape.radius == pytest.approx(1.5, rel=1e-6)
    assert found.detail["mesh"] == "uv_sphere" and found.detail["segments"] == 32
