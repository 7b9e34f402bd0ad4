"""The box's own cases: rays in a face plane and along an edge, signed zeros, a left-handed
box's normals, and Blender's cubes under any transform (square prisms, a moved vertex)
read back."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.recognition import placed, read, world

from addon.analytic.kinds import Box
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace

RNG = np.random.default_rng(7)


def test_box_face_plane_edge_and_signed_zeros():
    box = Box("b", (0, 0, 0), [(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    o = [(0, 0.5, -1), (1, 0.5, -1), (0, 0, -1), (0.5, 0.5, -1), (0.5, 0.5, -1), (0.5, 0.5, 0.5)]
    d = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0.0, -0.0, 1), (-0.0, 0.0, 1), (0, 0, 1)]
    r = trace(make_rays(o, d), [box])
    # In a face plane, or along an edge: on the edge = no hit. Signed zeros do not matter.
    assert (r.nearest >= 0).tolist() == [False, False, False, True, True, True]
    assert r.hit_t.tolist() == [1.0, 1.0, 0.5]  # the last starts inside and leaves at the top
    assert r.hit_normal.tolist() == [[0, 0, -1], [0, 0, -1], [0, 0, 1]]
    assert not np.isnan(r.hit_point).any()


def test_left_handed_box_normals_point_out():
    box = Box("Box 2", (30, 55, 40), [(5, 0, 0), (0, -5, 0), (0, 0, 20)])
    o = [(32, 52, 30), (32, 52, 70), (20, 52, 50), (40, 52, 50), (32, 40, 50), (32, 70, 50)]
    d = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]
    r = trace(make_rays(o, d), [box])
    expected = [(0, 0, -1), (0, 0, 1), (-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0)]
    assert r.hit_normal.tolist() == [list(map(float, e)) for e in expected]


def test_cubes_under_rotation_nonuniform_scale_and_shear(empty_scene):
    bpy.ops.mesh.primitive_cube_add(size=2)
    plain = placed(bpy.context.object, tuple(RNG.uniform(0.1, 5, 3) * [1, -1, 1]), RNG)
    # A child turned under a non-uniformly scaled parent is sheared: still a parallelepiped.
    bpy.ops.object.empty_add()
    parent = bpy.context.object
    parent.scale = (1, 3, 0.5)
    bpy.ops.mesh.primitive_cube_add(size=2)
    sheared = bpy.context.object
    sheared.parent = parent
    sheared.rotation_euler = (0.3, 0.2, 0.7)
    found = read(empty_scene)
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    for obj in (plain, sheared):
        m = world(obj)
        expected = corners @ m[:3, :3].T + m[:3, 3]
        box = found[obj.name].shape
        assert found[obj.name].kind == "box", found[obj.name].reason
        got = box.vertices()
        # Same 8 corners (in some order).
        d = np.linalg.norm(got[:, None] - expected[None], axis=2)
        assert d.min(axis=1).max() < 1e-5 * 100
        assert sorted(d.argmin(axis=1)) == list(range(8))
    assert found["Empty"].kind == "unsupported"


@pytest.mark.parametrize("fill", ["NGON", "TRIFAN", "NOTHING"])
def test_a_square_prism_is_a_box_whatever_its_cap_fill(empty_scene, fill):
    bpy.ops.mesh.primitive_cylinder_add(vertices=4, end_fill_type=fill, radius=1.5, depth=3)
    obj = placed(bpy.context.object, (1.3, 1.3, 0.7), RNG)
    found = read(empty_scene)[obj.name]
    if fill == "NOTHING":  # an open square tube
        assert found.kind == "cylinder", found.reason
        assert not found.shape.capped and found.detail["segments"] == 4
        assert found.deviation.surface == pytest.approx(1.3 * 1.5 * (1 - np.cos(np.pi / 4)))
        return
    assert found.kind == "box", found.reason
    m = world(obj)
    corners = [
        (1.5 * np.cos(a), 1.5 * np.sin(a), z) for a in np.arange(4) * np.pi / 2 for z in (-1.5, 1.5)
    ]
    expected = np.array(corners) @ m[:3, :3].T + m[:3, 3]
    d = np.linalg.norm(found.shape.vertices()[:, None] - expected[None], axis=2)
    assert d.min(axis=1).max() < 1e-4 and sorted(d.argmin(axis=1)) == list(range(8))


@pytest.mark.parametrize("move", [3e-5, 1e-4])
def test_a_box_with_a_vertex_moved_deviates_by_the_move(empty_scene, tmp_path, move):
    """A cube of size 2 with one corner moved by 1e-4 along x: its box's deviation is the
    move (it was 0, and 1,312 of Blender's hits on the mesh it is failed, a new user's
    trial), and Blender's ray casting agrees with it."""
    from helpers.cli import run_cli
    from helpers.scenes import look_at

    from addon.blender.files import save_copy

    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.object
    corner = next(v for v in obj.data.vertices if tuple(v.co) == (-1.0, -1.0, -1.0))
    corner.co.x += move
    found = read(empty_scene)[obj.name]
    assert found.kind == "box", found.reason
    assert found.deviation.surface == pytest.approx(move, rel=0.02), found.deviation
    look_at(empty_scene, (-5, -6, -3), size=(120, 120))
    path = tmp_path / "moved.blend"
    save_copy(path)
    done = run_cli("validate", path, "--report", tmp_path / "r.json", "--quiet")
    assert done.returncode == 0, done.stderr
