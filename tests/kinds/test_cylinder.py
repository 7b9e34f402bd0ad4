"""The cylinder's own cases: rays along its axis and tangent to it, and Blender's cylinders
of every cap fill and vertex count read back (open tubes of few sides, a mesh moved off
its origin, and a bevelled box that is none)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.recognition import placed, read, snapshot, world
from mathutils import Euler, Matrix

from addon.analytic.kinds import Cylinder
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace

RNG = np.random.default_rng(7)


def test_rays_parallel_to_a_cylinder_axis():
    tube = Cylinder("t", (0, 0, 0), (0, 0, 4), 1, capped=False)
    solid = Cylinder("c", (0, 0, 0), (0, 0, 4), 1, capped=True)
    o = [(0.5, 0, -1), (2, 0, -1), (0.5, 0, 2), (1, 0, -1), (0.5, 0, 5)]
    d = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, -1)]
    rays = make_rays(o, d)
    assert trace(rays, [tube]).nearest.tolist() == [-1] * 5  # never meets the side
    r = trace(rays, [solid])
    hit = r.nearest >= 0
    assert hit.tolist() == [True, False, True, False, True]  # inside / outside / rim
    assert r.hit_t.tolist() == [1.0, 2.0, 1.0]
    assert r.hit_normal.tolist() == [[0, 0, -1], [0, 0, 1], [0, 0, 1]]


def test_tangent_rays_do_not_hit():
    tube = Cylinder("c", (0, 0, -1), (0, 0, 1), 1, capped=False)
    rays = make_rays([(1, -5, 0), (-1, -5, 0.5)], (0, 1, 0))
    assert trace(rays, [tube]).nearest.tolist() == [-1, -1]


@pytest.mark.parametrize("fill", ["NGON", "TRIFAN", "NOTHING"])
@pytest.mark.parametrize("segments", [3, 5, 12, 64, 257])
def test_cylinders_of_every_cap_fill_and_vertex_count(empty_scene, fill, segments):
    radius, depth = RNG.uniform(0.2, 3), RNG.uniform(0.5, 6)
    bpy.ops.mesh.primitive_cylinder_add(
        vertices=segments, radius=radius, depth=depth, end_fill_type=fill
    )
    s, sz = RNG.uniform(0.3, 3) * RNG.choice([-1, 1]), RNG.uniform(0.2, 4)
    obj = placed(bpy.context.object, (s, s, sz), RNG)
    m = world(obj)
    before = snapshot()
    found = read(empty_scene)[obj.name]
    assert snapshot() == before
    if segments == 4 and fill == "NGON":
        pytest.skip("a square prism is a box")
    assert found.kind == "cylinder", found.reason
    cyl = found.shape
    assert cyl.capped == (fill != "NOTHING")
    assert found.detail == {"mesh": "cylinder", "segments": segments, "fill": fill}
    ends = [m[:3, :3] @ [0, 0, z] + m[:3, 3] for z in (-depth / 2, depth / 2)]
    got = sorted([cyl.c1.tolist(), cyl.c2.tolist()])
    np.testing.assert_allclose(got, sorted(e.tolist() for e in ends), rtol=0, atol=1e-5 * 60)
    assert cyl.radius == pytest.approx(radius * abs(s), rel=2e-6)
    # The deviation is the sagitta of the ring polygon.
    assert found.deviation.surface == pytest.approx(
        radius * abs(s) * (1 - np.cos(np.pi / segments)), rel=1e-4, abs=1e-6
    )
    assert found.deviation.normal_deg == pytest.approx(180 / segments, abs=1e-3)


def test_applied_rotation_and_a_mesh_not_centred_on_its_origin(empty_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=40, radius=2, depth=3)
    obj = bpy.context.object
    turn = Matrix.Translation((3, -1, 2)) @ Euler((0.4, 1.1, -0.3)).to_matrix().to_4x4()
    obj.data.transform(turn)  # as if the user applied rotation and moved the mesh
    found = read(empty_scene)[obj.name]
    assert found.kind == "cylinder"
    m = np.array(turn)
    ends = sorted((m[:3, :3] @ [0, 0, z] + m[:3, 3]).tolist() for z in (-1.5, 1.5))
    np.testing.assert_allclose(
        sorted([found.shape.c1.tolist(), found.shape.c2.tolist()]), ends, atol=1e-5
    )
    assert found.shape.radius == pytest.approx(2, rel=1e-6)


@pytest.mark.parametrize("segments", [3, 4, 5, 8])
def test_open_tubes_of_few_sides_are_all_cylinders(empty_scene, segments):
    bpy.ops.mesh.primitive_cylinder_add(vertices=segments, end_fill_type="NOTHING")
    obj = placed(bpy.context.object, (2, 2, 1), RNG)
    found = read(empty_scene)[obj.name]
    assert found.kind == "cylinder" and not found.shape.capped, found.reason
    assert found.shape.radius == pytest.approx(2, rel=1e-6)


def test_a_box_with_one_edge_bevelled_is_no_cylinder(empty_scene):
    """A cube with one edge bevelled by hand (one segment) is a pentagonal prism, whose
    five rim corners lie on some ellipse (any five points do) but are no affine image of a
    regular pentagon: not an elliptic cylinder of 5 segments, which passed with a
    deviation of 0.44 where the render lacked 7,590 of its pixels (a new user's trial)."""
    import bmesh

    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.object
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    edge = next(e for e in bm.edges if all(v.co.x < 0 and v.co.z < 0 for v in e.verts))
    bmesh.ops.bevel(bm, geom=[edge], offset=0.2, segments=1, affect="EDGES", profile=0.5)
    bm.to_mesh(obj.data)
    bm.free()
    found = read(empty_scene)[obj.name]
    assert found.kind == "unsupported", (found.kind, found.detail)
