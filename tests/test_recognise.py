"""The recogniser on Blender's own primitives under any transform, and on what is not one."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from mathutils import Euler, Matrix

from addon.blender.recognise import recognise_scene

RNG = np.random.default_rng(7)


def world(obj) -> np.ndarray:
    bpy.context.view_layer.update()
    return np.array(obj.matrix_world)


def placed(obj, scale):
    obj.location = RNG.uniform(-50, 50, 3).tolist()
    obj.rotation_euler = Euler(RNG.uniform(-np.pi, np.pi, 3).tolist())
    obj.scale = scale
    return obj


def read(scene):
    return {o.name: o for o in recognise_scene(scene, bpy.context.evaluated_depsgraph_get())}


def snapshot() -> dict:
    """Everything of the user's that recognition must leave alone."""
    state = {}
    for obj in bpy.data.objects:
        state[obj.name] = (tuple(map(tuple, obj.matrix_world)), obj.data.name if obj.data else None)
    for mesh in bpy.data.meshes:
        co = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", co)
        state["mesh:" + mesh.name] = co.tobytes()
    state["counts"] = (len(bpy.data.meshes), len(bpy.data.objects), len(bpy.data.collections))
    return state


@pytest.mark.parametrize("fill", ["NGON", "TRIFAN", "NOTHING"])
@pytest.mark.parametrize("segments", [3, 5, 12, 64, 257])
def test_cylinders_of_every_cap_fill_and_vertex_count(empty_scene, fill, segments):
    radius, depth = RNG.uniform(0.2, 3), RNG.uniform(0.5, 6)
    bpy.ops.mesh.primitive_cylinder_add(
        vertices=segments, radius=radius, depth=depth, end_fill_type=fill
    )
    s, sz = RNG.uniform(0.3, 3) * RNG.choice([-1, 1]), RNG.uniform(0.2, 4)
    obj = placed(bpy.context.object, (s, s, sz))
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


@pytest.mark.parametrize(
    "kind, res",
    [
        ("uv", (3, 3)),
        ("uv", (8, 5)),
        ("uv", (64, 32)),
        ("uv", (200, 100)),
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
    obj = placed(bpy.context.object, (s, s, s))  # mirrored sometimes: still a sphere
    m = world(obj)
    found = read(empty_scene)[obj.name]
    assert found.kind == "sphere", found.reason
    np.testing.assert_allclose(found.shape.center, m[:3, 3], atol=1e-5 * 50)
    # Blender's vertices are off the ideal sphere by up to ~1e-5 for a 1-subdivision ico.
    assert found.shape.radius == pytest.approx(radius * abs(s), rel=2e-5)
    assert 0 < found.deviation.surface < found.shape.radius


def test_cubes_under_rotation_nonuniform_scale_and_shear(empty_scene):
    bpy.ops.mesh.primitive_cube_add(size=2)
    plain = placed(bpy.context.object, tuple(RNG.uniform(0.1, 5, 3) * [1, -1, 1]))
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


def test_what_is_not_a_primitive_is_named_with_a_reason(empty_scene):
    bpy.ops.mesh.primitive_monkey_add()
    bpy.ops.mesh.primitive_torus_add()
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.object.name = "Subdivided"
    bpy.context.object.modifiers.new("Smooth", "SUBSURF")
    bpy.ops.mesh.primitive_uv_sphere_add()
    bpy.context.object.name = "Ellipsoid"
    bpy.context.object.scale = (1, 1, 1.01)
    bpy.ops.mesh.primitive_cylinder_add()
    bpy.context.object.name = "Elliptic"
    bpy.context.object.scale = (1, 1.5, 1)
    bpy.ops.object.empty_add()
    parent = bpy.context.object
    parent.scale = (1, 3, 1)
    bpy.ops.mesh.primitive_cylinder_add(rotation=(0.5, 0, 0))
    bpy.context.object.name = "Oblique"
    bpy.context.object.parent = parent
    bpy.ops.curve.primitive_bezier_curve_add()
    bpy.context.object.name = "Curve"
    found = read(empty_scene)
    reasons = {name: o.reason for name, o in found.items() if o.kind == "unsupported"}
    assert set(reasons) == {
        "Suzanne",
        "Torus",
        "Subdivided",
        "Ellipsoid",
        "Elliptic",
        "Oblique",
        "Empty",
        "Curve",
    }
    assert "not a sphere, cylinder or cube" in reasons["Suzanne"]
    assert "Smooth" in reasons["Subdivided"]
    assert "ellipsoid" in reasons["Ellipsoid"]
    assert "ellipse" in reasons["Elliptic"]
    assert "sheared" in reasons["Oblique"] or "ellipse" in reasons["Oblique"]
    assert "only mesh objects" in reasons["Curve"]
    assert "empty" in reasons["Empty"]


def test_a_square_prism_is_a_box_and_hidden_objects_are_skipped(empty_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=4, end_fill_type="NGON")
    prism = bpy.context.object.name
    bpy.ops.mesh.primitive_cube_add(location=(5, 0, 0))
    bpy.context.object.hide_set(True)
    found = read(empty_scene)
    assert found[prism].kind == "box"
    hidden = next(o for name, o in found.items() if name != prism)
    assert hidden.kind == "unsupported" and "hidden" in hidden.reason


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
