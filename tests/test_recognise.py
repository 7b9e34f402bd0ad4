"""The recogniser on Blender's own primitives under any transform, and on what is not one:
what holds for every kind (modifiers that move nothing, Geometry Nodes primitives, the
elliptic and oblique fits); a kind's own cases are in ``kinds/test_<kind>.py``."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from helpers.recognition import placed, read
from mathutils import Euler, Matrix

from addon.blender.recognise import recognise_scene

RNG = np.random.default_rng(7)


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
    assert set(reasons) == {"Suzanne", "Torus", "Subdivided", "Empty", "Curve"}
    assert "not a sphere, ellipsoid, cylinder, cone, box, plane or disc" in reasons["Suzanne"]
    assert "Smooth" in reasons["Subdivided"]
    assert "only mesh objects" in reasons["Curve"]
    assert "empty" in reasons["Empty"]
    # Uneven scales and shears make ellipsoids and elliptic or oblique cylinders.
    assert found["Ellipsoid"].kind == "ellipsoid"
    assert found["Elliptic"].kind == found["Oblique"].kind == "cylinder"
    assert "section" in found["Elliptic"].shape.params()


def test_a_square_prism_is_a_box_and_hidden_objects_are_skipped(empty_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=4, end_fill_type="NGON")
    prism = bpy.context.object.name
    bpy.ops.mesh.primitive_cube_add(location=(5, 0, 0))
    bpy.context.object.hide_set(True)
    found = read(empty_scene)
    assert found[prism].kind == "box"
    hidden = next(o for name, o in found.items() if name != prism)
    assert hidden.kind == "unsupported" and "hidden" in hidden.reason


def gn_primitive(node_type: str, **inputs) -> bpy.types.Object:
    """An object whose evaluated mesh is a Geometry Nodes mesh primitive."""
    mesh = bpy.data.meshes.new(node_type)
    obj = bpy.data.objects.new(node_type, mesh)
    bpy.context.scene.collection.objects.link(obj)
    group = bpy.data.node_groups.new(node_type, "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    node = group.nodes.new(node_type)
    for key, value in inputs.items():
        if key in node.inputs:
            node.inputs[key].default_value = value
        else:
            setattr(node, key, value)
    out = group.nodes.new("NodeGroupOutput")
    group.links.new(node.outputs["Mesh"], out.inputs[0])
    obj.modifiers.new("Primitive", "NODES").node_group = group
    return obj


@pytest.mark.parametrize("modifier", ["EDGE_SPLIT", "TRIANGULATE", "WELD"])
def test_modifiers_that_move_nothing_keep_the_primitive(empty_scene, modifier):
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, radius=0.8, depth=2)
    cyl = placed(bpy.context.object, (1, 1, 1), RNG)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, location=(5, 0, 0))
    sph = bpy.context.object
    bpy.ops.mesh.primitive_cube_add(location=(-5, 0, 0))
    cube = bpy.context.object
    plain = read(empty_scene)
    for obj in (cyl, sph, cube):
        m = obj.modifiers.new("Nothing moves", modifier)
        if modifier == "EDGE_SPLIT":
            m.split_angle = 0.01  # every edge split: the vertices are duplicated
    split = read(empty_scene)
    for obj in (cyl, sph, cube):
        assert split[obj.name].kind == plain[obj.name].kind != "unsupported", split[obj.name].reason
        a, b = plain[obj.name].shape.params(), split[obj.name].shape.params()
        for key in a:
            np.testing.assert_allclose(a[key], b[key], atol=1e-6)


@pytest.mark.parametrize(
    "node, inputs, kind",
    [
        ("GeometryNodeMeshUVSphere", {"Segments": 24, "Rings": 12, "Radius": 1.2}, "sphere"),
        ("GeometryNodeMeshIcoSphere", {"Subdivisions": 3, "Radius": 0.9}, "sphere"),
        (
            "GeometryNodeMeshCylinder",
            {"Vertices": 20, "Side Segments": 3, "Fill Segments": 2, "Radius": 0.7, "Depth": 2.5},
            "cylinder",
        ),
        ("GeometryNodeMeshCylinder", {"Vertices": 16, "fill_type": "TRIANGLE_FAN"}, "cylinder"),
        ("GeometryNodeMeshCylinder", {"Vertices": 12, "fill_type": "NONE"}, "cylinder"),
        ("GeometryNodeMeshCube", {"Vertices X": 3, "Vertices Y": 4, "Vertices Z": 2}, "box"),
    ],
)
def test_geometry_nodes_primitives(empty_scene, node, inputs, kind):
    obj = placed(gn_primitive(node, **inputs), (1.5, 1.5, 1.5), RNG)
    found = read(empty_scene)[obj.name]
    assert found.kind == kind, found.reason
    if kind == "cylinder":
        assert found.shape.capped == (inputs.get("fill_type") != "NONE")
        assert found.shape.radius == pytest.approx(1.5 * inputs.get("Radius", 1), rel=1e-5)
        assert found.shape.height == pytest.approx(1.5 * inputs.get("Depth", 2), rel=1e-5)
    if kind == "sphere":
        assert found.shape.radius == pytest.approx(1.5 * inputs["Radius"], rel=1e-4)


def test_small_sheared_cylinders_and_cones_with_their_transform_applied(empty_scene):
    """Small cylinders, pointed and truncated cones of 20 sides, turned, unevenly scaled to
    a fifth and sheared, the map applied to their vertices (as a grid of them is built):
    each is its elliptic or oblique kind on its own. Their thin faces' normals round apart
    by 1e-5 in single precision: a side generator from two of them, or a cap plane by the
    most common normal to 6 decimals, missed them before. Truth: the ends' centres are the
    map's images of Blender's, and every vertex lies on the fitted surface."""
    rng = np.random.default_rng(7)
    adds = {
        "cylinder": lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=20, depth=2),
        "cone": lambda: bpy.ops.mesh.primitive_cone_add(vertices=20, depth=2),
        "frustum": lambda: bpy.ops.mesh.primitive_cone_add(vertices=20, radius2=0.5, depth=2),
    }
    maps = {}
    for i in range(36):
        name = list(adds)[i % 3]
        adds[name]()
        obj = bpy.context.object
        obj.name = f"{name}.{i:02d}"
        shear = Matrix.Identity(4)
        shear[0][1] = rng.uniform(-0.3, 0.3)
        scale = Matrix.Diagonal([*rng.uniform(0.2, 0.45, 3), 1.0])
        turn = Euler(rng.uniform(0, 2 * np.pi, 3).tolist()).to_matrix().to_4x4()
        where = Matrix.Translation(((i % 6 - 2.5) * 4.0, (i // 6 - 2.5) * 4.0, 0))  # to 10 out
        maps[obj.name] = where @ turn @ shear @ scale
        obj.data.transform(maps[obj.name])
    bpy.context.view_layer.update()
    found = {o.name: o for o in recognise_scene(empty_scene, bpy.context.evaluated_depsgraph_get())}
    for name, m in maps.items():
        o = found[name]
        assert o.kind == ("cylinder" if name.startswith("cylinder") else "cone"), (name, o.reason)
        m = np.array(m)
        ends = [m[:3, :3] @ (0, 0, z) + m[:3, 3] for z in (-1.0, 1.0)]
        p = o.shape.params()
        got = sorted([np.asarray(p["c1"]), np.asarray(p["c2"])], key=lambda c: tuple(c))
        want = sorted(ends, key=lambda c: tuple(c))
        if name.startswith("cone"):  # pointed: c2 is the apex, the end at z = 1
            got, want = [np.asarray(p["c1"]), np.asarray(p["c2"])], ends
        np.testing.assert_allclose(got, want, atol=1e-4, err_msg=name)  # 1e-4 of its size
        verts = np.array([v.co for v in bpy.data.objects[name].data.vertices])  # mapped
        gap = o.shape.surface_parts(verts)[0].min(axis=1)
        assert gap.max() <= 1e-4, (name, gap.max())  # a wrong frame: 1e-1
